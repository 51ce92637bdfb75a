"""The truth plant: rigid-body dynamics + actuators + hinge stops + ground, fixed-step RK4.

The plant integrates the attitude as a unit quaternion with body rates (the quasi-velocity form
of ``coax_model.derive``: no singularity at any attitude). Its public view is the Euler state
X (18,) = [q (8), qd (8), w1, w2]: q = [x, y, z, phi, theta, psi, theta_p, theta_r] (body CoM in
the z-up frame W, m; ZYX Euler angles and hinge angles, rad), qd their rates (Euler-angle rates,
not body rates), w1, w2 the rotor speeds (rad/s); psi is continuous (unwrapped step to step),
phi lies in (-pi, pi], theta in [-pi/2, pi/2]. A command is [tau_p, tau_r, w1, w2] (N m, N m,
rad/s). No I/O, no clock: the caller steps it.

Contact points touch flat ground at z = 0: the feet, the hull, the mast's hinge point and the
rotor disc's rim (``coax_model.airframe.Contact``). ``Plant.crash`` records the first touch by
anything but a foot, or a foot faster than ``contact.crash_speed``. A non-finite command, or a
step whose result is not finite, stops the plant: the state stays the last finite one and
``Plant.fault`` says what happened and when (docs/model.md).

A hinge can be locked (``Plant.lock_hinges``: a servo stuck, ``sitl.failures``): its rate is set
to 0 and its acceleration is held at 0 as a constraint (the hinge's row and column of the mass
matrix are replaced by the identity's, so the other seven accelerations are those of the system
with that hinge rigid; the constraint torque is whatever it takes, the servo's tau_max does not
bound it). Unlocked, the kernel takes the very same path as before.

An external force can push the vehicle (``Plant.external_force_w``: N, in W z-up, acting at the
body CoM; a push, ``sitl.disturbance``, and later wind): its generalized force is R' F on the
body-CoM velocity v_B (B) and nothing on the rates or the hinges (no moment about the body CoM).
It is constant over each ``step`` call (zero-order hold, as the command); zero, the kernel takes
the very same path as without it.

Aerodynamic forces (the airframe's ``[aero]``, docs/model.md "Aerodynamics") act on the airspeed
v_a = v - ``Plant.air_velocity_w`` (m/s, W z-up; still air by default, held over each ``step``
like the command): the body drag at the body CoM, and the rotor drag (H-force) and the
induced-velocity thrust change at the rotor hub, through the hub's Jacobian (so they load the
hinges). With every coefficient zero the kernel takes the very same path as without them.

A CoM offset of the main body (the airframe's ``body.com_offset`` delta, m in B; docs/model.md
"CoM offset") adds the gravity moment of the body's weight at delta, delta x R' (0, 0, -m_body g),
to the body-rate forces. Only that moment: the generated model has every CoM on the hinge line,
so the offset's inertial coupling (m delta x a, under 20 % of the gravity term for 5 mm and
accelerations below 2 m/s^2) is neglected. A zero offset takes the very same path as before.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from coax_model._generated import PARAM_NAMES
from coax_model.aero import N_COEF, aero_coefficients, aero_forces_into, has_aero
from coax_model.airframe import Airframe
from coax_model.dynamics import (
    qv_accelerations_into,
    qv_applied_forces,
    qv_bias_forces,
    qv_energy,
    qv_mass_matrix,
    solve_spd,
)
from coax_model.frames import R_from_unit_quat, quat_from_R
from coax_model.jit import jit
from coax_model.kinematics import (
    euler_accelerations,
    euler_rate_matrix,
    euler_rates_into,
    quat_rotation_into,
    rot_x,
    rot_y,
    rotation_zyx,
)

STATE_NAMES = ("x", "y", "z", "phi", "theta", "psi", "theta_p", "theta_r",
               "x_dot", "y_dot", "z_dot", "phi_dot", "theta_dot", "psi_dot", "theta_p_dot",
               "theta_r_dot")
N_X = 18

# The integrated state Z (N_Z,), by offset: r_W (3, m), q_WB (4, unit quaternion [w, x, y, z]),
# theta_p, theta_r (rad), nu = [v_B (3, body CoM velocity in B, m/s), omega_B (3, body rates in
# B, rad/s), theta_p_dot, theta_r_dot (rad/s)], w1, w2 (rad/s).
_POS, _QUAT, _HINGE, _NU, _VEL, _OMEGA, _HINGE_RATE, _ROTOR, N_Z = 0, 3, 7, 9, 9, 12, 15, 17, 19

# Layout of the packed configuration vector passed to the compiled kernel.
(_IDEAL, _TAU_UP, _TAU_DOWN, _W_MAX, _TAU_MAX, _LIM_P, _LIM_R, _K_STOP, _C_STOP,
 _GROUND, _K_G, _C_G, _MU, _V_EPS, _REACH, _CRASH_SPEED, _LOCK_P, _LOCK_R) = range(18)
# 3 slots each: the external force [F_x, F_y, F_z] (N, W), the air's velocity (m/s, W); the
# body's CoM offset (3, m, B) and its weight m_body g (N); 1 if any aerodynamic coefficient is
# non-zero, then coax_model.aero's coefficient vector
_FORCE, _AIR, _COM, _WEIGHT, _AERO_ON, _AERO = 18, 21, 24, 27, 28, 29
_N_CFG = _AERO + N_COEF
_D2, _D3 = PARAM_NAMES.index("d2"), PARAM_NAMES.index("d3")

# Contact parts (the codes the kernel records) and their names in Crash.part.
FOOT, BODY, MAST, ROTOR = range(4)
CONTACT_PARTS = ("foot", "body", "mast", "rotor")

# What the kernel reports, by offset: status (_OK, _BAD_COMMAND, _NON_FINITE), and the crash:
# the part's code (-1 before any crash), the step of the call in which it touched, the body
# CoM speed at impact (m/s).
_STATUS, _CRASH_PART, _CRASH_STEP, _CRASH_SPEED_MPS = range(4)
_OK, _BAD_COMMAND, _NON_FINITE = 0.0, 1.0, 2.0


@dataclass(frozen=True)
class PlantOptions:
    """Switches of the truth plant. ``dt=None`` takes the airframe's physics rate."""
    ideal_actuators: bool = False  # apply commands exactly: no rotor lag, no saturation
    ground: bool = True  # flat ground at z = 0 with the airframe's contact points
    dt: float | None = None  # integration step, s


