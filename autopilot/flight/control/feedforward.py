"""Reference state and input from a flat output (position to snap, yaw): the feedforward.

- Accelerating equilibrium: body z along f = a + g e_z, thrust m |f|, servos centred. For this
  vehicle it is exact at constant acceleration: the net thrust passes through the system CoM.
- Body rates from the jerk (differential flatness), converted to ZYX Euler rates.
- Servo pre-deflection (and the torques that hold it) from the snap, through the hover
  linearization: the hinge angles that give the required body angular acceleration with the
  hinges themselves at rest.
- Aerodynamics at the reference velocity in still air (the airframe's ``[aero]``, the plant's
  model, docs/model.md "Aerodynamics"; wind is left to the integrator): the body drag and the
  rotors' H-force join the force the thrust must balance (so they tilt the attitude); the
  thrust lost climbing into the air, k_z w v_n per rotor, is solved into the rotor speeds; and
  the H-force's moment about the CoM and its load on the hinges get a pre-deflection through the
  same linearization. Body rates still come from the still-air jerk. Zero coefficients: the
  feedforward without aerodynamics, exactly.
Frames: W z-up ENU, body FLU; angles rad, SI units. The math is one compiled function,
``feedforward_into``, called by the controller at every step.
"""
from __future__ import annotations

import math

import numpy as np

from coax_model.aero import DRAG, K_D, K_Z, aero_coefficients, has_aero
from coax_model.airframe import Airframe
from coax_model.dynamics import mass_matrix_at
from coax_model.jit import jit

# Layout of the constants vector of ``feedforward_into``.
_G, _MASS, _KF, _KT, _J_YAW, _W0, _AERO, _DRAG, _K_D, _K_Z, _N_CONST = 0, 1, 2, 3, 4, 5, 6, 7, 10, 11, 12
# _AERO: 1 if any aerodynamic coefficient is non-zero; _DRAG: 1/2 rho C_dA per body axis, kg/m


@jit
def _attitude(fx, fy, fz, yaw, axes):
    """Body axes (rows x, y, z of ``axes``, W) whose z is along f and whose x lies in the
    heading's vertical plane (ZYX): x = y_c x z normalised, y_c = [-sin yaw, cos yaw, 0]."""
    n = math.sqrt(fx * fx + fy * fy + fz * fz)
    zx, zy, zz = fx / n, fy / n, fz / n
    cy, sy = math.cos(yaw), math.sin(yaw)
    xx, xy, xz = cy * zz, sy * zz, -sy * zy - cy * zx
    nx = math.sqrt(xx * xx + xy * xy + xz * xz)
    xx, xy, xz = xx / nx, xy / nx, xz / nx
    axes[0, 0], axes[0, 1], axes[0, 2] = xx, xy, xz
    axes[1, 0], axes[1, 1], axes[1, 2] = zy * xz - zz * xy, zz * xx - zx * xz, zx * xy - zy * xx
    axes[2, 0], axes[2, 1], axes[2, 2] = zx, zy, zz
    return n


@jit
def _aero_force(v, c, axes, ws, hub):
    """At W velocity v in still air, with the rotor disc normal along axes[2] and ws = w1 + w2
    (rad/s): the body drag (returned, N, W) and the rotors' H-force in body x, y (-> hub, N)."""
    fx = fy = fz = 0.0
    speed = math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
    for i in range(3):
        vb = axes[i, 0] * v[0] + axes[i, 1] * v[1] + axes[i, 2] * v[2]
        d = -c[_DRAG + i] * speed * vb
        fx, fy, fz = fx + d * axes[i, 0], fy + d * axes[i, 1], fz + d * axes[i, 2]
        if i < 2:  # in the disc plane only
            hub[i] = -c[_K_D] * ws * vb
    return fx, fy, fz


