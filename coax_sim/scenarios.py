"""The paper's scenarios as flight scripts: when to arm, take off, what to follow, when to land,
and which time window counts as tracking (for the error metrics). Times in s, W z-up.

``ScenarioDriver`` plays a script on a flight stack; the in-process runner and the autopilot
process both use it (until missions arrive from a ground station).
"""
from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from autopilot.flight.stack import FlightStack
from autopilot.flight.trajectories import Helix, Hover, Square, Takeoff, Trajectory

SCENARIOS = ("takeoff", "hover", "helix", "square")
# What each scenario must achieve over its tracking window (coax_sim.metrics.goal_metrics):
# reach the altitude and hold it, hold the position, track the path.
GOALS = {"takeoff": "altitude", "hover": "hold", "helix": "track", "square": "track"}
T_TAKEOFF = 2.0  # s: arm from 0 (once the estimator is ready), take off at 2


@dataclass(frozen=True)
class ScenarioParams:
    """Parameters of all scenarios (each uses its own); defaults reproduce the paper."""
    height: float = 2.0  # takeoff / hover / helix start / square altitude, m above the ground
    climb_speed: float = 0.5  # m/s
    hover_time: float = 20.0  # hover: time held after the takeoff, s
    radius: float = 2.0  # helix, m
    period: float = 20.0  # helix, s per turn
    climb_rate: float = 0.1  # helix, m/s
    t_start: float = 15.0  # helix/square: start of the path, s
    t_end: float = 60.0  # helix: end of the circle (then a smooth ramp-out), s
    side: float = 4.0  # square, m
    speed: float = 0.5  # square, m/s
    settle: float = 5.0  # takeoff/hover: tracking counts this long after reaching the height, s
    yaw: float = 0.0  # heading of the whole flight, rad (paper frame: 0 = body x east)

    def __post_init__(self) -> None:
        """Every value finite; lengths, speeds and the period positive; times and the helix's
        climb rate not negative (ValueError naming the field: bad input, said in one line)."""
        for name, value in vars(self).items():
            positive, not_negative = name in _POSITIVE, name in _NOT_NEGATIVE
            if not math.isfinite(value) or (positive and value <= 0.0) or (not_negative and value < 0.0):
                need = "> 0" if positive else ">= 0" if not_negative else "a finite number"
                raise ValueError(f"scenario parameter {name} = {value!r}: must be {need}")


_POSITIVE = frozenset({"height", "climb_speed", "radius", "period", "side", "speed"})
_NOT_NEGATIVE = frozenset({"hover_time", "climb_rate", "t_start", "t_end", "settle"})


@dataclass(frozen=True)
class Script:
    takeoff: Takeoff
    legs: list[tuple[float, Trajectory]] = field(default_factory=list)
    t_land: float = 0.0
    tracking: tuple[float, float] = (0.0, 0.0)


def ground_position(airframe) -> np.ndarray:
    """Where the vehicle rests at start-up (W, m): the origin, level on its landing gear."""
    return np.array([0.0, 0.0, airframe.rest_height])


def build_script(name: str, ground_pos: np.ndarray, p: ScenarioParams = ScenarioParams()) -> Script:
    """The flight script of a scenario for a vehicle resting at ground_pos (m, W)."""
    if name not in SCENARIOS:
        raise ValueError(f"unknown scenario {name!r}; choose from {', '.join(SCENARIOS)}")
    takeoff = Takeoff(ground_pos, p.height, p.climb_speed, p.yaw, t0=T_TAKEOFF)
    top = ground_pos + np.array([0.0, 0.0, p.height])
    if name in ("takeoff", "hover"):
        hold = 5.0 if name == "takeoff" else p.hover_time
        t_land = takeoff.duration + hold
        start = T_TAKEOFF if name == "takeoff" else takeoff.duration + p.settle
        return Script(takeoff, [(takeoff.duration, Hover(top, p.yaw))], t_land, (start, t_land))
    if name == "helix":
        helix = Helix(radius=p.radius, period=p.period, climb_rate=p.climb_rate, t_start=p.t_start,
                      start_pos=top, yaw=p.yaw, t_end=p.t_end)
        return Script(takeoff, [(takeoff.duration, helix)], helix.duration + 2.0,
                      (helix.tracking_start, helix.duration))
    square = Square(side=p.side, altitude=top[2], speed=p.speed, start=(top[0], top[1]), t_start=p.t_start,
                    yaw=p.yaw)
    return Script(takeoff, [(takeoff.duration, square)], square.duration + 2.0,
                  (square.tracking_start, square.duration))


class ScenarioDriver:
    """Runs a script's events on a flight stack at their times: arm (retried until the
    preflight check passes), take off, follow each leg, land."""

    def __init__(self, stack: FlightStack, script: Script):
        self.script = script
        tk = script.takeoff
        self._events: list[tuple[float, Callable[[float], bool | None]]] = [
            (0.0, lambda t: stack.arm(t)[0]),
            (tk.t0, lambda t: stack.takeoff(t, tk.height, tk.climb_speed, tk.yaw))]
        self._events += [(t_from, _follow(stack, t_from, tr)) for t_from, tr in script.legs]
        self._events += [(script.t_land, lambda t: stack.land(t) or None)]

    @property
    def done(self) -> bool:
        return not self._events

    def update(self, t: float) -> None:
        """Run the events due at t; one that returns False (not possible yet) is retried."""
        while self._events and self._events[0][0] <= t + 1e-9:
            if self._events[0][1](t) is False:
                break
            self._events.pop(0)


def _follow(stack: FlightStack, t_from: float, traj: Trajectory) -> Callable[[float], None]:
    """The event that makes the stack fly traj from t_from (s) on, whenever it runs."""
    return lambda t: stack.follow(t_from, traj)
