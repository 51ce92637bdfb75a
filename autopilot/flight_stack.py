"""The flight stack core: commander + navigator + controller, stepped at the controller rate.

No sockets, no clocks: the in-process runner and the MAVLink adapter both call ``step`` with
the simulation time and the vehicle state (paper frames: q, qd as in ``coax_model.derive``).
"""
from __future__ import annotations

import numpy as np

from autopilot.commander import Commander, CommanderConfig, Phase
from autopilot.control.design import ControllerConfig
from autopilot.control.lqr import LqrController
from autopilot.navigator import Navigator
from autopilot.trajectories import FlatOutput, Segment, Takeoff, Trajectory
from coax_model.airframe import Airframe

INTEGRATE_ABOVE_M = 0.2  # the integrator runs only this far above the ground (no windup on it)


class FlightStack:
    """One vehicle's flight logic. Commands are [tau_p, tau_r, w1, w2] (N m, N m, rad/s)."""

    def __init__(self, airframe: Airframe, controller: ControllerConfig = ControllerConfig(),
                 commander: CommanderConfig = CommanderConfig()):
        self.airframe = airframe
        self.controller = LqrController(airframe, controller)
        self.commander = Commander(airframe.rest_height, commander)
        self.navigator = Navigator(dt=self.controller.dt)
        self.q = np.zeros(8)
        self.qd = np.zeros(8)
        self.t = 0.0
        self.reference: FlatOutput | None = None  # the reference of the last step

    @property
    def phase(self) -> Phase:
        return self.commander.phase

    def arm(self, t: float) -> tuple[bool, str]:
        on_ground = self.commander.on_ground(self.q[2], float(np.linalg.norm(self.qd[:3])))
        ok, why = self.commander.arm(t, on_ground)
        if ok:
            self.controller.reset()
            self.navigator.hold(t, self.q[:3].copy(), float(self.q[5]))
        return ok, why

    def takeoff(self, t: float, height: float, climb_speed: float = 0.5, yaw: float | None = None) -> bool:
        """Climb from where the vehicle stands to ``height`` (m) above it, turning to ``yaw``
        (rad, default: the current heading) on the way."""
        if not self.commander.takeoff():
            return False
        here = self.q[:3].copy()
        yaw0 = float(self.q[5])
        self.navigator.truncate(t)
        self.navigator.append(t, Takeoff(here, height, climb_speed, yaw0, t0=t) if yaw is None else
                              Segment(here, here + [0.0, 0.0, height], t, climb_speed, 0.5, yaw0, yaw))
        return True

    def follow(self, t_from: float, traj: Trajectory) -> None:
        """Fly ``traj`` from ``t_from`` on (it should start where the previous leg rests)."""
        self.navigator.append(t_from, traj)

    def land(self, t: float) -> bool:
        if not self.commander.land():
            return False
        ref = self.navigator.reference(t)
        ground = np.array([ref.pos[0], ref.pos[1], self.airframe.rest_height - 0.1])
        self.navigator.land(t, ground, self.commander.config.land_speed)
        return True

    def hold(self, t: float) -> None:
        self.navigator.hold(t, self.navigator.reference(t).pos, self.navigator.reference(t).yaw)

    def step(self, t: float, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """Command for the sample period starting at t, given the state estimate (q, qd)."""
        self.t, self.q, self.qd = t, q, qd
        if not self.commander.armed:
            return np.zeros(4)
        ref = self.reference = self.navigator.reference(t)
        integrate = (self.commander.phase is Phase.FLYING
                     and ref.pos[2] > self.airframe.rest_height + INTEGRATE_ABOVE_M)
        u = self.controller.update(q, qd, ref, integrate)
        self.commander.update(t, q[2], float(np.linalg.norm(qd[:3])))
        if self.commander.touched_down:
            u[:] = 0.0  # spool down on the ground until the auto-disarm
        return u if self.commander.armed else np.zeros(4)