@dataclass(frozen=True)
class Crash:
    """The first ground contact that was not a landing."""
    t: float  # plant time at the start of the physics step in which it touched, s
    impact_speed_mps: float  # body CoM speed as it touched, m/s
    part: str  # what touched: "body" (hull), "mast" (hinge point), "rotor" (disc rim) or "foot"


@jit
def _applied(Z, cmd, cfg, u):
    """Inputs the rigid body sees: clipped servo torques and the rotor-speed states."""
    if cfg[_IDEAL] > 0.5:
        u[:] = cmd
        return
    t = cfg[_TAU_MAX]
    u[0] = min(max(cmd[0], -t), t)
    u[1] = min(max(cmd[1], -t), t)
    u[2] = Z[_ROTOR]
    u[3] = Z[_ROTOR + 1]


@jit
def _stops(Z, cfg, Q):
    for i, lim in ((0, cfg[_LIM_P]), (1, cfg[_LIM_R])):
        a, ad = Z[_HINGE + i], Z[_HINGE_RATE + i]
        if a > lim:
            Q[6 + i] -= max(0.0, cfg[_K_STOP] * (a - lim) + cfg[_C_STOP] * ad)
        elif a < -lim:
            Q[6 + i] += max(0.0, cfg[_K_STOP] * (-lim - a) - cfg[_C_STOP] * ad)


