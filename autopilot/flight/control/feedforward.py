"""Reference state and input from a flat output (position to snap, yaw): the feedforward.

- Accelerating equilibrium: body z along f = a + g e_z, thrust m |f|, servos centred. For this
  vehicle it is exact at constant acceleration: the net thrust passes through the system CoM.
- Body rates from the jerk (differential flatness), converted to ZYX Euler rates.
- Servo pre-deflection (and the torques that hold it) from the snap, through the hover
  linearization: the hinge angles that give the required body angular acceleration with the
  hinges themselves at rest.
Frames: W z-up ENU, body FLU; angles rad, SI units. The math is one compiled function,
``feedforward_into``, called by the controller at every step.
"""
from __future__ import annotations

import math

import numpy as np

from coax_model.airframe import Airframe
from coax_model.jit import jit

# Layout of the constants vector of ``feedforward_into``.
_G, _MASS, _KF, _KT, _J_YAW, _W0, _N_CONST = range(7)


@jit
def feedforward_into(derivs, yaw3, c, servo_map, enabled, q, qd, u):
    """Fill q (8,), qd (8,), u (4,) from derivs (5, 3) = [pos, vel, acc, jerk, snap] and
    yaw3 = [yaw, yaw_rate, yaw_acc]. Disabled: hover attitude and hover input (the paper)."""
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
    n = math.sqrt(fx * fx + fy * fy + fz * fz)
    zx, zy, zz = fx / n, fy / n, fz / n
    cy, sy = math.cos(yaw3[0]), math.sin(yaw3[0])
    # ZYX: body x lies in the vertical plane of the heading, x = y_c x z normalised with
    # y_c = [-sin yaw, cos yaw, 0]; then y = z x x.
    xx, xy, xz = cy * zz, sy * zz, -sy * zy - cy * zx
    nx = math.sqrt(xx * xx + xy * xy + xz * xz)
    xx, xy, xz = xx / nx, xy / nx, xz / nx
    yx, yy, yz = zy * xz - zz * xy, zz * xx - zx * xz, zx * xy - zy * xx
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
    ssum = c[_MASS] * n / c[_KF]  # w1^2 + w2^2
    sdif = c[_J_YAW] * yaw3[2] / c[_KT]  # w1^2 - w2^2
    u[2] = math.sqrt(max(0.5 * (ssum + sdif), 0.0))
    u[3] = math.sqrt(max(0.5 * (ssum - sdif), 0.0))


def feedforward_constants(airframe: Airframe, A: np.ndarray, B: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(constants, servo_map) for ``feedforward_into`` from the hover linearization (A, B).

    servo_map solves rows phi_dd, theta_dd, theta_p_dd, theta_r_dd of the linear model for
    [theta_p, theta_r, tau_p, tau_r] given [alpha_x, alpha_y, 0, 0]. The yaw inertia follows
    from psi_dd = B[13, 2] dw1 about hover, i.e. J psi_dd = kt (w1^2 - w2^2).
    """
    S = np.array([[A[r, 6], A[r, 7], B[r, 0], B[r, 1]] for r in (11, 12, 14, 15)])
    c = np.zeros(_N_CONST)
    c[_G], c[_MASS] = airframe.environment.g, airframe.total_mass
    c[_KF], c[_KT] = airframe.rotor.kf, airframe.rotor.kt
    c[_W0] = math.sqrt(c[_MASS] * c[_G] / (2 * c[_KF]))
    c[_J_YAW] = 2 * c[_KT] * c[_W0] / B[13, 2]
    return c, np.linalg.inv(S)
