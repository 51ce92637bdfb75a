"""The expected hover current of an airframe's pack, written independently of sitl/battery.py:
avionics plus hover power per kg times the mass, drawn at the full pack voltage (A)."""
from __future__ import annotations

from coax_model.airframe import Airframe


def hover_current_a(af: Airframe) -> float:
    b = af.battery
    return (b.avionics_w + b.hover_w_per_kg * af.total_mass) / (b.cells * b.v_charged)
