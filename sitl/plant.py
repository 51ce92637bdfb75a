"""The truth plant: rigid-body dynamics + actuators + hinge stops + ground, fixed-step RK4.

State X (18,) = [q (8), qd (8), w1, w2]: q = [x, y, z, phi, theta, psi, theta_p, theta_r]
(body CoM in the z-up frame W, m; ZYX Euler angles and hinge angles, rad), qd their rates
(Euler-angle rates, not body rates), w1, w2 the rotor speeds (rad/s). A command is
[tau_p, tau_r, w1, w2] (N m, N m, rad/s). No I/O, no clock: the caller steps it.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from coax_model.airframe import Airframe
from coax_model.dynamics import accelerations_into, energy, input_forces
from coax_model.jit import jit
from coax_model.kinematics import euler_rate_matrix_into, rotation_zyx_into

STATE_NAMES = ("x", "y", "z", "phi", "theta", "psi", "theta_p", "theta_r",
               "x_dot", "y_dot", "z_dot", "phi_dot", "theta_dot", "psi_dot", "theta_p_dot",
               "theta_r_dot")
N_X = 18

# Layout of the packed configuration vector passed to the compiled kernel.
(_IDEAL, _TAU_UP, _TAU_DOWN, _W_MAX, _TAU_MAX, _LIM_P, _LIM_R, _K_STOP, _C_STOP,
 _GROUND, _K_G, _C_G, _MU, _V_EPS, _REACH, _N_CFG) = range(16)


@dataclass(frozen=True)
class PlantOptions:
    """Switches of the truth plant. ``dt=None`` takes the airframe's physics rate."""
    ideal_actuators: bool = False  # apply commands exactly: no rotor lag, no saturation
    ground: bool = True  # flat ground at z = 0 with the airframe's landing points
    dt: float | None = None  # integration step, s


@jit
def _applied(X, cmd, cfg, u):
    """Inputs the rigid body sees: clipped servo torques and the rotor-speed states."""
    if cfg[_IDEAL] > 0.5:
        u[:] = cmd
        return
    t = cfg[_TAU_MAX]
    u[0] = min(max(cmd[0], -t), t)
    u[1] = min(max(cmd[1], -t), t)
    u[2] = X[16]
    u[3] = X[17]


@jit
def _stops(q, qd, cfg, Q):
    for i, lim in ((6, cfg[_LIM_P]), (7, cfg[_LIM_R])):
        if q[i] > lim:
            Q[i] -= max(0.0, cfg[_K_STOP] * (q[i] - lim) + cfg[_C_STOP] * qd[i])
        elif q[i] < -lim:
            Q[i] += max(0.0, cfg[_K_STOP] * (-lim - q[i]) - cfg[_C_STOP] * qd[i])


@jit
def _contact(q, qd, cfg, legs, Q, ws):
    """Spring-damper normal force and regularised Coulomb friction at each landing point."""
    if q[2] > cfg[_REACH]:
        return  # no landing point can touch the ground
    R = ws[84:93].reshape((3, 3))
    E = ws[93:102].reshape((3, 3))
    wb = ws[102:105]
    rotation_zyx_into(q[3], q[4], q[5], R)
    euler_rate_matrix_into(q[3], q[4], E)
    for i in range(3):
        wb[i] = E[i, 0] * qd[3] + E[i, 1] * qd[4] + E[i, 2] * qd[5]  # body rates, body frame
    for k in range(legs.shape[0]):
        lx, ly, lz = legs[k, 0], legs[k, 1], legs[k, 2]
        depth = -(q[2] + R[2, 0] * lx + R[2, 1] * ly + R[2, 2] * lz)
        if depth <= 0.0:
            continue
        # point velocity v = v_cm + R (w_b x l)
        cx = wb[1] * lz - wb[2] * ly
        cy = wb[2] * lx - wb[0] * lz
        cz = wb[0] * ly - wb[1] * lx
        vx = qd[0] + R[0, 0] * cx + R[0, 1] * cy + R[0, 2] * cz
        vy = qd[1] + R[1, 0] * cx + R[1, 1] * cy + R[1, 2] * cz
        vz = qd[2] + R[2, 0] * cx + R[2, 1] * cy + R[2, 2] * cz
        fn = cfg[_K_G] * depth - cfg[_C_G] * vz
        if fn <= 0.0:
            continue
        scale = -cfg[_MU] * fn / np.sqrt(vx * vx + vy * vy + cfg[_V_EPS] * cfg[_V_EPS])
        fx, fy = scale * vx, scale * vy
        Q[0] += fx
        Q[1] += fy
        Q[2] += fn
        # body-frame force R^T F, torque l x R^T F, generalized force E^T (l x R^T F)
        bx = R[0, 0] * fx + R[1, 0] * fy + R[2, 0] * fn
        by = R[0, 1] * fx + R[1, 1] * fy + R[2, 1] * fn
        bz = R[0, 2] * fx + R[1, 2] * fy + R[2, 2] * fn
        tx = ly * bz - lz * by
        ty = lz * bx - lx * bz
        tz = lx * by - ly * bx
        Q[3] += E[0, 0] * tx + E[1, 0] * ty + E[2, 0] * tz
        Q[4] += E[0, 1] * tx + E[1, 1] * ty + E[2, 1] * tz
        Q[5] += E[0, 2] * tx + E[1, 2] * ty + E[2, 2] * tz


