"""Navigator: which reference trajectory is active when.

A plan is a list of legs (t_from, trajectory); at time t the last leg with t_from <= t gives
the reference. Every trajectory holds its end state, so consecutive legs that start where
the previous one rests join smoothly. With a step ``dt``, time-only legs are evaluated in
chunks on the grid k * dt (``Sampled``: the same values as ``update``, ~50x cheaper).
"""
from __future__ import annotations

import bisect

import numpy as np

from autopilot.trajectories import FlatOutput, Hover, Sampled, Segment, TimeTrajectory, Trajectory


class Navigator:
    """The active reference (W z-up, SI) built from a list of legs."""

    def __init__(self, legs: list[tuple[float, Trajectory]] | None = None, dt: float | None = None):
        self.dt = dt
        self._starts: list[float] = []
        self._legs: list[Trajectory] = []
        self._sampled: list[Sampled | None] = []
        for t_from, traj in legs or []:
            self.append(t_from, traj)

    def append(self, t_from: float, traj: Trajectory) -> None:
        """Add a leg from t_from (s) on; legs must be appended in time order."""
        if self._starts and t_from < self._starts[-1]:
            raise ValueError("legs must be appended in time order")
        self._starts.append(float(t_from))
        self._legs.append(traj)
        grid = self.dt is not None and isinstance(traj, TimeTrajectory)
        self._sampled.append(Sampled(traj, self.dt) if grid else None)

    def truncate(self, t: float) -> None:
        """Drop the legs that start after t (before a new leg takes over at t)."""
        i = bisect.bisect_right(self._starts, t)
        del self._starts[i:], self._legs[i:], self._sampled[i:]

    def _index(self, t: float) -> int:
        i = bisect.bisect_right(self._starts, t) - 1
        if i < 0:
            raise ValueError(f"no leg active at t = {t}")
        return i

    def reference(self, t: float) -> FlatOutput:
        i = self._index(t)
        sampled = self._sampled[i]
        if sampled is not None:
            k = round(t / self.dt)
            if abs(sampled.time(k) - t) < 1e-9:  # on the grid (k * dt and k / rate may differ in the last bit)
                return sampled.at(k)
        return self._legs[i].update(t)

    def land(self, t: float, ground_pos: np.ndarray, speed: float, accel: float = 0.5) -> Segment:
        """Replace the plan from t on by a descent from the current reference to ground_pos."""
        here = self.reference(t)
        self.truncate(t)
        seg = Segment(here.pos, ground_pos, t, speed, accel, yaw0=here.yaw)
        self.append(t, seg)
        return seg

    def hold(self, t: float, pos: np.ndarray, yaw: float) -> None:
        """Replace the plan from t on by a hover at pos."""
        self.truncate(t)
        self.append(t, Hover(pos, yaw))