@jit
def _touch(Z, R, cfg, l, dl_p, dl_r, depth, part, Q, info, record):
    """Spring-damper normal force and regularised Coulomb friction at one point l (B, from the
    body CoM, m) that is ``depth`` (m, > 0) below the ground and moves with the hinges as
    dl_p theta_p_dot + dl_r theta_r_dot.

    The spring k depth acts through the point's whole Jacobian J = [I, -[l]x, dl_p, dl_r] (its
    generalized force J' R' F: conservative); damping and friction act as if the point were
    fixed to the body (velocity v + omega x l, force through J's body columns: dissipative).
    A rim point on the light roll hinge (about 10 g at the rim) would otherwise make the
    damping and the friction's slope too stiff for RK4 at the physics rate. Body-fixed points
    (dl = 0) see the plain spring-damper. With ``record``, a touch by a non-foot part, or a foot
    coming down faster than the crash speed, is recorded in info with the body CoM's speed (at
    the first RK4 stage that touches, before the contact has slowed it)."""
    w0, w1, w2 = Z[_OMEGA], Z[_OMEGA + 1], Z[_OMEGA + 2]
    vx, vy, vz = Z[_VEL], Z[_VEL + 1], Z[_VEL + 2]
    # the point's velocity as if fixed to the body, v + omega x l, in B; then in W
    bx = vx + w1 * l[2] - w2 * l[1]
    by = vy + w2 * l[0] - w0 * l[2]
    bz = vz + w0 * l[1] - w1 * l[0]
    ux = R[0, 0] * bx + R[0, 1] * by + R[0, 2] * bz
    uy = R[1, 0] * bx + R[1, 1] * by + R[1, 2] * bz
    uz = R[2, 0] * bx + R[2, 1] * by + R[2, 2] * bz
    if record and info[_CRASH_PART] < 0.0 and (part != FOOT or -uz > cfg[_CRASH_SPEED]):
        info[_CRASH_PART] = part
        info[_CRASH_SPEED_MPS] = np.sqrt(vx * vx + vy * vy + vz * vz)
    spring = cfg[_K_G] * depth
    fn = spring - cfg[_C_G] * uz
    if fn <= 0.0:
        return
    scale = -cfg[_MU] * fn / np.sqrt(ux * ux + uy * uy + cfg[_V_EPS] * cfg[_V_EPS])
    fx, fy = scale * ux, scale * uy
    # the force in B, F_B = R' F, and its generalized force [F_B; l x F_B] on the body
    gx = R[0, 0] * fx + R[1, 0] * fy + R[2, 0] * fn
    gy = R[0, 1] * fx + R[1, 1] * fy + R[2, 1] * fn
    gz = R[0, 2] * fx + R[1, 2] * fy + R[2, 2] * fn
    Q[0] += gx
    Q[1] += gy
    Q[2] += gz
    Q[3] += l[1] * gz - l[2] * gy
    Q[4] += l[2] * gx - l[0] * gz
    Q[5] += l[0] * gy - l[1] * gx
    # the spring on the hinges: dl . R' [0, 0, spring] (R' e_z is R's last row)
    Q[6] += spring * (dl_p[0] * R[2, 0] + dl_p[1] * R[2, 1] + dl_p[2] * R[2, 2])
    Q[7] += spring * (dl_r[0] * R[2, 0] + dl_r[1] * R[2, 1] + dl_r[2] * R[2, 2])


@jit
def _contact(Z, R, p, cfg, table, Q, info, record, ws):
    """Ground forces at the contact points of ``table`` (layout: _contact_table)."""
    if Z[_POS + 2] > cfg[_REACH]:
        return  # no contact point can touch the ground
    l, dl_p, dl_r = ws[0:3], ws[3:6], ws[6:9]
    z, ux, uy, uz = Z[_POS + 2], R[2, 0], R[2, 1], R[2, 2]  # height and W's up axis in B
    cp, sp = np.cos(Z[_HINGE]), np.sin(Z[_HINGE])
    cr, sr = np.cos(Z[_HINGE + 1]), np.sin(Z[_HINGE + 1])
    d2, d3 = p[_D2], p[_D3]
    for k in range(table.shape[0]):
        c0, c1, c2, part = table[k, 0], table[k, 1], table[k, 2], int(table[k, 3])
        if part != ROTOR:
            depth = -(z + ux * c0 + uy * c1 + uz * c2)
            if depth > 0.0:
                l[0], l[1], l[2] = c0, c1, c2
                dl_p[:] = 0.0
                dl_r[:] = 0.0
                _touch(Z, R, cfg, l, dl_p, dl_r, depth, part, Q, info, record)
            continue
        # a rim point: from the roll hinge, in B, Ry(theta_p) Rx(theta_r) c
        m1, m2 = cr * c1 - sr * c2, sr * c1 + cr * c2
        ex, ey, ez = cp * c0 + sp * m2, m1, -sp * c0 + cp * m2
        lx, ly, lz = sp * d2 + ex, ey, d3 + cp * d2 + ez
        depth = -(z + ux * lx + uy * ly + uz * lz)
        if depth > 0.0:
            l[0], l[1], l[2] = lx, ly, lz
            # pitch hinge: body y axis through (0, 0, d3); roll hinge: s1's x axis (cp, 0, -sp)
            dl_p[0], dl_p[1], dl_p[2] = lz - d3, 0.0, -lx
            dl_r[0], dl_r[1], dl_r[2] = sp * ey, -sp * ex - cp * ez, cp * ey
            _touch(Z, R, cfg, l, dl_p, dl_r, depth, ROTOR, Q, info, record)


