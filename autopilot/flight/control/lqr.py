"""The LQR flight controller: discrete gain about hover, errors in a yaw-aligned frame,
integral action with anti-windup, feedforward from the reference, actuator limits.

Inputs per step (at the controller rate): coordinates q and rates qd (paper frames: W z-up,
ZYX Euler angles and their rates, hinge angles) and a reference (position to snap, yaw).
Output: the command [tau_p, tau_r, w1, w2] (N m, N m, rad/s), within the airframe's limits.
The per-step work is one compiled function (``_control_step``); gains are computed only in
``redesign``.
"""
from __future__ import annotations

import math

import numpy as np

from autopilot.flight.control.design import ControllerConfig, LqrDesign, design
from autopilot.flight.control.feedforward import feedforward_constants, feedforward_into
from autopilot.flight.trajectories import FlatOutput
from coax_model.airframe import Airframe
from coax_model.jit import jit


@jit
def _control_step(q, qd, derivs, yaw3, ffc, servo_map, hub_map, ff_ws, ff_on, K, n_plant, n_int, delay,
                  integral_w, u_prev, w_rot, decay, u_min, u_max, dt, int_lim, integrate,
                  q_ref, qd_ref, u_ref, z, u):
    """One step of the law u = u_ref - K z; updates integral_w, u_prev, w_rot in place and
    returns True if any command saturated."""
    feedforward_into(derivs, yaw3, ffc, servo_map, hub_map, ff_on, q_ref, qd_ref, u_ref, ff_ws)
    c, s = math.cos(q[5]), math.sin(q[5])
    for i in range(8):
        z[i] = q[i] - q_ref[i]
        z[8 + i] = qd[i] - qd_ref[i]
    d = z[5] + math.pi
    z[5] = d - 2 * math.pi * math.floor(d / (2 * math.pi)) - math.pi  # wrapped yaw error
    for o in (0, 8):  # W -> yaw-aligned frame
        ex, ey = z[o], z[o + 1]
        z[o], z[o + 1] = c * ex + s * ey, -s * ex + c * ey
    k = 16
    if n_plant == 18:
        z[16] = w_rot[0] - u_ref[2]
        z[17] = w_rot[1] - u_ref[3]
        k = 18
    if n_int:
        z[k] = c * integral_w[0] + s * integral_w[1]
        z[k + 1] = -s * integral_w[0] + c * integral_w[1]
        z[k + 2] = integral_w[2]
        k += 3
    if delay:
        for i in range(4):
            z[k + i] = u_prev[i] - u_ref[i]
    sat = False
    for i in range(4):
        acc = u_ref[i]
        for m in range(z.shape[0]):
            acc -= K[i, m] * z[m]
        v = min(max(acc, u_min[i]), u_max[i])
        sat = sat or v != acc
        u[i] = v
    if integrate and n_int and not sat:  # conditional integration + clamp (anti-windup)
        for i in range(3):
            integral_w[i] = min(max(integral_w[i] + dt * (q[i] - q_ref[i]), -int_lim), int_lim)
    for i in range(2):  # rotor speeds after this period (first-order lag on what acts now)
        w_c = u_prev[2 + i] if delay else u[2 + i]
        f = decay[0] if w_c > w_rot[i] else decay[1]
        w_rot[i] = w_c + (w_rot[i] - w_c) * f
    for i in range(4):
        u_prev[i] = u[i]
    return sat


class LqrController:
    """u = u_ref - K z with z = [dq, dqd, (dw), (integral), (u_prev - u_ref)] (see ``design``).

    The rotor speeds are not measured: the controller runs the rotors' first-order lag on its
    own commands (the airframe's up/down time constants) and feeds that estimate back.
    """

    def __init__(self, airframe: Airframe, config: ControllerConfig = ControllerConfig()):
        self.dt = 1.0 / config.rate_hz
        self.integral_w = np.zeros(3)  # integral of the position error in W, m s
        self.u_prev = np.zeros(4)
        self.rotor_speeds = np.zeros(2)  # estimate, rad/s
        self.q_ref, self.qd_ref, self.u_ref = np.zeros(8), np.zeros(8), np.zeros(4)
        self.saturated = False
        self.redesign(airframe, config)

    def redesign(self, airframe: Airframe, config: ControllerConfig) -> None:
        """Recompute the gain and the feedforward constants (a weight or the airframe changed)."""
        if 1.0 / config.rate_hz != self.dt:
            raise ValueError("the controller rate is fixed at construction")
        self.airframe, self.config = airframe, config
        self.design: LqrDesign = design(airframe, config)
        self._ffc, self._servo_map, self._hub_map = feedforward_constants(airframe, self.design.A,
                                                                          self.design.B)
        self._ff_ws = np.zeros((4, 3))
        s, r = airframe.servo, airframe.rotor
        self.u_min = np.array([-s.tau_max, -s.tau_max, 0.0, 0.0])
        self.u_max = np.array([s.tau_max, s.tau_max, r.w_max, r.w_max])
        self._decay = np.exp(-self.dt / np.array([r.tau_up, r.tau_down]))
        self._z = np.zeros(self.design.K.shape[1])
        self._u = np.zeros(4)

    def reset(self, rotor_speeds: np.ndarray | None = None) -> None:
        """Clear the integrator and the command memory (e.g. at arming)."""
        self.integral_w[:] = 0.0
        self.u_prev[:] = 0.0
        self.rotor_speeds[:] = 0.0 if rotor_speeds is None else rotor_speeds

    def update_arrays(self, q: np.ndarray, qd: np.ndarray, derivs: np.ndarray, yaw3: np.ndarray,
                      integrate: bool = True) -> np.ndarray:
        """One control step from a reference as arrays: derivs (5, 3) = [pos, vel, acc, jerk,
        snap] in W, yaw3 = [yaw, yaw_rate, yaw_acc]. ``integrate=False`` freezes the integrator
        (on the ground). Returns the command (a new array)."""
        d = self.design
        self.saturated = _control_step(
            q, qd, derivs, yaw3, self._ffc, self._servo_map, self._hub_map, self._ff_ws,
            self.config.feedforward, d.K,
            d.n_plant, d.n_int, d.delay_samples, self.integral_w, self.u_prev, self.rotor_speeds,
            self._decay, self.u_min, self.u_max, self.dt, self.config.integral_limit_m_s,
            integrate, self.q_ref, self.qd_ref, self.u_ref, self._z, self._u)
        return self._u.copy()

    def update(self, q: np.ndarray, qd: np.ndarray, flat: FlatOutput, integrate: bool = True) -> np.ndarray:
        """One control step from a FlatOutput reference."""
        return self.update_arrays(q, qd, flat.stack(), flat.yaw3(), integrate)
