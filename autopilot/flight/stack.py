"""The flight stack core: estimator + arming state machine and land detector + reference plan +
controller, stepped at the controller rate.

No sockets, no clocks: the in-process runner and the MAVLink adapter both feed it (sensor
samples with ``handle``, or the true state with ``set_truth``) and call ``step`` with the
simulation time. States are in the paper's frames (q, qd as in ``coax_model.derive``).

No non-finite number leaves the stack: an estimate that goes non-finite is no longer used (it
stays frozen at its last finite value until the vehicle disarms; then the EKF is reset and
aligns again), and a non-finite command is replaced by the guarded fallback (``fallback``
says why, for the commander's failsafe): motors off on the ground, else servo torques zero and
both rotors at FALLBACK_THRUST_FRAC of hover thrust, a slow blind descent that disarms on the
ground or once the fall from the last good height must be over.

Descend (PX4's land without a position, ``descend``): the horizontal estimate is ignored
(``horizontal_blind``): the controller sees no horizontal position or velocity error, and its
horizontal integrators are cleared and stay at zero (the trim they learnt against the position
estimate would hold the vehicle tilted: measured, 0.9-2.8 m of drift from 2 m held, 0.6-0.9 m
cleared; PX4's Descend has no position loop either), the reference is a level stop and a
vertical descent at MPC_LAND_SPEED, and the land detector judges the vertical speed only; the
height is the estimate's (the EKF's baro-aided height).
"""
from __future__ import annotations

import math

import numpy as np

from autopilot.commander.arming import ArmStateMachine, Phase
from autopilot.commander.config import CommanderConfig
from autopilot.commander.land_detector import LandDetector
from autopilot.flight.control.design import ControllerConfig
from autopilot.flight.control.lqr import LqrController
from autopilot.flight.control.position_filter import HorizontalPositionFilter
from autopilot.flight.setpoints import Blend, ReferencePlan, brake_time
from autopilot.flight.state_estimate import EkfStateSource
from autopilot.flight.trajectories import FlatOutput, Segment, Takeoff, Trajectory
from coax_model.airframe import Airframe
from coax_model.dynamics import hover_input
from coax_model.frames import Home
from coax_model.jit import all_finite
from coax_model.samples import BatterySample

ESTIMATORS = ("truth", "ekf")
INTEGRATE_ABOVE_M = 0.2  # the integrator runs only this far above the ground (no windup on it)
IDLE_SPEED_FRAC = 0.3  # armed on the ground before takeoff: rotors idle at this fraction of hover
TRANSFER_MIN_M = 1e-6  # a path starting farther than this from the plan's rest gets a transfer leg
TRANSFER_SPEED, TRANSFER_ACCEL = 0.5, 0.5  # m/s, m/s^2
HOLD_GAINS = (1.0, 0.05)  # armed on the ground: servos hold centre, tau = -kp angle - kd rate (N m/rad, N m s/rad)
FALLBACK_THRUST_FRAC = 0.95  # the guarded fallback in the air: this fraction of hover thrust
# the blind descent disarms after the fall from the last good height plus FALLBACK_MARGIN_M at
# the fallback's acceleration, plus FALLBACK_SETTLE_S
FALLBACK_MARGIN_M, FALLBACK_SETTLE_S = 0.5, 1.0