@jit
def _aero(Z, R, u, cfg, Q):
    """The aerodynamic generalized force (coax_model.aero) on the airspeed v_B - R' v_air."""
    ax = R[0, 0] * cfg[_AIR] + R[1, 0] * cfg[_AIR + 1] + R[2, 0] * cfg[_AIR + 2]
    ay = R[0, 1] * cfg[_AIR] + R[1, 1] * cfg[_AIR + 1] + R[2, 1] * cfg[_AIR + 2]
    az = R[0, 2] * cfg[_AIR] + R[1, 2] * cfg[_AIR + 1] + R[2, 2] * cfg[_AIR + 2]
    aero_forces_into(Z[_VEL] - ax, Z[_VEL + 1] - ay, Z[_VEL + 2] - az, Z[_OMEGA:_OMEGA + 3],
                     Z[_HINGE:_HINGE + 2], Z[_HINGE_RATE:_HINGE_RATE + 2], abs(u[2]) + abs(u[3]),
                     cfg[_AERO:_AERO + N_COEF], Q)


@jit
def _com_moment(R, cfg, Q):
    """The gravity moment of the body's weight at its CoM offset delta: delta x F_B, F_B =
    R' (0, 0, -m_body g) = -m_body g (R's last row), on the body rates (module doc)."""
    dx, dy, dz = cfg[_COM], cfg[_COM + 1], cfg[_COM + 2]
    w = cfg[_WEIGHT]
    fx, fy, fz = -w * R[2, 0], -w * R[2, 1], -w * R[2, 2]
    Q[3] += dy * fz - dz * fy
    Q[4] += dz * fx - dx * fz
    Q[5] += dx * fy - dy * fx


_N_WS = 106  # kernel scratch: u 4, Q 8, h 8, M 64, zup 4, contact 9, R 9 (_rhs's layout)


@jit
def _rhs(Z, cmd, p, cfg, contacts, dZ, ws, info, record):
    """dZ/dt; ws is caller-owned scratch of length _N_WS."""
    u = ws[:4]
    Q = ws[4:12]
    h = ws[12:20]
    M = ws[20:84].reshape((8, 8))
    zup = ws[84:88]
    R = ws[97:106].reshape((3, 3))
    quat_rotation_into(Z[_QUAT:_QUAT + 4], R)
    s = Z[_HINGE:_HINGE + 2]
    _applied(Z, cmd, cfg, u)
    if cfg[_IDEAL] > 0.5:
        dZ[_ROTOR] = 0.0
        dZ[_ROTOR + 1] = 0.0
    else:
        for k in range(2):
            wc = min(max(cmd[2 + k], 0.0), cfg[_W_MAX])
            tau = cfg[_TAU_UP] if wc > Z[_ROTOR + k] else cfg[_TAU_DOWN]
            dZ[_ROTOR + k] = (wc - Z[_ROTOR + k]) / tau
    zup[0] = Z[_POS + 2]
    zup[1], zup[2], zup[3] = R[2, 0], R[2, 1], R[2, 2]
    qv_applied_forces(zup, s, u, p, Q)
    _stops(Z, cfg, Q)
    fx, fy, fz = cfg[_FORCE], cfg[_FORCE + 1], cfg[_FORCE + 2]
    if fx != 0.0 or fy != 0.0 or fz != 0.0:  # the external force at the body CoM: R' F on v_B
        for i in range(3):
            Q[i] += R[0, i] * fx + R[1, i] * fy + R[2, i] * fz
    if cfg[_AERO_ON] > 0.5:
        _aero(Z, R, u, cfg, Q)
    if cfg[_COM] != 0.0 or cfg[_COM + 1] != 0.0 or cfg[_COM + 2] != 0.0:
        _com_moment(R, cfg, Q)
    if cfg[_GROUND] > 0.5:
        _contact(Z, R, p, cfg, contacts, Q, info, record, ws[88:97])
    if cfg[_LOCK_P] > 0.5 or cfg[_LOCK_R] > 0.5:
        _locked_accelerations(s, Z[_NU:_NU + 8], Q, p, M, h, dZ[_NU:_NU + 8], cfg[_LOCK_P] > 0.5,
                              cfg[_LOCK_R] > 0.5)
    else:
        qv_accelerations_into(s, Z[_NU:_NU + 8], Q, p, M, h, dZ[_NU:_NU + 8])
    # kinematics: r_W' = R v_B, q' = q (x) [0, omega_B] / 2, hinge angles' = their rates
    for i in range(3):
        dZ[_POS + i] = R[i, 0] * Z[_VEL] + R[i, 1] * Z[_VEL + 1] + R[i, 2] * Z[_VEL + 2]
    qw, qx, qy, qz = Z[_QUAT], Z[_QUAT + 1], Z[_QUAT + 2], Z[_QUAT + 3]
    a, b, c = Z[_OMEGA], Z[_OMEGA + 1], Z[_OMEGA + 2]
    dZ[_QUAT] = 0.5 * (-qx * a - qy * b - qz * c)
    dZ[_QUAT + 1] = 0.5 * (qw * a + qy * c - qz * b)
    dZ[_QUAT + 2] = 0.5 * (qw * b + qz * a - qx * c)
    dZ[_QUAT + 3] = 0.5 * (qw * c + qx * b - qy * a)
    dZ[_HINGE] = Z[_HINGE_RATE]
    dZ[_HINGE + 1] = Z[_HINGE_RATE + 1]


