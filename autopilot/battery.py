"""A simple battery: a LiPo pack drained by the rotors' power, for BATTERY_STATUS / SYS_STATUS.

Open-circuit voltage falls linearly with the charge used, from BAT_V_CHARGED to BAT_V_EMPTY per
cell; the load drops it by BAT_V_LOAD_DROP at hover power (scaled by the current). Power
follows the rotor speeds as P = P_hover (w / w_hover)^3 (momentum theory at constant figure of
merit), plus an avionics floor. Times are simulation seconds.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

AVIONICS_W = 3.0  # flight computer, receivers, servos at rest, W
HOVER_W_PER_KG = 180.0  # electrical hover power per kg of vehicle (small coaxial rotors), W/kg


@dataclass(frozen=True)
class BatteryConfig:
    """The pack (PX4's BAT_N_CELLS, BAT_CAPACITY, BAT_V_CHARGED, BAT_V_EMPTY, BAT_V_LOAD_DROP)."""
    cells: int = 3
    capacity_mah: float = 5000.0
    v_charged: float = 4.05  # per cell, V
    v_empty: float = 3.5  # per cell, V
    v_load_drop: float = 0.3  # per cell at hover current, V


class Battery:
    def __init__(self, config: BatteryConfig, mass_kg: float, w_hover: float):
        self.config = config
        self.p_hover_w = HOVER_W_PER_KG * mass_kg
        self.w_hover = w_hover
        self.used_mah = 0.0
        self.current_a = 0.0
        self.t: float | None = None

    def update(self, t: float, rotor_speeds: np.ndarray) -> None:
        """Drain for the time since the last update at the rotor speeds (rad/s) of now."""
        c = self.config
        p = AVIONICS_W + self.p_hover_w * 0.5 * float(np.sum((np.asarray(rotor_speeds) / self.w_hover) ** 3))
        self.current_a = p / (c.cells * c.v_charged)
        if self.t is not None and t > self.t:
            self.used_mah += self.current_a * (t - self.t) / 3.6
        self.t = t

    @property
    def remaining(self) -> float:
        """State of charge, 0..1."""
        return max(0.0, 1.0 - self.used_mah / self.config.capacity_mah)

    @property
    def voltage_v(self) -> float:
        c = self.config
        hover_a = (AVIONICS_W + self.p_hover_w) / (c.cells * c.v_charged)
        per_cell = c.v_empty + (c.v_charged - c.v_empty) * self.remaining - c.v_load_drop * self.current_a / hover_a
        return c.cells * per_cell
