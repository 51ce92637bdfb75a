"""A small in-process loop for vehicle tests: SimulatorCore (no sensors) + FlightStack on the
true state + Vehicle, stepped at the controller rate as coax_sim/runner.py does."""
from __future__ import annotations

from collections.abc import Callable

import numpy as np

from autopilot.flight.stack import FlightStack
from autopilot.commander.vehicle import Vehicle
from coax_model.airframe import load_airframe
from coax_model.frames import enu_to_ned, ned_to_geodetic
from sitl.core import SimulatorCore

AF = load_airframe()
PARAMS = {"MIS_TAKEOFF_ALT": 2.0, "RTL_RETURN_ALT": 3.0, "MPC_XY_CRUISE": 1.0, "MPC_XY_VEL_MAX": 2.0, "MPC_Z_VEL_MAX_UP": 1.0,
          "MPC_Z_VEL_MAX_DN": 0.7, "MPC_LAND_SPEED": 0.5, "NAV_ACC_RAD": 0.3, "COM_DISARM_LAND": 2.0,
          "COM_DISARM_PRFLT": 10.0, "COM_OF_LOSS_T": 1.0}


class Loop:
    """One vehicle in one process; ``run`` advances sim time and keeps every event and the
    true position and reference at each step."""

    def __init__(self, **params: float):
        self.core = SimulatorCore(AF, sensors=False)
        self.stack = FlightStack(AF, estimator="truth", home=self.core.home)
        self.params = {**PARAMS, **params}
        self.vehicle = Vehicle(self.stack, self.params, self.core.home)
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
        cmd = self.vehicle.step(t)
        core.apply(cmd, self.vehicle.armed)
        core.advance()
        self.events += [(t, kind, value) for kind, value in self.vehicle.events()]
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