@jit
def _locked_accelerations(s, nu, Q, p, M, h, out, lock_p, lock_r):
    """qv_accelerations_into with the locked hinges' accelerations constrained to 0: their rows
    and columns of M become the identity's and their right-hand sides 0 (M stays SPD; the
    constraint torque drops out with the row)."""
    qv_mass_matrix(s, p, M)
    qv_bias_forces(s, nu, p, h)
    for i in range(8):
        h[i] = Q[i] - h[i]
    for i, locked in ((6, lock_p), (7, lock_r)):
        if locked:
            for j in range(8):
                M[i, j] = 0.0
                M[j, i] = 0.0
            M[i, i] = 1.0
            h[i] = 0.0
    solve_spd(M, h, out)


@jit
def _euler_view(Z, X, R):
    """The Euler state X (N_X,) of Z (R: 3x3 scratch); psi continues X's previous psi (no
    jump at +-pi)."""
    quat_rotation_into(Z[_QUAT:_QUAT + 4], R)
    phi = np.arctan2(R[2, 1], R[2, 2])
    theta = np.arcsin(min(max(-R[2, 0], -1.0), 1.0))
    psi = np.arctan2(R[1, 0], R[0, 0])
    psi += 2.0 * np.pi * np.floor((X[5] - psi) / (2.0 * np.pi) + 0.5)
    X[0:3] = Z[_POS:_POS + 3]
    X[3], X[4], X[5] = phi, theta, psi
    X[6:8] = Z[_HINGE:_HINGE + 2]
    for i in range(3):
        X[8 + i] = R[i, 0] * Z[_VEL] + R[i, 1] * Z[_VEL + 1] + R[i, 2] * Z[_VEL + 2]
    euler_rates_into(phi, theta, Z[_OMEGA:_OMEGA + 3], X[11:14])
    X[14:16] = Z[_HINGE_RATE:_HINGE_RATE + 2]
    X[16:18] = Z[_ROTOR:_ROTOR + 2]


@jit
def _rk4(Z, cmd_in, cmd, p, cfg, contacts, dt, n, X, info):
    """Advance Z by up to n RK4 steps of dt with cmd_in held (zero-order hold), renormalising
    the quaternion after each; then write the Euler view X. Returns the steps taken: none for
    a non-finite cmd_in, and a step whose result is not finite is undone (info[_STATUS] says
    which). cmd keeps the last finite command."""
    for i in range(4):
        if not np.isfinite(cmd_in[i]):
            info[_STATUS] = _BAD_COMMAND
            return 0
    cmd[:] = cmd_in
    k = np.empty((4, N_Z))
    Zs = np.empty(N_Z)
    Z0 = np.empty(N_Z)
    ws = np.empty(_N_WS)
    record = info[_CRASH_PART] < 0.0
    for step in range(n):
        Z0[:] = Z
        if cfg[_IDEAL] > 0.5:
            Z[_ROTOR] = cmd[2]
            Z[_ROTOR + 1] = cmd[3]
        _rhs(Z, cmd, p, cfg, contacts, k[0], ws, info, record)
        for i in range(N_Z):
            Zs[i] = Z[i] + 0.5 * dt * k[0, i]
        _rhs(Zs, cmd, p, cfg, contacts, k[1], ws, info, record)
        for i in range(N_Z):
            Zs[i] = Z[i] + 0.5 * dt * k[1, i]
        _rhs(Zs, cmd, p, cfg, contacts, k[2], ws, info, record)
        for i in range(N_Z):
            Zs[i] = Z[i] + dt * k[2, i]
        _rhs(Zs, cmd, p, cfg, contacts, k[3], ws, info, record)
        if record and info[_CRASH_PART] >= 0.0:
            info[_CRASH_STEP] = step
            record = False
        for i in range(N_Z):
            Z[i] += dt / 6.0 * (k[0, i] + 2.0 * k[1, i] + 2.0 * k[2, i] + k[3, i])
        norm = np.sqrt(Z[_QUAT] ** 2 + Z[_QUAT + 1] ** 2 + Z[_QUAT + 2] ** 2 + Z[_QUAT + 3] ** 2)
        total = 0.0
        for i in range(N_Z):
            if _QUAT <= i < _QUAT + 4:
                Z[i] /= norm
            total += Z[i]
        if not np.isfinite(total):
            Z[:] = Z0
            info[_STATUS] = _NON_FINITE
            _euler_view(Z, X, ws[97:106].reshape((3, 3)))
            return step
    _euler_view(Z, X, ws[97:106].reshape((3, 3)))
    return n


