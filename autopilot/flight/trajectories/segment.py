"""Straight rest-to-rest move, the building block of takeoff, square and waypoint legs."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from autopilot.flight.trajectories.flat_output import FlatSamples, TimeTrajectory, as_vec3
from autopilot.flight.trajectories.profiles import PEAK_RATE, ramped_progress


@dataclass(frozen=True, eq=False, init=False)
class Segment(TimeTrajectory):
    """Straight move from p0 to p1 (m, world) starting at rest at t0 (s), ending at rest.

    The speed along the line is a smooth plateau (see `ramped_progress`): it
    ramps up over `ramp_time`, cruises at `cruise_speed` and ramps down, so
    speed <= `speed` (m/s) and acceleration <= `accel` (m/s^2). A leg too short
    to reach `speed` gets a lower `cruise_speed` (no cruise phase). Yaw blends
    from yaw0 to yaw1 (rad, yaw1 defaults to yaw0) in proportion to the distance
    travelled. Holds p0 before t0 and p1 from t_end on; a zero-length segment
    has t_end = t0 and steps its yaw there.
    """

    p0: np.ndarray
    p1: np.ndarray
    t0: float
    speed: float
    accel: float
    yaw0: float
    yaw1: float
    length: float = field(init=False)
    cruise_speed: float = field(init=False)
    ramp_time: float = field(init=False)
    t_end: float = field(init=False)

    def __init__(self, p0: ArrayLike, p1: ArrayLike, t0: float, speed: float, accel: float, yaw0: float = 0.0,
                 yaw1: float | None = None) -> None:
        """p0, p1: anything as_vec3 takes, stored as (3,) arrays; yaw1 None: yaw0."""
        if speed <= 0.0 or accel <= 0.0:
            raise ValueError("speed and accel must be > 0")
        start, end = as_vec3(p0, "p0"), as_vec3(p1, "p1")
        length = float(np.linalg.norm(end - start))
        cruise = min(speed, float(np.sqrt(accel * length / PEAK_RATE)))
        ramp = PEAK_RATE * cruise / accel
        t_end = t0 + (length / cruise + ramp if length > 0.0 else 0.0)
        values = {
            "p0": start, "p1": end, "t0": t0, "speed": speed, "accel": accel,
            "yaw0": yaw0, "yaw1": yaw0 if yaw1 is None else yaw1,
            "length": length, "cruise_speed": cruise, "ramp_time": ramp, "t_end": t_end,
        }
        for name, value in values.items():
            object.__setattr__(self, name, value)

    def sample(self, ts: ArrayLike) -> FlatSamples:
        """References at the times ts (s), shape (n,)."""
        frac = self._fraction(np.asarray(ts, dtype=float)).T
        derivs = frac[:, :, None] * (self.p1 - self.p0)
        derivs[:, 0] += self.p0
        yaw = (self.yaw1 - self.yaw0) * frac[:, :3]
        yaw[:, 0] += self.yaw0
        return FlatSamples(derivs, yaw)

    def _fraction(self, ts: np.ndarray) -> np.ndarray:
        """Travelled fraction of the length and its first four time derivatives at ts (s), (5, n)."""
        if self.length == 0.0:
            frac = np.zeros((5, len(ts)))
            frac[0] = ts >= self.t0
            return frac
        t_off = self.t_end - self.ramp_time
        return ramped_progress(ts, self.t0, t_off, self.ramp_time) * (self.cruise_speed / self.length)
