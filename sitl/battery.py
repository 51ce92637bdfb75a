"""The vehicle's battery: a LiPo pack drained by the rotors' power (the airframe's ``[battery]``).

Power follows the rotor speeds as P = avionics_w + P_hover * sum_i (w_i / w_hover)^3 / 2, with
P_hover = hover_w_per_kg * total mass (momentum theory at a constant figure of merit), drawn at
the pack's full voltage: I = P / (cells v_charged). The open-circuit cell voltage falls linearly
with the charge used, from v_charged to v_empty; the load drops it by v_load_drop at hover
current, in proportion to the current. Charge is counted per call of ``update`` with the
current of that instant. Nothing flows back into the physics (an empty pack still flies).
Times are simulation seconds; rotor speeds rad/s.
"""
from __future__ import annotations

from coax_model.airframe import Battery
from coax_model.samples import BatterySample

STATUS_RATE_HZ = 10.0  # BATTERY_STATUS on the simulator link


class BatteryModel:
    """The pack's state: charge used (mAh) and the current (A) at the last ``update``."""

    def __init__(self, pack: Battery, mass_kg: float, w_hover: float):
        self.pack = pack
        p_hover = pack.hover_w_per_kg * mass_kg
        self._w_per_rad3 = 0.5 * p_hover / w_hover**3  # W per rotor per (rad/s)^3
        self._v_nominal = pack.cells * pack.v_charged
        self._drop_per_a = pack.v_load_drop * self._v_nominal / (pack.avionics_w + p_hover)  # cell V per A
        self.used_mah = 0.0
        self.current_a = 0.0
        self._t: float | None = None

    def update(self, t: float, w1: float, w2: float) -> None:
        """The current at the rotor speeds of time t; the charge drawn since the last update
        at that current."""
        p = self.pack.avionics_w + self._w_per_rad3 * (abs(w1) ** 3 + abs(w2) ** 3)
        self.current_a = p / self._v_nominal
        if self._t is not None and t > self._t:
            self.used_mah += self.current_a * (t - self._t) / 3.6
        self._t = t

    @property
    def remaining(self) -> float:
        """State of charge, 0..1."""
        return max(0.0, 1.0 - self.used_mah / self.pack.capacity_mah)

    @property
    def voltage_v(self) -> float:
        """Pack voltage under the present load, V."""
        b = self.pack
        return b.cells * (b.v_empty + (b.v_charged - b.v_empty) * self.remaining - self._drop_per_a * self.current_a)

    def sample(self, t: float) -> BatterySample:
        return BatterySample(t, self.voltage_v, self.current_a, self.used_mah, self.remaining)