class FlightStack:
    """One vehicle's flight logic. Commands are [tau_p, tau_r, w1, w2] (N m, N m, rad/s)."""

    def __init__(self, airframe: Airframe, controller: ControllerConfig = ControllerConfig(),
                 estimator: str = "truth", home: Home = Home()):
        if estimator not in ESTIMATORS:
            raise ValueError(f"unknown estimator {estimator!r}; choose from {', '.join(ESTIMATORS)}")
        self.airframe = airframe
        self.controller = LqrController(airframe, controller)
        d = self.controller.design
        self.estimator = EkfStateSource(airframe, d.A, d.B, home) if estimator == "ekf" else None
        # EKF flights: the horizontal position the controller sees (COAX_XY_TAU)
        self.position_filter = (HorizontalPositionFilter(controller.xy_filter_tau_s, self.controller.dt)
                                if self.estimator is not None else None)
        self.arming = ArmStateMachine()  # CommanderConfig's defaults until configure_commander
        self.land_detector = LandDetector(airframe.rest_height)
        self.plan = ReferencePlan(dt=self.controller.dt)
        u_hover = hover_input(airframe)
        self._w_hover = u_hover[2]
        self._u_fallback = np.array([0.0, 0.0, *(math.sqrt(FALLBACK_THRUST_FRAC) * u_hover[2:])])
        self.q = np.zeros(8)
        self.qd = np.zeros(8)
        self._good = (self.q, self.qd)  # the last finite estimate
        self.t = 0.0
        self.reference: FlatOutput | None = None  # the reference of the last step
        self.fallback: str | None = None  # why the guarded fallback flies (this flight; None: it does not)
        self._fallback_until = math.inf  # sim time the blind descent disarms at, s
        self._estimate_lost = False  # the estimate went non-finite while armed: frozen until disarmed
        self.horizontal_blind = False  # Descend: the horizontal position and velocity estimate ignored

    @property
    def phase(self) -> Phase:
        return self.arming.phase

    def configure_commander(self, config: CommanderConfig) -> None:
        """New auto-disarm times, land speed and land detector thresholds (a parameter set)."""
        self.arming.config = self.land_detector.config = config

    def configure_controller(self, config: ControllerConfig) -> None:
        """A new controller design (a COAX_LQR_* / COAX_XY_* / switch parameter changed): the
        LQR redesigned, the position filter's time constant set."""
        self.controller.redesign(self.airframe, config)
        if self.position_filter is not None:
            self.position_filter.set_tau(config.xy_filter_tau_s)

    def set_truth(self, q: np.ndarray, qd: np.ndarray) -> None:
        """The true state (``--estimator truth``)."""
        self.q, self.qd = q, qd

    def handle(self, sample) -> None:
        """A sensor sample (``--estimator ekf``). A BatterySample is passed by: the battery
        estimate is the MAVLink module's (``autopilot.flight.battery``), not the estimator's."""
        if type(sample) is BatterySample:
            return
        if self.estimator is None:
            raise RuntimeError("sensor samples need the ekf estimator; this stack flies on the true state")
        self.estimator.handle(sample)

    @property
    def on_ground(self) -> bool:
        """The land detector on the current estimate (Descend: its vertical speed only)."""
        speed = abs(float(self.qd[2])) if self.horizontal_blind else float(np.linalg.norm(self.qd[:3]))
        return self.land_detector.landed(self.q[2], speed, self.arming.armed)

    @property
    def estimator_fault(self) -> str | None:
        """Why the estimate cannot be trusted (``EkfStateSource.fault``); None for the true state."""
        return None if self.estimator is None else self.estimator.fault

    def estimator_problem(self) -> str | None:
        """Why the estimator fails the preflight check (None: it passes): not ready (aligning,
        a fused sensor unhealthy) or unhealthy (``estimator_fault``)."""
        if self.estimator is None:
            return None
        if not self.estimator.ready:
            return "EKF aligning or a sensor unhealthy"  # fits STATUSTEXT after "Arming denied: "
        fault = self.estimator.fault
        return None if fault is None else f"EKF {fault}"

    def position_quality(self) -> tuple[bool, float]:
        """(valid, eph m) of the horizontal position estimate, as PX4's commander checks it: the
        true state is exact; the EKF's is valid when aligned, healthy and aided
        (``EkfStateSource.horizontal_aiding``), with its eph; a lost estimate never is."""
        if self._estimate_lost:
            return False, math.inf
        est = self.estimator
        if est is None:
            return True, 0.0
        return est.ekf.aligned and est.fault is None and est.horizontal_aiding, est.ekf.eph

    def arm(self, t: float, force: bool = False) -> tuple[bool, str]:
        """Arm if the estimator passes the preflight check and (unless forced) the vehicle is on
        the ground. A forced arm in the air flies at once, holding the estimated position."""
        self._recover()
        if self.estimator is not None:
            problem = self.estimator_problem()
            if problem is not None:
                return False, problem
            self.q, self.qd = self._good = self.estimator.state()
        if self.arming.armed:
            return True, "already armed"
        on_ground = self.on_ground
        ok, why = self.arming.arm(t, on_ground or force)
        if ok:
            self.fallback, self.horizontal_blind = None, False
            self.controller.reset()
            if self.position_filter is not None:
                self.position_filter.reset()
            self.plan.hold(t, self.q[:3].copy(), float(self.q[5]))
            if not on_ground:
                self.arming.takeoff()
        return ok, why

    def takeoff(self, t: float, height: float, climb_speed: float = 0.5, yaw: float | None = None) -> bool:
        """Climb from where the vehicle stands to ``height`` (m) above it, turning to ``yaw``
        (rad, default: the current heading) on the way."""
        if not self.arming.takeoff():
            return False
        here = self.q[:3].copy()
        yaw0 = float(self.q[5])
        self.plan.truncate(t)
        self.plan.append(t, Takeoff(here, height, climb_speed, yaw0, t0=t) if yaw is None else
                              Segment(here, here + [0.0, 0.0, height], t, climb_speed, 0.5, yaw0, yaw))
        return True

    def follow(self, t_from: float, traj: Trajectory) -> None:
        """Fly ``traj`` from ``t_from`` on. If it does not start where the plan rests (the
        takeoff began at the estimated position), a smooth transfer leg joins the two first, so
        the reference never steps; ``traj`` should hold its start until the transfer is over."""
        here, start = self.plan.reference(t_from), traj.update(t_from)
        if np.linalg.norm(start.pos - here.pos) > TRANSFER_MIN_M or abs(start.yaw - here.yaw) > 1e-6:
            seg = Segment(here.pos, start.pos, t_from, TRANSFER_SPEED, TRANSFER_ACCEL, here.yaw, start.yaw)
            self.plan.append(t_from, seg)
            t_from = seg.t_end
        self.plan.append(t_from, traj)

    def land(self, t: float) -> bool:
        """Stop, then descend at MPC_LAND_SPEED until the land detector fires and the arming
        state machine disarms."""
        if not self.arming.land():
            return False
        self.horizontal_blind = False
        self.plan.land(t, self.airframe.rest_height - 0.1, self.arming.config.land_speed)
        return True

    def descend(self, t: float, accel: float = 0.5) -> bool:
        """Land without a position (PX4's Descend): from now on the horizontal estimate is
        ignored (``horizontal_blind``); the reference drops its horizontal motion at once (level:
        no horizontal acceleration asked for), stops its vertical motion (accel m/s^2) and
        descends straight down at MPC_LAND_SPEED until the land detector fires; the horizontal
        integrators are cleared. Flying or landing (not touched down); False otherwise."""
        a = self.arming
        if not (a.land() or (a.phase is Phase.LANDING and not a.touched_down)):
            return False
        self.horizontal_blind = True
        self.controller.integral_w[:2] = 0.0
        here = self.plan.reference(t)
        vertical = np.zeros((5, 3))
        vertical[0] = here.pos
        vertical[1:, 2] = here.stack()[1:, 2]
        level = FlatOutput.from_stack(vertical, (here.yaw, 0.0, 0.0))
        stop = Blend(level, t, brake_time(level, accel))
        self.plan.replace(t, stop)
        p0, yaw0 = stop.end
        ground = self.airframe.rest_height - 0.1
        self.plan.append(stop.t_end, Segment(p0, [p0[0], p0[1], ground], stop.t_end, a.config.land_speed, accel,
                                             yaw0=yaw0))
        return True

    def take_over(self) -> bool:
        """Before a new leg: abort a landing that has not touched down (a Descend too: the
        horizontal estimate counts again). True if flying."""
        self.arming.resume()
        self.horizontal_blind = False
        return self.arming.phase is Phase.FLYING

    def step(self, t: float) -> np.ndarray:
        """Command for the sample period starting at t, from the current state estimate."""
        self.t = t
        self._read_estimate()
        q, qd = self.q, self.qd
        if not self.arming.armed:
            self.reference = None
            self._recover()
            return self._commanded(t, np.zeros(4))
        if self.fallback is not None:
            return self._commanded(t, self._fallback_command(t))
        ref = self.reference = self.plan.reference(t)
        if self.arming.phase is Phase.ARMED:  # idle on the ground: no fight with the ground contact
            kp, kd = HOLD_GAINS
            w_idle = IDLE_SPEED_FRAC * self._w_hover
            u = np.array([-kp * q[6] - kd * qd[6], -kp * q[7] - kd * qd[7], w_idle, w_idle])
            self.controller.reset(np.full(2, w_idle))
            self.arming.update(t, self.on_ground)  # the preflight auto-disarm
            return self._commanded(t, np.clip(u, self.controller.u_min, self.controller.u_max))
        integrate = (self.arming.phase is Phase.FLYING
                     and ref.pos[2] > self.airframe.rest_height + INTEGRATE_ABOVE_M)
        if self.position_filter is not None:  # runs in Descend too, so it is current when the position counts again
            x, y = self.position_filter.update(q, qd)
            q = q.copy()
            q[0], q[1] = x, y
        if self.horizontal_blind:  # no horizontal error: x, y and their rates are the reference's
            q, qd = q.copy(), qd.copy()
            q[:2], qd[:2] = ref.pos[:2], ref.vel[:2]
        u = self.controller.update(q, qd, ref, integrate)
        low_thrust = float(u[2] + u[3]) <= 2.0 * self.arming.config.landed_thrust_frac * self._w_hover
        self.arming.update(t, self.on_ground, low_thrust)
        if self.arming.touched_down or not self.arming.armed:
            u[:] = 0.0  # spool down on the ground until the auto-disarm
        return self._commanded(t, u)

    def _read_estimate(self) -> None:
        """This step's estimate into (q, qd), unless it is lost. A non-finite one (or an EKF
        whose state or covariance is not finite) is not used: the last finite one stays; armed,
        the estimate is lost for the rest of the flight and the guarded fallback flies;
        disarmed, a broken EKF is reset at once."""
        if self._estimate_lost:
            self.q, self.qd = self._good
            return
        est = self.estimator
        broken = est is not None and est.ekf.aligned and not est.ekf.finite()
        if est is not None and est.ekf.aligned and not broken:
            self.q, self.qd = est.state()
        if not broken and all_finite(self.q) and all_finite(self.qd):
            self._good = (self.q, self.qd)
            return
        self.q, self.qd = self._good
        if self.arming.armed:
            self._estimate_lost = True
            self._fall_back(self.t, "estimate not finite")
        elif broken and est is not None:
            est.reset()

    def _fall_back(self, t: float, why: str) -> None:
        """Start the guarded fallback (once per flight): the blind descent's time limit from the
        last good height."""
        if self.fallback is not None:
            return
        self.fallback = why
        self.controller.reset()
        height = max(float(self._good[0][2]) - self.airframe.rest_height, 0.0) + FALLBACK_MARGIN_M
        accel = self.airframe.environment.g * (1.0 - FALLBACK_THRUST_FRAC)
        self._fallback_until = t + math.sqrt(2.0 * height / accel) + FALLBACK_SETTLE_S

    def _fallback_command(self, t: float) -> np.ndarray:
        """The guarded fallback's command at t: motors off and disarmed on the ground (armed
        before a takeoff, touched down, the land detector on a live estimate, or the blind
        descent's time up), else the slow descent."""
        a = self.arming
        grounded = a.phase is Phase.ARMED or a.touched_down or (not self._estimate_lost and self.on_ground)
        if grounded or t >= self._fallback_until:
            a.disarm()
            return np.zeros(4)
        return self._u_fallback.copy()

    def _recover(self) -> None:
        """Disarmed: a lost estimate is given up for a new filter, which aligns on the ground."""
        if self._estimate_lost and self.estimator is not None:
            self.estimator.reset()
        self._estimate_lost = False

    def _commanded(self, t: float, u: np.ndarray) -> np.ndarray:
        """The command, with a non-finite one replaced by the guarded fallback's; tells the hinge
        observer which servo torques act until the next step."""
        if not all_finite(u):
            self._fall_back(t, "command not finite")
            u = self._fallback_command(t)
        if self.estimator is not None:
            self.estimator.torques = u[:2].copy()
        return u
