"""Actuator failure detection (PX4's failure detector, FD_ACT_*) without ESC or servo telemetry:
the vehicle's response against the model (docs/failures.md#actuator-failure-detection).

Every armed controller step the check takes the state estimate (q, qd: paper frame W z-up, as
``FlightStack.q``, ``qd``) and the command [tau_p, tau_r, w1, w2] (N m, N m, rad/s) that acted
over the last period. The model (``coax_model.dynamics``: the rigid four-body equations, the
rotor speeds through the airframe's first-order lag, saturation at w_max and tau_max; the
airframe's aerodynamics at the estimated velocity in still air, ``coax_model.aero``) predicts
the accelerations that command gives; the estimate shows those that happened (the body's from
its rates, the hinges' from the encoder angles through the hinge observer). Their difference
times the mass matrix, averaged over a triangular window (two moving averages of WINDOW_S), is
the generalized force the actuators did not deliver:

- its hinge rows are the servo torques' deficits, exactly (a servo torque acts on its own hinge
  coordinate only); each over its hinge's inertia, a deficit acceleration (FD_ACT_SRV_RES,
  rad/s^2);
- its vertical and yaw rows are the two rotors' thrust (kf w^2 each) and reaction torque (+-kt
  w^2: counter-rotating), solved for each rotor's missing squared speed as a fraction of a
  rotor's hover w^2 (FD_ACT_MOT_RES). A rotor off gives about -1 on its own rotor; a vertical
  force or a yaw torque alone (a heavier vehicle, the ground) moves both rotors alike, so a
  rotor is suspected only while its deficit is at least DOMINANCE times the other's.

A suspicion held for FD_ACT_MOT_TOUT (rotors) or FD_ACT_SRV_TOUT (servos) is a failure, reported
once per flight. The check runs only airborne (the estimated height AIRBORNE_MARGIN_M above the
resting height: contact forces are not in the model), a rotor only above FD_ACT_MOT_THR throttle
(PX4's gate), a servo only while no rotor is suspected (a failing rotor throws the hinges onto
their stops, which are not in the model either). After the first failure the check stops: its
model assumes every other actuator healthy, and what the vehicle does after a failure (hinges
on their stops, a tumbling estimate) is outside it. No I/O, no clock: sim time is passed in.
"""
from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import Literal

import numpy as np

from autopilot.parameters import param
from coax_model.aero import N_SCRATCH, aero_coefficients, aero_forces_q_into
from coax_model.airframe import Airframe
from coax_model.dynamics import N_Q, accelerations_into, hover_input, input_forces, mass_matrix
from coax_model.jit import all_finite, jit

FAILURE_DETECTOR, CIRCUIT_BREAKER = "Failure Detector", "Circuit Breaker"  # QGroundControl's groups, as PX4's
CBRK_FLIGHTTERM_ENGAGED = 121212  # PX4's magic value: the flight termination circuit breaker is engaged (off)
WINDOW_S = 0.08  # each of the two moving averages of the residual, s (the triangle spans twice this)
AIRBORNE_MARGIN_M = 0.1  # the check runs this far above the resting height (EKF height error < 6 cm in flight)
DOMINANCE = 2.0  # a rotor is suspected while its deficit is at least this multiple of the other's
STILL_SPAN_S, SERVO_STILL_RAD = 0.12, 0.008  # a failed hinge that moved less than this (rad) over this long is "stuck"
ROTORS = ("upper", "lower")  # SYSTEM_MOTOR instance 1, 2
HINGES = ("pitch", "roll")  # SYSTEM_SERVO instance 1, 2
Z, PHI, PSI, HINGE = 2, 3, 5, 6  # rows of q: height, roll, yaw, the first hinge
STILL_AIR = np.zeros(3)
VELOCITY_AIDED_S = 1.0  # the servos are judged while a GPS fix was fused this recently, s

Kind = Literal["motor", "servo"]


