"""A small in-process loop for commander and navigator tests: SimulatorCore (no sensors) +
FlightStack on the true state + Navigator + Commander, stepped at the controller rate as
coax_sim/runner.py does."""
from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

from autopilot.commander.commander import Commander
from autopilot.commander.config import CommanderConfig
from autopilot.commander.events import Events
from autopilot.commander.modes import Mode
from autopilot.flight.stack import FlightStack
from autopilot.navigator.config import NavigatorConfig
from autopilot.navigator.mission_item import MissionItemInt
from autopilot.navigator.navigator import Navigator
from coax_model.airframe import load_airframe
from coax_model.frames import Home, enu_to_ned, ned_to_geodetic
from sitl.core import SimulatorCore

M = mavlink
AF = load_airframe()
REST = AF.rest_height
OK = (M.MAV_RESULT_ACCEPTED, "")
# faster than the defaults, so that the tests fly quickly
NAV = NavigatorConfig(cruise_mps=1.0, climb_max_mps=1.0, descent_max_mps=0.7)
CMD = CommanderConfig(land_speed=0.5)


def vehicle(stack: FlightStack, nav: NavigatorConfig = NAV, cmd: CommanderConfig = CMD,
            home: Home = Home()) -> Commander:
    """The commander (and its navigator) of a stack."""
    events = Events()
    return Commander(stack, Navigator(stack, nav, home, events), cmd, events)


class Loop:
    """One vehicle in one process; ``run`` advances sim time and keeps every event and the
    true position and reference at each step."""

    def __init__(self, nav: NavigatorConfig = NAV, cmd: CommanderConfig = CMD):
        self.core = SimulatorCore(AF, sensors=False)
        self.stack = FlightStack(AF, estimator="truth", home=self.core.home)
        self.commander = vehicle(self.stack, nav, cmd, self.core.home)
        self.navigator = self.commander.navigator
        self.events: list[tuple[float, str, object]] = []
        self.ts: list[float] = []
        self.truth: list[np.ndarray] = []
        self.refs: list[np.ndarray] = []

    @property
    def t(self) -> float:
        return self.core.t

    @property
    def pos(self) -> np.ndarray:
        """True position (m, W)."""
        return self.core.plant.q[:3].copy()

    def geodetic(self, pos_w) -> tuple[float, float, float]:
        """(lat deg, lon deg, alt m AMSL) of a W position."""
        return ned_to_geodetic(enu_to_ned(np.asarray(pos_w, dtype=float)), self.core.home)

    def step(self) -> None:
        core, t = self.core, self.core.t
        core.sensor_step(want_truth=False)
        self.stack.set_truth(core.plant.q.copy(), core.plant.qd.copy())
        cmd = self.commander.step(t)
        core.apply(cmd, self.commander.armed)
        core.advance()
        self.events += [(t, kind, value) for kind, value in self.commander.events()]
        ref = self.stack.reference
        self.ts.append(t)
        self.truth.append(core.plant.q[:3].copy())
        self.refs.append(ref.pos.copy() if ref is not None else np.full(3, np.nan))

    def run(self, seconds: float, until: Callable[[Loop], bool] | None = None) -> bool:
        """Step for up to ``seconds``; stop early (True) once ``until`` holds."""
        n = round(seconds / self.core.period)
        for _ in range(n):
            self.step()
            if until is not None and until(self):
                return True
        return until is None

    def kinds(self, kind: str) -> list:
        return [v for _, k, v in self.events if k == kind]

    def tracking_error(self, t0: float = 0.0) -> np.ndarray:
        """|true - reference| position (m) per step from t0 while the reference is above the
        resting height (a landing's reference ends in the ground, where the gear stops the vehicle)."""
        ts, truth, refs = np.array(self.ts), np.array(self.truth), np.array(self.refs)
        m = (ts >= t0) & (refs[:, 2] >= AF.rest_height)
        return np.linalg.norm(truth[m] - refs[m], axis=1)

    def item(self, seq: int, command: int, pos_w=None, frame: int = M.MAV_FRAME_GLOBAL_RELATIVE_ALT,
             **params) -> MissionItemInt:
        """A mission item; pos_w (m, W) becomes lat/lon degE7 and an altitude above home."""
        x = y = 0
        z = params.pop("z", 0.0)
        if pos_w is not None:
            lat, lon, _ = self.geodetic(pos_w)
            x, y, z = round(lat * 1e7), round(lon * 1e7), pos_w[2] - REST
        return MissionItemInt(seq, frame, command, x=x, y=y, z=z, **params)

    def wait_disarmed(self, seconds: float) -> bool:
        return self.run(seconds, lambda lp: not lp.commander.armed)


def airborne(alt: float = 2.0, **nav) -> Loop:
    """A vehicle hovering alt m above home after a NaN takeoff (MIS_TAKEOFF_ALT = alt)."""
    loop = Loop(dataclasses.replace(NAV, takeoff_alt_m=alt, **nav))
    c = loop.commander
    loop.run(0.1)
    assert c.arm(loop.t) == OK and c.takeoff(loop.t) == OK
    assert loop.run(20.0, lambda lp: c.mode is Mode.HOLD)
    return loop
