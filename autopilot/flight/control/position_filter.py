"""The horizontal position the controller sees on EKF flights: a complementary filter.

The EKF's horizontal position error is a slow random process (0.4-0.7 Hz, ~0.05 m per axis with
the paper's GPS); a position loop stiff enough to hold the vehicle follows it and tilts with it.
This filter keeps the EKF's velocity (whose error is small) at full bandwidth and takes only the
slow part of its position: per controller step (dt s),

    predicted = p_c + dt v_est,    p_c = predicted + a (p_est - predicted),    a = 1 - exp(-dt / tau)

(W frame z-up, x and y only, m and m/s), i.e. p_c follows p_est through a first-order low-pass
of time constant tau and follows the velocity at once: a real disturbance is seen through the
velocity and, within tau, the position. It starts (and restarts) at the EKF's position when
reset (at arming, a new EKF) and when the EKF's position jumps more than JUMP_M from the
prediction (a position reset of the EKF). docs/control.md, "Designed for the estimate".
"""
from __future__ import annotations

import math

import numpy as np

JUMP_M = 1.0  # an EKF position this far from the prediction restarts the filter there, m


class HorizontalPositionFilter:
    """Inputs per step: the EKF's horizontal position and velocity in W (m, m/s); output: the
    position the controller sees (m). ``tau_s`` = 0 passes the position through."""

    def __init__(self, tau_s: float, dt: float):
        self.dt = dt
        self.set_tau(tau_s)
        self._x = self._y = math.nan  # the filtered position; NaN: restart at the next sample

    def set_tau(self, tau_s: float) -> None:
        """A new time constant (s; 0: pass through), from the next step on; the filtered
        position stays (no step in what the controller sees)."""
        if not (math.isfinite(tau_s) and tau_s >= 0):
            raise ValueError(f"COAX_XY_TAU must be a non-negative number of seconds (got {tau_s!r})")
        self.tau_s = tau_s
        self._gain = 1.0 - math.exp(-self.dt / tau_s) if tau_s > 0 else 1.0

    def reset(self) -> None:
        """Restart at the next sample's position."""
        self._x = self._y = math.nan

    def update(self, pos_w: np.ndarray, vel_w: np.ndarray) -> tuple[float, float]:
        """The filtered (x, y) after the sample (pos_w, vel_w: at least 2 elements each)."""
        px, py = float(pos_w[0]), float(pos_w[1])
        x = self._x + self.dt * float(vel_w[0])
        y = self._y + self.dt * float(vel_w[1])
        if not math.hypot(px - x, py - y) <= JUMP_M:  # a reset of the EKF, or no filtered value yet (NaN)
            x, y = px, py
        else:
            x += self._gain * (px - x)
            y += self._gain * (py - y)
        self._x, self._y = x, y
        return x, y