@jit
def feedforward_into(derivs, yaw3, c, servo_map, hub_map, enabled, q, qd, u, scratch):
    """Fill q (8,), qd (8,), u (4,) from derivs (5, 3) = [pos, vel, acc, jerk, snap] and
    yaw3 = [yaw, yaw_rate, yaw_acc]; scratch (4, 3). Disabled: hover attitude and hover input
    (the paper)."""
    axes, hub = scratch[:3], scratch[3]
    for i in range(8):
        q[i] = 0.0
        qd[i] = 0.0
    for i in range(3):
        q[i] = derivs[0, i]
        qd[i] = derivs[1, i]
    q[5] = yaw3[0]
    qd[5] = yaw3[1]
    if not enabled:
        u[0], u[1], u[2], u[3] = 0.0, 0.0, c[_W0], c[_W0]
        return
    a, j, s = derivs[2], derivs[3], derivs[4]
    fx, fy, fz = a[0], a[1], a[2] + c[_G]
    n = _attitude(fx, fy, fz, yaw3[0], axes)
    ws = 0.0  # w1 + w2, rad/s
    if c[_AERO]:  # the thrust balances m (a + g e_z) minus the body drag
        ws = 2.0 * math.sqrt(c[_MASS] * n / (2.0 * c[_KF]))
        dx, dy, dz = _aero_force(derivs[1], c, axes, ws, hub)
        fx, fy, fz = fx - dx / c[_MASS], fy - dy / c[_MASS], fz - dz / c[_MASS]
        n = _attitude(fx, fy, fz, yaw3[0], axes)
        _aero_force(derivs[1], c, axes, ws, hub)  # the H-force on this attitude
    xx, xy, xz = axes[0, 0], axes[0, 1], axes[0, 2]
    yx, yy, yz = axes[1, 0], axes[1, 1], axes[1, 2]
    zx, zy, zz = axes[2, 0], axes[2, 1], axes[2, 2]
    phi = math.atan2(yz, zz)
    theta = math.asin(-xz)
    q[3], q[4] = phi, theta
    n_d = zx * j[0] + zy * j[1] + zz * j[2]
    zdx, zdy, zdz = (j[0] - n_d * zx) / n, (j[1] - n_d * zy) / n, (j[2] - n_d * zz) / n
    n_dd = zdx * j[0] + zdy * j[1] + zdz * j[2] + zx * s[0] + zy * s[1] + zz * s[2]
    zddx = (s[0] - n_dd * zx - 2 * n_d * zdx) / n
    zddy = (s[1] - n_dd * zy - 2 * n_d * zdy) / n
    zddz = (s[2] - n_dd * zz - 2 * n_d * zdz) / n
    p_b = -(zdx * yx + zdy * yy + zdz * yz)
    q_b = zdx * xx + zdy * xy + zdz * xz
    cf, sf, ct = math.cos(phi), math.sin(phi), math.cos(theta)
    r_b = (yaw3[1] * ct - q_b * sf) / cf
    qd[3] = p_b + (q_b * sf + r_b * cf) * math.tan(theta)  # Euler rates = E^-1 omega_B
    qd[4] = q_b * cf - r_b * sf
    # tilt angular acceleration z x z_dd (W), in body x and y
    awx, awy, awz = zy * zddz - zz * zddy, zz * zddx - zx * zddz, zx * zddy - zy * zddx
    ax = awx * xx + awy * xy + awz * xz
    ay = awx * yx + awy * yy + awz * yz
    q[6] = servo_map[0, 0] * ax + servo_map[0, 1] * ay
    q[7] = servo_map[1, 0] * ax + servo_map[1, 1] * ay
    u[0] = servo_map[2, 0] * ax + servo_map[2, 1] * ay
    u[1] = servo_map[3, 0] * ax + servo_map[3, 1] * ay
    thrust = c[_MASS] * n  # along the disc normal, N
    if c[_AERO]:  # the tilt and pre-deflection that balance the H-force and its moments
        for i in range(6):
            d = hub_map[i, 0] * hub[0] + hub_map[i, 1] * hub[1]
            if i < 4:
                q[3 + i + (i > 1)] += d  # phi, theta, theta_p, theta_r
            else:
                u[i - 4] += d
        # 2 kf w^2 - 2 k_z w v_n = thrust for equal rotors w; the loss then joins w1^2 + w2^2
        vn = zx * derivs[1, 0] + zy * derivs[1, 1] + zz * derivs[1, 2]
        w = (c[_K_Z] * vn + math.sqrt(c[_K_Z] ** 2 * vn * vn + 2.0 * c[_KF] * thrust)) / (2.0 * c[_KF])
        thrust += c[_K_Z] * 2.0 * w * vn
    ssum = thrust / c[_KF]  # w1^2 + w2^2
    sdif = c[_J_YAW] * yaw3[2] / c[_KT]  # w1^2 - w2^2
    u[2] = math.sqrt(max(0.5 * (ssum + sdif), 0.0))
    u[3] = math.sqrt(max(0.5 * (ssum - sdif), 0.0))


def feedforward_constants(airframe: Airframe, A: np.ndarray,
                          B: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(constants, servo_map, hub_map) for ``feedforward_into`` from the hover linearization (A, B).

    servo_map solves rows phi_dd, theta_dd, theta_p_dd, theta_r_dd of the linear model for
    [theta_p, theta_r, tau_p, tau_r] given [alpha_x, alpha_y, 0, 0]. The yaw inertia follows
    from psi_dd = B[13, 2] dw1 about hover, i.e. J psi_dd = kt (w1^2 - w2^2). hub_map (6, 2):
    the changes of [phi, theta, theta_p, theta_r, tau_p, tau_r] that cancel, in rows v_x', v_y'
    and those four, a force (x, y; body axes, N) at the rotor hub, whose generalized force at
    hover is J' F (``coax_model.aero``'s Jacobian with the hinges centred) and whose
    accelerations are M^-1 J' F: the steady tilt and hinge angles that carry the H-force.
    """
    S = np.array([[A[r, 6], A[r, 7], B[r, 0], B[r, 1]] for r in (11, 12, 14, 15)])
    servo_map = np.linalg.inv(S)
    c = np.zeros(_N_CONST)
    c[_G], c[_MASS] = airframe.environment.g, airframe.total_mass
    c[_KF], c[_KT] = airframe.rotor.kf, airframe.rotor.kt
    c[_W0] = math.sqrt(c[_MASS] * c[_G] / (2 * c[_KF]))
    c[_J_YAW] = 2 * c[_KT] * c[_W0] / B[13, 2]
    coef = aero_coefficients(airframe)
    c[_DRAG:_DRAG + 3] = coef[DRAG:DRAG + 3]
    c[_K_D], c[_K_Z] = coef[K_D], coef[K_Z]
    c[_AERO] = float(has_aero(coef))
    # the generalized force of a body-axis force (x, y) at the hub, hinges centred: coax_model.aero's
    # Jacobian there (J' F of ``_hub``; written out, d2 + h is 1 ulp from its lz - d3)
    geo, h = airframe.geometry, airframe.hub_height
    lever = geo.d3 + geo.d2 + h  # the hub above the body CoM, m
    J_t = np.zeros((8, 2))
    J_t[0, 0], J_t[1, 1] = 1.0, 1.0
    J_t[3, 1], J_t[4, 0] = -lever, lever
    J_t[6, 0], J_t[7, 1] = geo.d2 + h, -h
    qdd = np.linalg.solve(mass_matrix_at(np.zeros(8), airframe.dynamics_params()), J_t)
    rows = [8, 9, 11, 12, 14, 15]
    equilibrium = np.hstack([A[rows][:, [3, 4, 6, 7]], B[rows][:, :2]])
    hub_map = -np.linalg.solve(equilibrium, qdd[[0, 1, 3, 4, 6, 7]])
    return c, servo_map, hub_map