@jit
def _rhs(X, cmd, p, cfg, legs, dX, ws):
    """dX/dt; ws is caller-owned scratch of length _N_WS."""
    q = X[:8]
    qd = X[8:16]
    u = ws[:4]
    Q = ws[4:12]
    h = ws[12:20]
    M = ws[20:84].reshape((8, 8))
    _applied(X, cmd, cfg, u)
    if cfg[_IDEAL] > 0.5:
        dX[16] = 0.0
        dX[17] = 0.0
    else:
        for k in range(2):
            wc = min(max(cmd[2 + k], 0.0), cfg[_W_MAX])
            tau = cfg[_TAU_UP] if wc > X[16 + k] else cfg[_TAU_DOWN]
            dX[16 + k] = (wc - X[16 + k]) / tau
    input_forces(q, u, p, Q)
    _stops(q, qd, cfg, Q)
    if cfg[_GROUND] > 0.5:
        _contact(q, qd, cfg, legs, Q, ws)
    dX[:8] = qd
    accelerations_into(q, qd, Q, p, M, h, dX[8:16])


_N_WS = 105


@jit
def _rk4(X, cmd, p, cfg, legs, dt, n):
    """Advance X in place by n RK4 steps of dt with the command held (zero-order hold)."""
    k = np.empty((4, N_X))
    Xs = np.empty(N_X)
    ws = np.empty(_N_WS)
    for _ in range(n):
        if cfg[_IDEAL] > 0.5:
            X[16] = cmd[2]
            X[17] = cmd[3]
        _rhs(X, cmd, p, cfg, legs, k[0], ws)
        for i in range(N_X):
            Xs[i] = X[i] + 0.5 * dt * k[0, i]
        _rhs(Xs, cmd, p, cfg, legs, k[1], ws)
        for i in range(N_X):
            Xs[i] = X[i] + 0.5 * dt * k[1, i]
        _rhs(Xs, cmd, p, cfg, legs, k[2], ws)
        for i in range(N_X):
            Xs[i] = X[i] + dt * k[2, i]
        _rhs(Xs, cmd, p, cfg, legs, k[3], ws)
        for i in range(N_X):
            X[i] += dt / 6.0 * (k[0, i] + 2.0 * k[1, i] + 2.0 * k[2, i] + k[3, i])


class Plant:
    """Truth dynamics of one vehicle. ``step(cmd, n)`` advances n physics steps of ``dt``."""

    def __init__(self, airframe: Airframe, options: PlantOptions = PlantOptions(),
                 x0: np.ndarray | None = None):
        self.airframe = airframe
        self.options = options
        self.dt = options.dt if options.dt is not None else 1.0 / airframe.physics.rate_hz
        self.params = airframe.dynamics_params()
        r, s, c = airframe.rotor, airframe.servo, airframe.contact
        cfg = np.zeros(_N_CFG)
        cfg[[_IDEAL, _TAU_UP, _TAU_DOWN, _W_MAX, _TAU_MAX, _LIM_P, _LIM_R, _K_STOP, _C_STOP,
             _GROUND, _K_G, _C_G, _MU, _V_EPS, _REACH]] = [
            float(options.ideal_actuators), r.tau_up, r.tau_down, r.w_max, s.tau_max,
            s.limit_pitch, s.limit_roll, s.stop_stiffness, s.stop_damping,
            float(options.ground), c.stiffness, c.damping, c.friction, c.slip_speed,
            max(float(np.linalg.norm(pt)) for pt in c.points)]
        self._cfg = cfg
        self._legs = np.array(c.points, dtype=float)
        self.state = np.zeros(N_X) if x0 is None else np.array(x0, dtype=float)
        if x0 is None and options.ground:
            self.state[2] = airframe.rest_height
        self.t = 0.0
        self._cmd = np.zeros(4)

    @property
    def q(self) -> np.ndarray:
        return self.state[:8]

    @property
    def qd(self) -> np.ndarray:
        return self.state[8:16]

    @property
    def rotor_speeds(self) -> np.ndarray:
        return self.state[16:18]

    def step(self, cmd, n: int = 1, dt: float | None = None) -> None:
        """Hold cmd = [tau_p, tau_r, w1, w2] for n steps of dt (default: the plant's dt)."""
        self._cmd[:] = cmd
        h = self.dt if dt is None else dt
        _rk4(self.state, self._cmd, self.params, self._cfg, self._legs, h, n)
        self.t += n * h

    def applied_inputs(self, cmd=None) -> np.ndarray:
        """[tau_p, tau_r, w1, w2] as the rigid body receives them under cmd (default: last)."""
        u = np.empty(4)
        c = self._cmd if cmd is None else np.asarray(cmd, float)
        _applied(self.state, c, self._cfg, u)
        return u

    def derivative(self, cmd=None) -> np.ndarray:
        """dX/dt at the current state under cmd (default: the last command)."""
        dX = np.empty(N_X)
        c = self._cmd if cmd is None else np.asarray(cmd, float)
        _rhs(self.state, c, self.params, self._cfg, self._legs, dX, np.empty(_N_WS))
        return dX

    def energy(self) -> float:
        """Kinetic + gravitational potential energy of the four bodies, J."""
        T, V = energy(self.q, self.qd, self.params)
        return T + V
