"""Chunked evaluation of a time-only trajectory on a fixed time grid, for fixed-step runners."""

from __future__ import annotations

import numpy as np

from autopilot.flight.trajectories.flat_output import FlatOutput, FlatSamples, TimeTrajectory


class Sampled:
    """References of `trajectory` on the grid t_k = t0 + k * dt, computed `chunk` steps at a time.

    at(k) returns exactly (bit for bit) the values of trajectory.update(time(k)):
    both evaluate the same element-wise code, and time(k) is the same float as
    the grid entry. A step outside the cached chunk (the first call, moving past
    its end, or jumping back) evaluates the chunk of steps k .. k + chunk - 1.

    Args:
        trajectory: any TimeTrajectory (Hover, Takeoff, Helix, Square, Segment).
        dt: grid step (s), > 0.
        t0: time of step 0 (s).
        chunk: steps per evaluation; default 1 s worth, max(1, round(1 / dt)).
    """

    def __init__(self, trajectory: TimeTrajectory, dt: float, t0: float = 0.0, chunk: int | None = None) -> None:
        if dt <= 0.0 or (chunk is not None and chunk < 1):
            raise ValueError("need dt > 0 and chunk >= 1")
        self.trajectory = trajectory
        self.dt = float(dt)
        self.t0 = float(t0)
        self.chunk = max(1, round(1.0 / self.dt)) if chunk is None else int(chunk)
        self._first = self._stop = 0  # cached chunk: steps _first .. _stop - 1
        self._samples = FlatSamples(np.empty((0, 5, 3)))

    def time(self, k: int) -> float:
        """Time of step k, t0 + k * dt (s)."""
        return self.t0 + k * self.dt

    def at(self, k: int) -> FlatOutput:
        """Reference at step k, i.e. at time(k)."""
        if not self._first <= k < self._stop:
            self._first, self._stop = k, k + self.chunk
            self._samples = self.trajectory.sample(self.t0 + self.dt * np.arange(k, self._stop))
        return self._samples.at(k - self._first)