@jit
def _world_acceleration(Z, dZ, out):
    """d/dt (R v_B) = R (v_B' + omega_B x v_B) into out (3,), m/s^2 in W."""
    R = R_from_unit_quat(Z[_QUAT:_QUAT + 4])
    w0, w1, w2 = Z[_OMEGA], Z[_OMEGA + 1], Z[_OMEGA + 2]
    v0, v1, v2 = Z[_VEL], Z[_VEL + 1], Z[_VEL + 2]
    a0 = dZ[_VEL] + w1 * v2 - w2 * v1
    a1 = dZ[_VEL + 1] + w2 * v0 - w0 * v2
    a2 = dZ[_VEL + 2] + w0 * v1 - w1 * v0
    for i in range(3):
        out[i] = R[i, 0] * a0 + R[i, 1] * a1 + R[i, 2] * a2


def _contact_table(airframe: Airframe) -> np.ndarray:
    """The contact points as the kernel reads them, one row [x, y, z, part] each: the feet, the
    hull and the mast's hinge point in B from the body CoM; the rotor rim's points (part ROTOR)
    in the motor-assembly frame from the roll hinge (m)."""
    c = airframe.contact
    a = 2 * np.pi * np.arange(c.rotor_points) / c.rotor_points
    rim_z = airframe.geometry.d1 + c.rotor_height
    rows = ([(*pt, FOOT) for pt in c.points] + [(*pt, BODY) for pt in c.hull]
            + [(0.0, 0.0, airframe.geometry.d3, MAST)]
            + [(c.rotor_radius * np.cos(x), c.rotor_radius * np.sin(x), rim_z, ROTOR) for x in a])
    return np.array(rows, dtype=float)


def contact_points(airframe: Airframe, theta_p: float = 0.0, theta_r: float = 0.0) -> np.ndarray:
    """Every contact point in B from the body CoM (feet, hull, mast, then the rotor rim), m,
    at the hinge angles theta_p, theta_r (rad)."""
    table = _contact_table(airframe)
    rim = table[:, 3] == ROTOR
    g = airframe.geometry
    R_1 = rot_y(theta_p)
    roll_hinge = np.array([0.0, 0.0, g.d3]) + R_1 @ np.array([0.0, 0.0, g.d2])
    points = table[:, :3].copy()
    points[rim] = roll_hinge + points[rim] @ (R_1 @ rot_x(theta_r)).T
    return points


def resting_height(airframe: Airframe, X: np.ndarray) -> float:
    """Body-CoM height (m) at which the vehicle at the attitude and hinge angles of the Euler
    state X rests on its lowest contact point, sunk as deep as the level vehicle's feet
    (``airframe.rest_height`` when level)."""
    up = rotation_zyx(*X[3:6])[2]
    lowest = float(np.min(contact_points(airframe, X[6], X[7]) @ up))
    feet = min(pt[2] for pt in airframe.contact.points)
    return airframe.rest_height + (feet - lowest)


