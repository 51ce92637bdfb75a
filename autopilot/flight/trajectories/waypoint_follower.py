"""Stateful waypoint follower for missions."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

from autopilot.flight.trajectories.flat_output import FlatOutput, as_vec3
from autopilot.flight.trajectories.segment import Segment


class WaypointFollower:
    """Fly straight rest-to-rest legs between waypoints, waiting at each one.

    Each leg is a `Segment` (speed <= speed, acceleration <= accel). Waypoint i
    counts as reached once the reference has arrived there and, if update gets a
    vehicle_pos, the vehicle is within acceptance_radius of it; the next leg
    starts hold_times[i] after that (from the reference arrival time without
    vehicle_pos, from the update time that saw the vehicle inside otherwise).
    Until then the reference holds the waypoint. The first update(t) call starts
    the first leg at t, from start_pos (default waypoints[0]). t should not
    decrease between calls: an earlier t only evaluates the current leg.

    Args:
        waypoints: sequence of (3,) positions (m, world z-up).
        speed: peak leg speed (m/s); see set_speed.
        acceptance_radius: vehicle-to-waypoint distance (m) that counts as reached.
        hold_times: wait after reaching each waypoint (s): None (0), scalar or one per waypoint.
        yaw: heading at each waypoint (rad): None (0), scalar or one per waypoint; blended
            along each leg the short way round, output unwrapped (continuous).
        accel: peak leg acceleration (m/s^2).
        start_pos: (3,) first point of the path, e.g. the vehicle's position (m).

    Attributes:
        current_index: waypoint being flown to (or held).
        finished: the last waypoint is reached and its hold time has elapsed.
        reached: (waypoint index, time reached (s)) events, in order.
        tracking_start: time of the first update (s); math.inf before it.
        duration: time finished became true (s); math.inf until then.
    """

    def __init__(
        self,
        waypoints: Sequence[ArrayLike],
        speed: float,
        acceptance_radius: float,
        hold_times: float | Sequence[float] | None = None,
        yaw: float | Sequence[float] | None = None,
        accel: float = 0.5,
        start_pos: ArrayLike | None = None,
    ) -> None:
        self.waypoints = [as_vec3(w, "waypoint") for w in waypoints]
        if not self.waypoints or acceptance_radius <= 0.0:
            raise ValueError("need at least one waypoint and acceptance_radius > 0")
        self.acceptance_radius = float(acceptance_radius)
        self.hold_times = _per_waypoint(hold_times, len(self.waypoints), "hold_times")
        if (self.hold_times < 0.0).any():
            raise ValueError("hold_times must be >= 0")
        self.yaws = _per_waypoint(yaw, len(self.waypoints), "yaw")
        self.accel = float(accel)
        self.set_speed(speed)
        self.start_pos = self.waypoints[0] if start_pos is None else as_vec3(start_pos, "start_pos")
        self.current_index = 0
        self.finished = False
        self.reached: list[tuple[int, float]] = []
        self.tracking_start = math.inf
        self.duration = math.inf
        self._segment: Segment | None = None
        self._leave_time: float | None = None  # set once the current waypoint is reached

    @property
    def segment(self) -> Segment | None:
        """Current leg (None before the first update)."""
        return self._segment

    def set_speed(self, speed: float) -> None:
        """Set the peak speed (m/s) of the legs started from now on."""
        if speed <= 0.0:
            raise ValueError("speed must be > 0")
        self.speed = float(speed)

    def update(self, t: float, vehicle_pos: ArrayLike | None = None) -> FlatOutput:
        """Advance the mission logic to time t (s) and return the reference.

        Args:
            t: time (s), non-decreasing between calls.
            vehicle_pos: (3,) vehicle position (m); if None, waypoints count as
                reached as soon as the reference arrives.
        """
        leg = self._segment
        if leg is None:
            self.tracking_start = t
            leg = self._fly_to(0, self.start_pos, self.yaws[0], t)
        while not self.finished and t >= leg.t_end:
            index = self.current_index
            if self._leave_time is None:
                if vehicle_pos is not None and (
                    np.linalg.norm(as_vec3(vehicle_pos, "vehicle_pos") - leg.p1) > self.acceptance_radius
                ):
                    break
                t_reached = leg.t_end if vehicle_pos is None else t
                self.reached.append((index, t_reached))
                self._leave_time = t_reached + self.hold_times[index]
            if t < self._leave_time:
                break
            if index + 1 == len(self.waypoints):
                self.finished = True
                self.duration = self._leave_time
            else:
                leg = self._fly_to(index + 1, leg.p1, leg.yaw1, self._leave_time)
        return leg.update(t)

    def _fly_to(self, index: int, origin: np.ndarray, yaw0: float, t0: float) -> Segment:
        """Start the leg from origin to waypoint index at t0 (s); returns it (the new `segment`)."""
        yaw1 = yaw0 + _wrap(self.yaws[index] - yaw0)
        self._segment = Segment(origin, self.waypoints[index], t0, self.speed, self.accel, yaw0, yaw1)
        self.current_index = index
        self._leave_time = None
        return self._segment


def _per_waypoint(value: float | Sequence[float] | None, n: int, name: str) -> np.ndarray:
    """Broadcast None (0), a scalar or n values to an (n,) float array."""
    values = np.asarray(0.0 if value is None else value, dtype=float)
    if values.ndim == 0:
        return np.full(n, float(values))
    if values.shape != (n,):
        raise ValueError(f"{name}: expected a scalar or {n} values, got shape {values.shape}")
    return values


def _wrap(angle: float) -> float:
    """Angle wrapped to [-pi, pi) (rad)."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi
