"""Aerodynamic generalized forces (RotorPy's multirotor model, docs/model.md "Aerodynamics"),
one compiled function shared by the truth plant (sitl/plant.py, in wind) and the autopilot's
actuator check (autopilot/commander/actuator_check.py: ``aero_forces_q_into``).

Coordinates: the velocity coordinates nu = [v_B, omega_B, theta_p_dot, theta_r_dot] (body CoM
velocity and body rates in B FLU, hinge rates); the generalized force Q (8,) is in the same
coordinates (N in B, N m about the body CoM in B, N m on each hinge).
"""
from __future__ import annotations

import numpy as np

from coax_model.airframe import Airframe
from coax_model.dynamics import hover_input
from coax_model.jit import jit
from coax_model.kinematics import euler_rate_matrix_into, rotation_zyx_into

# Layout of the coefficient vector: 1/2 rho C_dA per body axis (kg/m), k_d, k_z (N s^2/m per
# rotor), the hub's height above the roll hinge (m), d2, d3 (m)
DRAG, K_D, K_Z, HUB, D2, D3, N_COEF = 0, 3, 4, 5, 6, 7, 8


def aero_coefficients(airframe: Airframe) -> np.ndarray:
    """The coefficient vector of ``aero_forces_into`` for an airframe."""
    a, geo = airframe.aero, airframe.geometry
    c = np.zeros(N_COEF)
    c[DRAG:DRAG + 3] = 0.5 * airframe.environment.air_density * np.asarray(a.body_cd_area)
    c[[K_D, K_Z, HUB, D2, D3]] = [a.rotor_drag, a.induced_k_z, airframe.hub_height, geo.d2, geo.d3]
    return c


@jit
def aero_forces_into(vx, vy, vz, omega, hinge, hinge_rate, w_sum, c, Q):
    """Add the aerodynamic generalized force to Q (8,).

    (vx, vy, vz): the body CoM's airspeed in B, m/s; omega (3,) body rates, rad/s; hinge,
    hinge_rate (2,) rad, rad/s; w_sum = |w1| + |w2|, rad/s; c: ``aero_coefficients``.
    Body drag F = -1/2 rho C_dA |v_a| v_a per B axis at the body CoM; on the two rotors (one hub,
    the disc centre, HUB along the motor z axis n from the roll hinge) F = -w_sum (k_d v_t + k_z
    v_n n), v_n = v_h . n and v_t = v_h - v_n n the hub's airspeed v_h normal to and in the disc
    plane: the H-force and the thrust lost climbing into the air. The hub's velocity comes from
    its whole Jacobian J = [I, -[l]x, dl_p, dl_r] and so does the generalized force J' F (in
    still air its power -F . v_h is never positive)."""
    speed = np.sqrt(vx * vx + vy * vy + vz * vz)
    Q[0] -= c[DRAG] * speed * vx
    Q[1] -= c[DRAG + 1] * speed * vy
    Q[2] -= c[DRAG + 2] * speed * vz
    kd, kz = c[K_D] * w_sum, c[K_Z] * w_sum
    if kd == 0.0 and kz == 0.0:
        return
    cp, sp = np.cos(hinge[0]), np.sin(hinge[0])
    cr, sr = np.cos(hinge[1]), np.sin(hinge[1])
    d2, d3, h = c[D2], c[D3], c[HUB]
    nx, ny, nz = sp * cr, -sr, cp * cr  # the motor z axis (disc normal) in B
    ex, ey, ez = h * nx, h * ny, h * nz  # the hub from the roll hinge
    lx, ly, lz = sp * d2 + ex, ey, d3 + cp * d2 + ez  # ... from the body CoM
    # dl/dtheta_p = e_y x (l - a3) = (lz - d3, 0, -lx); dl/dtheta_r = (cp, 0, -sp) x (e)
    rx, ry, rz = sp * ey, -sp * ex - cp * ez, cp * ey
    w0, w1, w2 = omega[0], omega[1], omega[2]
    tp, tr = hinge_rate[0], hinge_rate[1]
    hx = vx + w1 * lz - w2 * ly + (lz - d3) * tp + rx * tr
    hy = vy + w2 * lx - w0 * lz + ry * tr
    hz = vz + w0 * ly - w1 * lx - lx * tp + rz * tr
    vn = hx * nx + hy * ny + hz * nz
    f = (kd - kz) * vn  # F = -kd h + (kd - kz) vn n
    fx, fy, fz = -kd * hx + f * nx, -kd * hy + f * ny, -kd * hz + f * nz
    Q[0] += fx
    Q[1] += fy
    Q[2] += fz
    Q[3] += ly * fz - lz * fy
    Q[4] += lz * fx - lx * fz
    Q[5] += lx * fy - ly * fx
    Q[6] += (lz - d3) * fx - lx * fz
    Q[7] += rx * fx + ry * fy + rz * fz


N_SCRATCH = 32  # aero_forces_q_into's scratch: R 9, E 9, omega 3, the force in nu 8


@jit
def aero_forces_q_into(q, qd, w_sum, air_w, c, scratch, Q):
    """``aero_forces_into`` in the coordinates q = [r_W, phi, theta, psi, theta_p, theta_r] (W
    z-up, ZYX Euler angles) and their rates qd, with the air moving at air_w (3,; m/s, W): added
    to Q (8,) as the generalized force of those coordinates (R F on r_W, E' tau on the Euler
    angles, omega_B = E eta_dot)."""
    R = scratch[0:9].reshape((3, 3))
    E = scratch[9:18].reshape((3, 3))
    omega = scratch[18:21]
    Qn = scratch[21:29]
    rotation_zyx_into(q[3], q[4], q[5], R)
    euler_rate_matrix_into(q[3], q[4], E)
    for i in range(3):
        omega[i] = E[i, 0] * qd[3] + E[i, 1] * qd[4] + E[i, 2] * qd[5]
    Qn[:] = 0.0
    vx, vy, vz = qd[0] - air_w[0], qd[1] - air_w[1], qd[2] - air_w[2]
    aero_forces_into(R[0, 0] * vx + R[1, 0] * vy + R[2, 0] * vz,
                     R[0, 1] * vx + R[1, 1] * vy + R[2, 1] * vz,
                     R[0, 2] * vx + R[1, 2] * vy + R[2, 2] * vz,
                     omega, q[6:8], qd[6:8], w_sum, c, Qn)
    for i in range(3):
        Q[i] += R[i, 0] * Qn[0] + R[i, 1] * Qn[1] + R[i, 2] * Qn[2]
        Q[3 + i] += E[0, i] * Qn[3] + E[1, i] * Qn[4] + E[2, i] * Qn[5]
    Q[6] += Qn[6]
    Q[7] += Qn[7]


def has_aero(c: np.ndarray) -> bool:
    """Any aerodynamic coefficient of ``aero_coefficients``'s vector non-zero."""
    return bool(np.any(c[:HUB]))


def hover_aero_damping(airframe: Airframe) -> np.ndarray:
    """dQ/dnu (8, 8) of the aerodynamic force at hover in still air (hinges centred, the rotors at
    hover speed): the damping the rigid model's linearization lacks. Exact by unit differences
    of the rotor forces, which are linear in the hub's airspeed; the body drag has no
    first-order term at zero velocity. At hover nu and the Euler coordinates' rates coincide."""
    c, w_sum = aero_coefficients(airframe), 2.0 * float(hover_input(airframe)[2])
    c[DRAG:DRAG + 3] = 0.0
    D = np.zeros((8, 8))
    for j in range(8):
        nu = np.zeros(8)
        nu[j] = 1.0
        aero_forces_into(nu[0], nu[1], nu[2], nu[3:6], np.zeros(2), nu[6:8], w_sum, c, D[:, j])
    return D