class Plant:
    """Truth dynamics of one vehicle. ``step(cmd, n)`` advances n physics steps of ``dt``.

    ``state`` (and ``q``, ``qd``, ``rotor_speeds``) is the read-only Euler view; ``set_state``
    sets it. ``crash`` is None until the first crash (then a Crash, for good); ``fault`` is None
    until a non-finite command or state stops the plant (then one line saying what and when).
    """

    def __init__(self, airframe: Airframe, options: PlantOptions = PlantOptions(),
                 x0: np.ndarray | None = None):
        self.airframe = airframe
        self.options = options
        self.dt = options.dt if options.dt is not None else 1.0 / airframe.physics.rate_hz
        self.params = airframe.dynamics_params()
        r, s, c, geo = airframe.rotor, airframe.servo, airframe.contact, airframe.geometry
        self._contacts = _contact_table(airframe)
        reach = float(np.max(np.linalg.norm(self._contacts[:, :3], axis=1)
                             + (self._contacts[:, 3] == ROTOR) * (geo.d3 + geo.d2)))  # no point lies farther
        cfg = np.zeros(_N_CFG)
        cfg[[_IDEAL, _TAU_UP, _TAU_DOWN, _W_MAX, _TAU_MAX, _LIM_P, _LIM_R, _K_STOP, _C_STOP,
             _GROUND, _K_G, _C_G, _MU, _V_EPS, _REACH, _CRASH_SPEED]] = [
            float(options.ideal_actuators), r.tau_up, r.tau_down, r.w_max, s.tau_max,
            s.limit_pitch, s.limit_roll, s.stop_stiffness, s.stop_damping,
            float(options.ground), c.stiffness, c.damping, c.friction, c.slip_speed, reach,
            c.crash_speed]
        coef = aero_coefficients(airframe)
        cfg[_AERO:_AERO + N_COEF] = coef
        cfg[_AERO_ON] = float(has_aero(coef))
        cfg[_COM:_COM + 3] = airframe.body.com_offset
        cfg[_WEIGHT] = airframe.body.mass * airframe.environment.g
        self._cfg = cfg
        self._z = np.zeros(N_Z)
        self._x = np.zeros(N_X)  # the Euler view, written by the kernel
        self._view = self._x.view()
        self._view.flags.writeable = False
        self._info = np.array([_OK, -1.0, 0.0, 0.0])
        self._cmd_in = np.zeros(4)
        self._cmd = np.zeros(4)
        self.t = 0.0
        self.crash: Crash | None = None
        self.fault: str | None = None
        X = np.zeros(N_X) if x0 is None else np.asarray(x0, dtype=float)
        if x0 is None and options.ground:
            X[2] = airframe.rest_height
        self.set_state(X)

    @property
    def state(self) -> np.ndarray:
        """[q (8), qd (8), w1, w2], the Euler view (read-only; see the module doc)."""
        return self._view

    @property
    def q(self) -> np.ndarray:
        return self._view[:8]

    @property
    def qd(self) -> np.ndarray:
        return self._view[8:16]

    @property
    def rotor_speeds(self) -> np.ndarray:
        return self._view[16:18]

    @property
    def hinge_locks(self) -> tuple[bool, bool]:
        """(pitch, roll): which hinges are locked (see the module doc)."""
        return bool(self._cfg[_LOCK_P] > 0.5), bool(self._cfg[_LOCK_R] > 0.5)

    def lock_hinges(self, pitch: bool, roll: bool) -> None:
        """Lock (True) or free each hinge from now on; a hinge newly locked stops dead (its rate
        set to 0) at its present angle."""
        for i, (flag, lock) in enumerate(((_LOCK_P, pitch), (_LOCK_R, roll))):
            if lock and self._cfg[flag] < 0.5:
                self._z[_HINGE_RATE + i] = 0.0
                self._x[14 + i] = 0.0
            self._cfg[flag] = 1.0 if lock else 0.0

    @property
    def external_force_w(self) -> np.ndarray:
        """The external force on the body CoM, N in W z-up (a copy; see the module doc)."""
        return self._cfg[_FORCE:_FORCE + 3].copy()

    @external_force_w.setter
    def external_force_w(self, force) -> None:
        f = np.asarray(force, dtype=float)
        if f.shape != (3,) or not np.all(np.isfinite(f)):
            raise ValueError(f"an external force is 3 finite numbers (N, W), got {force!r}")
        self._cfg[_FORCE:_FORCE + 3] = f

    @property
    def air_velocity_w(self) -> np.ndarray:
        """The air's velocity at the vehicle, m/s in W z-up (ENU; a copy; see the module doc)."""
        return self._cfg[_AIR:_AIR + 3].copy()

    @air_velocity_w.setter
    def air_velocity_w(self, velocity) -> None:
        v = np.asarray(velocity, dtype=float)
        if v.shape != (3,) or not np.all(np.isfinite(v)):
            raise ValueError(f"an air velocity is 3 finite numbers (m/s, W), got {velocity!r}")
        self._cfg[_AIR:_AIR + 3] = v

    def set_state(self, X) -> None:
        """Set the state from an Euler state [q (8), qd (8), w1, w2] (``state`` reads it back)."""
        X = np.asarray(X, dtype=float)
        if X.shape != (N_X,) or not np.all(np.isfinite(X)):
            raise ValueError(f"a plant state is {N_X} finite numbers [q, qd, w1, w2], got {X!r}")
        phi, theta, psi = X[3:6]
        R = rotation_zyx(phi, theta, psi)
        z = self._z
        z[_POS:_POS + 3] = X[:3]
        z[_QUAT:_QUAT + 4] = quat_from_R(R)
        z[_HINGE:_HINGE + 2] = X[6:8]
        z[_VEL:_VEL + 3] = R.T @ X[8:11]
        z[_OMEGA:_OMEGA + 3] = euler_rate_matrix(phi, theta) @ X[11:14]
        z[_HINGE_RATE:_HINGE_RATE + 2] = X[14:16]
        z[_ROTOR:_ROTOR + 2] = X[16:18]
        self._x[:] = X

    @property
    def R_wb(self) -> np.ndarray:
        """Attitude: body FLU -> W (3x3)."""
        return R_from_unit_quat(self._z[_QUAT:_QUAT + 4])

    @property
    def omega_b(self) -> np.ndarray:
        """Body rates in B, rad/s (a copy)."""
        return self._z[_OMEGA:_OMEGA + 3].copy()

    @property
    def vel_w(self) -> np.ndarray:
        """Body CoM velocity in W, m/s (a copy)."""
        return self._x[8:11].copy()

    @property
    def acc_w(self) -> np.ndarray:
        """Body CoM acceleration d^2 r_W / dt^2 under the last command, m/s^2 (in free fall
        [0, 0, -g])."""
        out = np.empty(3)
        _world_acceleration(self._z, self._rates(), out)
        return out

    def step(self, cmd, n: int = 1, dt: float | None = None) -> None:
        """Hold cmd = [tau_p, tau_r, w1, w2] for n steps of dt (default: the plant's dt)."""
        if self.fault is not None:
            return
        self._cmd_in[:] = cmd
        h = self.dt if dt is None else dt
        t0 = self.t
        done = _rk4(self._z, self._cmd_in, self._cmd, self.params, self._cfg, self._contacts, h, n,
                    self._x, self._info)
        self.t += n * h if done == n else done * h
        info = self._info
        if self.crash is None and info[_CRASH_PART] >= 0.0:
            self.crash = Crash(t=t0 + float(info[_CRASH_STEP]) * h, impact_speed_mps=float(info[_CRASH_SPEED_MPS]),
                               part=CONTACT_PARTS[int(info[_CRASH_PART])])
        if info[_STATUS] == _BAD_COMMAND:
            values = ", ".join(f"{v:.4g}" for v in self._cmd_in)
            self.fault = f"non-finite command [{values}] at t = {self.t:.3f} s"
        elif info[_STATUS] == _NON_FINITE:
            self.fault = f"non-finite state after the step at t = {self.t:.3f} s"

    def _rates(self, cmd=None) -> np.ndarray:
        """dZ/dt at the current state under cmd (default: the last command)."""
        dZ = np.empty(N_Z)
        c = self._cmd if cmd is None else np.asarray(cmd, float)
        _rhs(self._z, c, self.params, self._cfg, self._contacts, dZ,
             np.empty(_N_WS), self._info.copy(), False)
        return dZ

    def applied_inputs(self, cmd=None) -> np.ndarray:
        """[tau_p, tau_r, w1, w2] as the rigid body receives them under cmd (default: last)."""
        u = np.empty(4)
        c = self._cmd if cmd is None else np.asarray(cmd, float)
        _applied(self._z, c, self._cfg, u)
        return u

    def derivative(self, cmd=None) -> np.ndarray:
        """d/dt of the Euler state under cmd (default: the last command); the Euler-angle
        accelerations are singular at theta = +-pi/2 (finite there, see kinematics)."""
        dZ = self._rates(cmd)
        X = self._x
        dX = np.empty(N_X)
        dX[:8] = X[8:16]
        _world_acceleration(self._z, dZ, dX[8:11])
        dX[11:14] = euler_accelerations(X[3], X[4], X[11:14], dZ[_OMEGA:_OMEGA + 3])
        dX[14:16] = dZ[_HINGE_RATE:_HINGE_RATE + 2]
        dX[16:18] = dZ[_ROTOR:_ROTOR + 2]
        return dX

    def energy(self) -> float:
        """Kinetic + gravitational potential energy of the four bodies, J."""
        z = self._z
        R = R_from_unit_quat(z[_QUAT:_QUAT + 4])
        out = np.empty(2)
        qv_energy(np.array([z[_POS + 2], *R[2]]), z[_HINGE:_HINGE + 2], z[_NU:_NU + 8], self.params, out)
        return float(out[0] + out[1])
