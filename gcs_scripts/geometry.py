"""Pure path geometry of the ground-station scripts (no MAVSDK).

Points are ``Waypoint(north, east, alt)``: north/east in m about home (MAVSDK's local NED
horizontal axes), alt in m above home (MAVSDK's relative altitude; NED down = -alt).
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple


class Waypoint(NamedTuple):
    north: float  # m
    east: float  # m
    alt: float  # m above home


@dataclass(frozen=True)
class HelixPath:
    """An ascending circle starting at ``start``, flown counter-clockwise seen from above
    (north of east first), like the paper's helix: the centre lies ``radius`` west of the start.

    radius (m), turns (may be fractional), climb: total height gained over all turns (m).
    """
    radius: float
    turns: float
    climb: float
    start: Waypoint = Waypoint(0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        if self.radius <= 0.0 or self.turns <= 0.0:
            raise ValueError("helix radius and turns must be > 0")

    @property
    def center(self) -> tuple[float, float]:
        """(north, east) of the circle's centre, m."""
        return self.start.north, self.start.east - self.radius

    @property
    def length(self) -> float:
        """Path length, m (the arc length grows evenly with the fraction u)."""
        return math.hypot(2.0 * math.pi * self.radius * self.turns, self.climb)

    def point(self, u: float) -> Waypoint:
        """The point a fraction u in [0, 1] along the path (clipped to it)."""
        u = min(max(u, 0.0), 1.0)
        angle = 2.0 * math.pi * self.turns * u
        c_north, c_east = self.center
        return Waypoint(c_north + self.radius * math.sin(angle), c_east + self.radius * math.cos(angle),
                        self.start.alt + self.climb * u)

    def waypoints(self, points_per_turn: int) -> list[Waypoint]:
        """Start, then n = round(turns * points_per_turn) (at least 1) evenly spaced points; the
        last one is the end of the path."""
        if points_per_turn < 1:
            raise ValueError("points_per_turn must be >= 1")
        n = max(1, round(self.turns * points_per_turn))
        return [self.point(k / n) for k in range(n + 1)]


def square_corners(side: float, start: Waypoint) -> list[Waypoint]:
    """The paper's square at start's altitude: start, then east, north, west, south legs of side m
    (counter-clockwise seen from above), back to start: 5 points."""
    if side <= 0.0:
        raise ValueError("square side must be > 0")
    steps = ((0.0, 0.0), (0.0, 1.0), (1.0, 1.0), (1.0, 0.0), (0.0, 0.0))
    return [Waypoint(start.north + side * n, start.east + side * e, start.alt) for n, e in steps]


def segment_lengths(points: Sequence[Waypoint]) -> list[float]:
    """3-D distances between consecutive points, m."""
    return [math.dist(a, b) for a, b in zip(points[:-1], points[1:], strict=False)]


def path_length(points: Sequence[Waypoint]) -> float:
    """Length of the polyline through points, m."""
    return sum(segment_lengths(points))
