"""Constant-altitude square of four straight legs."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from autopilot.flight.trajectories.flat_output import FlatSamples, TimeTrajectory
from autopilot.flight.trajectories.segment import Segment

_UNIT_SQUARE = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0], [0.0, 0.0]])


@dataclass(frozen=True, eq=False)
class Square(TimeTrajectory):
    """Counter-clockwise square (+x, +y, -x, -y legs) from and back to the corner `start`.

    Each leg is a rest-to-rest `Segment` (speed <= speed, acceleration <= accel),
    followed by `dwell` seconds at rest on the corner reached (not after the
    last leg). Holds the first corner before t_start.

    Args:
        side: edge length (m).
        altitude: constant z (m).
        speed: peak leg speed (m/s).
        start: (2,) first corner (x, y) (m).
        t_start: start of the first leg (s).
        yaw: constant heading (rad).
        dwell: rest at each intermediate corner (s).
        accel: peak leg acceleration (m/s^2).
    """

    side: float = 4.0
    altitude: float = 2.0
    speed: float = 0.5
    start: ArrayLike = (0.0, 0.0)
    t_start: float = 15.0
    yaw: float = 0.0
    dwell: float = 0.0
    accel: float = 0.5
    corners: np.ndarray = field(init=False, repr=False)
    segments: tuple[Segment, ...] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        start = np.array(self.start, dtype=float)
        if start.shape != (2,) or self.side <= 0.0 or self.dwell < 0.0:
            raise ValueError("need start of shape (2,), side > 0 and dwell >= 0")
        corners = np.column_stack([start + self.side * _UNIT_SQUARE, np.full(5, float(self.altitude))])
        legs: list[Segment] = []
        t0 = self.t_start
        for a, b in zip(corners[:-1], corners[1:], strict=True):
            legs.append(Segment(a, b, t0, self.speed, self.accel, self.yaw))
            t0 = legs[-1].t_end + self.dwell
        for name, value in (("start", start), ("corners", corners), ("segments", tuple(legs))):
            object.__setattr__(self, name, value)

    @property
    def duration(self) -> float:
        """Arrival back at the first corner (s)."""
        return self.segments[-1].t_end

    @property
    def tracking_start(self) -> float:
        """Start of the first leg, t_start (s)."""
        return self.t_start

    def sample(self, ts: ArrayLike) -> FlatSamples:
        """References at the times ts (s), shape (n,), each from the last leg started by then."""
        ts = np.asarray(ts, dtype=float)
        legs = np.maximum(np.searchsorted([leg.t0 for leg in self.segments], ts, side="right") - 1, 0)
        derivs, yaw = np.empty((len(ts), 5, 3)), np.empty((len(ts), 3))
        for index in np.unique(legs):
            mask = legs == index
            part = self.segments[index].sample(ts[mask])
            derivs[mask], yaw[mask] = part.derivs, part.yaw
        return FlatSamples(derivs, yaw)