@dataclass(frozen=True)
class ActuatorCheckConfig:
    """The failure detector's parameters (PX4's FD_ACT_* where PX4 has one) and PX4's flight
    termination circuit breaker, which the commander reads for the motor failure's action."""
    enabled: bool = param("FD_ACT_EN", True, 0, 1, "",
                          "actuator failure detection (rotors and servos from the vehicle's response)",
                          group=FAILURE_DETECTOR)
    motor_throttle: float = param("FD_ACT_MOT_THR", 0.2, 0.0, 1.0, "norm",
                                  "a rotor is checked only above this throttle (commanded speed / w_max)",
                                  group=FAILURE_DETECTOR)
    motor_residual: float = param("FD_ACT_MOT_RES", 0.3, 0.05, 2.0, "",
                                  "rotor failure residual: missing (or extra) squared speed, as a fraction "
                                  "of a rotor's hover w^2 (a rotor off: about 1)", group=FAILURE_DETECTOR)
    motor_timeout_ms: int = param("FD_ACT_MOT_TOUT", 100, 10, 10000, "ms",
                                  "a rotor residual held this long is a motor failure", group=FAILURE_DETECTOR)
    servo_residual: float = param("FD_ACT_SRV_RES", 8.0, 1.0, 1000.0, "rad/s^2",
                                  "servo failure residual: the torque the hinge did not get, over its inertia",
                                  group=FAILURE_DETECTOR)
    servo_timeout_ms: int = param("FD_ACT_SRV_TOUT", 60, 10, 10000, "ms",
                                  "a servo residual held this long is a servo failure", group=FAILURE_DETECTOR)
    termination_breaker: int = param("CBRK_FLIGHTTERM", 0, 0, CBRK_FLIGHTTERM_ENGAGED, "",
                                     f"flight termination circuit breaker: {CBRK_FLIGHTTERM_ENGAGED} disables "
                                     "termination (PX4's default), so a motor failure only lands; any other "
                                     "value (ours: 0) terminates on a motor failure", group=CIRCUIT_BREAKER)
    servo_terminate: bool = param("FD_ACT_SRV_ACT", False, 0, 1, "",
                                  "action on a servo failure: 0 Land (the default), 1 terminate (motors off, "
                                  "if the breaker allows: from 2 m it drops on its feet where it failed; a "
                                  "Land on the EKF tips over, docs/failures.md)", group=FAILURE_DETECTOR)

    @property
    def termination_enabled(self) -> bool:
        """A detected motor failure terminates the flight (the breaker is not engaged)."""
        return self.termination_breaker != CBRK_FLIGHTTERM_ENGAGED

    def terminates(self, kind: Kind) -> bool:
        """A detected failure of this kind terminates the flight (else it lands): a motor failure
        unless the breaker is engaged; a servo failure only with FD_ACT_SRV_ACT = 1 too."""
        return self.termination_enabled and (kind == "motor" or self.servo_terminate)


@dataclass(frozen=True)
class ActuatorFailure:
    """A detected failure: ``instance`` 1 or 2 as SYSTEM_MOTOR / SYSTEM_SERVO number them;
    ``text`` names it ("motor 1 (upper) failure", "servo 2 (roll) stuck")."""
    kind: Kind
    instance: int
    text: str


