"""Vertical takeoff to a hover height."""

from __future__ import annotations

from dataclasses import dataclass, field

from numpy.typing import ArrayLike

from autopilot.flight.trajectories.flat_output import FlatSamples, TimeTrajectory, as_vec3
from autopilot.flight.trajectories.segment import Segment


@dataclass(frozen=True, eq=False)
class Takeoff(TimeTrajectory):
    """Smooth climb from start_pos (on the ground) to start_pos + [0, 0, height], then hold.

    The climb starts at t0 (s); vertical speed <= climb_speed (m/s), reached if
    the climb is long enough, and vertical acceleration <= accel (m/s^2).
    Holds start_pos before t0. duration is the time (s) the target is reached,
    tracking_start = t0.
    """

    start_pos: ArrayLike
    height: float
    climb_speed: float = 0.5
    yaw: float = 0.0
    t0: float = 0.0
    accel: float = 0.5
    segment: Segment = field(init=False, repr=False)

    def __post_init__(self) -> None:
        start = as_vec3(self.start_pos, "start_pos")
        target = start + [0.0, 0.0, self.height]
        object.__setattr__(self, "start_pos", start)
        object.__setattr__(self, "segment", Segment(start, target, self.t0, self.climb_speed, self.accel, self.yaw))

    @property
    def duration(self) -> float:
        """Time (s) at which the target height is reached."""
        return self.segment.t_end

    @property
    def tracking_start(self) -> float:
        """Start of the climb, t0 (s)."""
        return self.t0

    def sample(self, ts: ArrayLike) -> FlatSamples:
        """References at the times ts (s), shape (n,)."""
        return self.segment.sample(ts)