class ActuatorCheck:
    """Rotor and servo failure detection for one flight (module doc). ``dt``: the controller
    period (s; default the sensor clock's, at which the controller runs). ``config`` may be
    replaced at any time (a parameter set)."""

    def __init__(self, airframe: Airframe, config: ActuatorCheckConfig = ActuatorCheckConfig(),
                 dt: float | None = None):
        self.config = config
        self.dt = dt if dt is not None else 1.0 / airframe.sensors.imu.rate_hz
        self._p = airframe.dynamics_params()
        self._rotor, self._tau_max = airframe.rotor, airframe.servo.tau_max
        self._w_hover_sq = float(hover_input(airframe)[2]) ** 2
        self._airborne_z = airframe.rest_height + AIRBORNE_MARGIN_M
        nq, n = N_Q, max(1, round(WINDOW_S / self.dt))
        self._qs, self._qds = np.zeros((3, nq)), np.zeros((3, nq))  # the last three estimates, oldest first
        self._pred = np.zeros((2, nq))  # the model's accelerations over the last two periods
        self._rings, self._sums = np.zeros((2, n, nq)), np.zeros((2, nq))  # the two moving averages
        self._counters = np.zeros(5, dtype=np.int64)  # estimates seen, then (next slot, filled) per average
        self._scratch = (np.empty((nq, nq)), np.empty((nq, nq)), np.empty(nq), np.empty(nq), np.empty(nq),
                         np.empty(N_SCRATCH))
        self._aero = aero_coefficients(airframe)
        self._u = np.empty(4)  # the command as applied over the last period
        self._result = np.empty(4)  # servo deficits (rad/s^2), rotor deficits (rad^2/s^2)
        self.reset()

    def reset(self) -> None:
        """A new flight: nothing failed, the rotors stopped."""
        self._failed: list[ActuatorFailure] = []
        self._w = [0.0, 0.0]  # the modelled rotor speeds at the end of the last period, rad/s
        self._t: float | None = None  # the last step's sim time, s
        self._restart()

    @property
    def failed(self) -> tuple[ActuatorFailure, ...]:
        """The failures detected this flight, in order."""
        return tuple(self._failed)

    def _restart(self) -> None:
        """Forget the window (on the ground, disabled, after a gap): it fills again."""
        self._rings[:] = 0.0
        self._sums[:] = 0.0
        self._counters[:] = 0
        self._since: dict[tuple[Kind, int], float] = {}  # suspected since (sim s)
        self._angles: deque[tuple[float, np.ndarray]] = deque()  # (t, hinge angles) of the last STILL_SPAN_S

    def update(self, t: float, q: np.ndarray, qd: np.ndarray, u_prev: np.ndarray,
               measured: bool = True, velocity_aided: bool = True) -> list[ActuatorFailure]:
        """One armed step at sim time t (s): the estimate now and the command that acted over the
        last period. ``measured``: this step's IMU sample was delivered whole (not held: a held
        gyro shows no angular acceleration, then a jump, which no actuator explains), else the
        window starts again and nothing is judged. ``velocity_aided``: the estimated velocity
        is GPS-aided (a fix fused within VELOCITY_AIDED_S), else the servos are not judged (their
        aerodynamic load, from that velocity, moves the roll hinge's residual by about 58
        rad/s^2 per m/s of velocity error). Returns the failures detected at this step (each
        once per flight)."""
        if self._t is not None and not 0.5 * self.dt < t - self._t < 1.5 * self.dt:
            self._w = [0.0, 0.0]  # not called for a while (disarmed): the rotors stopped
            self._restart()
        self._t = t
        if not (all_finite(q) and all_finite(qd) and all_finite(u_prev)):
            self._restart()
            return []
        self._apply(u_prev)
        if not (measured and self.config.enabled and not self._failed and q[Z] > self._airborne_z):
            self._restart()
            return []
        if not _residual_step(q, qd, self._u, self.dt, self._p, self._aero, self._qs, self._qds, self._pred,
                              self._rings, self._sums, self._counters, *self._scratch, self._result):
            return []
        new = self._judge(t, q, velocity_aided)
        self._failed += new
        return new

    def _apply(self, u_prev: np.ndarray) -> None:
        """The command as the plant applies it over the last period into ``_u``: torques clipped
        to tau_max, the rotor speeds through their lag (RMS over the period, trapezoid in w^2)."""
        r, u, tau_max = self._rotor, self._u, self._tau_max
        for i in range(2):
            u[i] = min(max(float(u_prev[i]), -tau_max), tau_max)
            w0, target = self._w[i], min(max(float(u_prev[2 + i]), 0.0), r.w_max)
            w1 = target + (w0 - target) * math.exp(-self.dt / (r.tau_up if target > w0 else r.tau_down))
            self._w[i] = w1
            u[2 + i] = math.sqrt(0.5 * (w0 * w0 + w1 * w1))

    def _judge(self, t: float, q: np.ndarray, velocity_aided: bool) -> list[ActuatorFailure]:
        """This step's suspicions (from ``_result``) and the failures whose suspicion has lasted
        its timeout."""
        c, res = self.config, self._result
        servos, rotors = res[:2], res[2:] / self._w_hover_sq
        suspected: dict[tuple[Kind, int], bool] = {}
        for i in range(2):
            size = abs(rotors[i])
            suspected["motor", i + 1] = (size > c.motor_residual and size >= DOMINANCE * abs(rotors[1 - i])
                                         and self._u[2 + i] > c.motor_throttle * self._rotor.w_max)
        rotor_suspected = suspected["motor", 1] or suspected["motor", 2]
        for i in range(2):
            suspected["servo", i + 1] = (abs(servos[i]) > c.servo_residual and not rotor_suspected
                                         and velocity_aided)
        for key, now in suspected.items():
            if now:
                self._since.setdefault(key, t)
            else:
                self._since.pop(key, None)
        self._angles.append((t, q[HINGE:].copy()))
        while t - self._angles[0][0] > STILL_SPAN_S + 1e-9:
            self._angles.popleft()
        timeout_s = {"motor": c.motor_timeout_ms * 1e-3, "servo": c.servo_timeout_ms * 1e-3}
        return [self._failure(*key) for key, since in self._since.items() if t - since >= timeout_s[key[0]] - 1e-9]

    def _failure(self, kind: Kind, instance: int) -> ActuatorFailure:
        """The failure's report; a servo whose hinge moved less than SERVO_STILL_RAD over the last
        STILL_SPAN_S is "stuck" (an unpowered hinge that nothing moves looks the same)."""
        if kind == "motor":
            return ActuatorFailure(kind, instance, f"motor {instance} ({ROTORS[instance - 1]}) failure")
        angles = [a[instance - 1] for _, a in self._angles]
        still = max(angles) - min(angles) < SERVO_STILL_RAD
        return ActuatorFailure(kind, instance,
                               f"servo {instance} ({HINGES[instance - 1]}) {'stuck' if still else 'failure'}")


@jit
def _residual_step(q, qd, u, dt, p, aero_c, qs, qds, pred, rings, sums, counters, M, M_solve, h, Q, force,
                   aero_ws, result):
    """One step of the residual; True when ``result`` holds the window's: the servo deficits
    (rad/s^2: the hinge torque not delivered over the hinge's inertia) and the rotor deficits
    (rad^2/s^2: the squared speed each rotor did not deliver).

    q, qd: the estimate now; u: the command as applied over the last period. State: ``qs``,
    ``qds`` (3, 8) the last three estimates (oldest first); ``pred`` (2, 8) the model's
    accelerations over the last two periods, each from the estimate at its start under the
    command that acted; ``rings``, ``sums`` the two moving averages, ``counters`` [estimates seen
    (to 3), next slot and filled count of each average]. Per step, over the last two periods:
    the accelerations the estimate shows (the body's from the rate difference, the hinges' from
    the angle second difference; both equal the mean of the two periods' accelerations, exactly,
    when each is constant over its period) minus the model's mean, times the mass matrix at the
    middle estimate, is the generalized force the actuators did not deliver (N, N m); it is
    averaged twice over the window. Scratch: M, M_solve (8, 8), h, Q, force (8,)."""
    n_q = qs.shape[1]
    for k in range(2):
        qs[k, :] = qs[k + 1, :]
        qds[k, :] = qds[k + 1, :]
    qs[2, :] = q
    qds[2, :] = qd
    counters[0] = min(counters[0] + 1, 3)
    if counters[0] < 2:
        return False
    pred[0, :] = pred[1, :]
    input_forces(qs[1], u, p, Q)
    aero_forces_q_into(qs[1], qds[1], abs(u[2]) + abs(u[3]), STILL_AIR, aero_c, aero_ws, Q)
    accelerations_into(qs[1], qds[1], Q, p, M_solve, h, pred[1])
    if counters[0] < 3:
        return False
    for i in range(n_q):
        if i < HINGE:
            shown = (qds[2, i] - qds[0, i]) / (2.0 * dt)
        else:
            shown = (qs[2, i] - 2.0 * qs[1, i] + qs[0, i]) / (dt * dt)
        h[i] = shown - 0.5 * (pred[0, i] + pred[1, i])
    mass_matrix(qs[1], p, M)
    for i in range(n_q):
        acc = 0.0
        for j in range(n_q):
            acc += M[i, j] * h[j]
        force[i] = acc
    n = rings.shape[1]
    for stage in range(2):  # force <- the moving average of force
        slot, filled = counters[1 + 2 * stage], counters[2 + 2 * stage]
        for i in range(n_q):
            sums[stage, i] += force[i] - rings[stage, slot, i]
            rings[stage, slot, i] = force[i]
        counters[1 + 2 * stage] = (slot + 1) % n
        counters[2 + 2 * stage] = filled = min(filled + 1, n)
        if filled < n:
            return False
        for i in range(n_q):
            force[i] = sums[stage, i] / n
    result[0] = force[HINGE] / M[HINGE, HINGE]
    result[1] = force[HINGE + 1] / M[HINGE + 1, HINGE + 1]
    # the two rotors' columns in the vertical and yaw rows (thrust kf w^2, reaction +-kt w^2), per unit w^2
    u_unit = np.zeros(4)
    u_unit[2] = 1.0
    input_forces(qs[1], u_unit, p, Q)
    a, c = Q[Z], Q[PSI]
    u_unit[2], u_unit[3] = 0.0, 1.0
    input_forces(qs[1], u_unit, p, Q)
    b, d = Q[Z], Q[PSI]
    det = a * d - b * c
    result[2] = (d * force[Z] - b * force[PSI]) / det
    result[3] = (a * force[PSI] - c * force[Z]) / det
    return True
