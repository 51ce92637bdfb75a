"""Numba kernels of the EKF hot path: nominal-state propagation, covariance prediction, injection.

The state layout is defined here, once (every other module indexes the state through these
names): the nominal state x (N_NOMINAL,) in the NED local frame / FRD body, and the error state
dx (N_ERROR,) with true = nominal (+) error, attitude error dtheta in NED (R_true = Exp(dtheta)
R_est). Slices for blocks, ints for scalars: numba freezes both as constants.

The quaternion -> rotation map is coax_model.frames.R_from_unit_quat (compiled there). Compiled
with the project's ``jit`` (``COAX_NO_JIT=1`` runs them as plain Python).
"""
from __future__ import annotations

import math

import numpy as np

from coax_model.frames import R_from_unit_quat
from coax_model.jit import jit

# Nominal state x
POS = slice(0, 3)  # position, m (NED, about home)
VEL = slice(3, 6)  # velocity, m/s (NED)
QUAT = slice(6, 10)  # attitude quaternion [w, x, y, z], FRD -> NED
GYRO_BIAS = slice(10, 13)  # rad/s (FRD)
ACCEL_BIAS = slice(13, 16)  # m/s^2 (FRD)
BARO_OFFSET = 16  # baro height minus true height, m
N_NOMINAL = 17
# Error state dx
ERR_POS = slice(0, 3)  # dp, m
ERR_VEL = slice(3, 6)  # dv, m/s
ERR_THETA = slice(6, 9)  # dtheta, rad (NED axes)
ERR_GYRO_BIAS = slice(9, 12)  # rad/s
ERR_ACCEL_BIAS = slice(12, 15)  # m/s^2
ERR_BARO_OFFSET = 15  # m
N_ERROR = 16


rotation = R_from_unit_quat  # (3, 3) rotation FRD -> NED of a unit quaternion [w, x, y, z]
NO_ACCEL = np.full(3, np.nan)  # an IMU step predicted without the accel: an unaccelerated vehicle


@jit
def _rotate_quat(q: np.ndarray, rx: float, ry: float, rz: float, left: bool) -> None:
    """q <- Exp(r) * q (left, r in NED) or q * Exp(r) (right, r in FRD), renormalised; r in rad."""
    a2 = rx * rx + ry * ry + rz * rz
    if a2 < 1e-12:
        c, s = 1.0 - a2 / 8.0, 0.5 - a2 / 48.0
    else:
        a = math.sqrt(a2)
        c, s = math.cos(0.5 * a), math.sin(0.5 * a) / a
    ew, ex, ey, ez = c, s * rx, s * ry, s * rz
    qw, qx, qy, qz = q[0], q[1], q[2], q[3]
    if left:
        aw, ax, ay, az, bw, bx, by, bz = ew, ex, ey, ez, qw, qx, qy, qz
    else:
        aw, ax, ay, az, bw, bx, by, bz = qw, qx, qy, qz, ew, ex, ey, ez
    w = aw * bw - ax * bx - ay * by - az * bz
    x = aw * bx + bw * ax + ay * bz - az * by
    y = aw * by + bw * ay + az * bx - ax * bz
    z = aw * bz + bw * az + ax * by - ay * bx
    n = math.sqrt(w * w + x * x + y * y + z * z)
    q[0], q[1], q[2], q[3] = w / n, x / n, y / n, z / n


@jit
def propagate(x: np.ndarray, gyro: np.ndarray, accel: np.ndarray, dt: float, g: float):
    """Advance the nominal state x in place over dt (s) with one IMU sample (FRD rad/s, m/s^2;
    an accel with a NaN, as NO_ACCEL: the specific force of an unaccelerated vehicle, -g).

    Returns (R, f_ned): the attitude and the bias-corrected specific force in NED (m/s^2) at the
    start of the step, which the covariance prediction linearises about.
    """
    R = rotation(x[QUAT])
    p, v, bg, ba = x[POS], x[VEL], x[GYRO_BIAS], x[ACCEL_BIAS]
    f = np.empty(3)
    if accel[0] != accel[0]:
        f[0], f[1], f[2] = 0.0, 0.0, -g
    else:
        for i in range(3):
            f[i] = (R[i, 0] * (accel[0] - ba[0]) + R[i, 1] * (accel[1] - ba[1])
                    + R[i, 2] * (accel[2] - ba[2]))
    for i in range(3):
        a = f[i] + (g if i == 2 else 0.0)
        p[i] += v[i] * dt + 0.5 * a * dt * dt
        v[i] += a * dt
    _rotate_quat(x[QUAT], (gyro[0] - bg[0]) * dt, (gyro[1] - bg[1]) * dt, (gyro[2] - bg[2]) * dt, False)
    return R, f


@jit
def predict(x: np.ndarray, P: np.ndarray, gyro: np.ndarray, accel: np.ndarray, dt: float, g: float,
            psd: np.ndarray) -> None:
    """One EKF prediction in place: x <- f(x, imu), P <- F P F^T + Q with F = I + A dt.

    A is sparse (dp/dv = I, dv/dtheta = -[f_ned x], dv/dba = -R, dtheta/dbg = -R), so F P F^T is
    applied as in-place row then column operations, ordered so each reads rows/columns not yet
    changed. Q = diag(psd) dt (psd: (N_ERROR,) from EkfConfig.process_noise_psd). Without the
    accel (NO_ACCEL) the velocity depends on neither attitude nor accel bias (dv/dtheta = dv/dba = 0).
    """
    R, f = propagate(x, gyro, accel, dt, g)
    if accel[0] != accel[0]:
        S, Ra = np.zeros((3, 3)), np.zeros((3, 3))
    else:
        S, Ra = np.array([[0.0, -f[2], f[1]], [f[2], 0.0, -f[0]], [-f[1], f[0], 0.0]]), R
    ip, iv, ith, ibg, iba = ERR_POS.start, ERR_VEL.start, ERR_THETA.start, ERR_GYRO_BIAS.start, ERR_ACCEL_BIAS.start
    n = P.shape[0]
    for j in range(n):  # rows: P <- F P
        for i in range(3):
            P[ip + i, j] += dt * P[iv + i, j]
        for i in range(3):
            acc = 0.0
            for k in range(3):
                acc += S[i, k] * P[ith + k, j] + Ra[i, k] * P[iba + k, j]
            P[iv + i, j] -= dt * acc
        for i in range(3):
            acc = 0.0
            for k in range(3):
                acc += R[i, k] * P[ibg + k, j]
            P[ith + i, j] -= dt * acc
    for j in range(n):  # columns: P <- P F^T
        for i in range(3):
            P[j, ip + i] += dt * P[j, iv + i]
        for i in range(3):
            acc = 0.0
            for k in range(3):
                acc += S[i, k] * P[j, ith + k] + Ra[i, k] * P[j, iba + k]
            P[j, iv + i] -= dt * acc
        for i in range(3):
            acc = 0.0
            for k in range(3):
                acc += R[i, k] * P[j, ibg + k]
            P[j, ith + i] -= dt * acc
    for i in range(n):
        P[i, i] += psd[i] * dt
        for j in range(i + 1, n):
            s = 0.5 * (P[i, j] + P[j, i])
            P[i, j] = s
            P[j, i] = s


@jit
def reintegrate(x_out: np.ndarray, x_src: np.ndarray, gyro: np.ndarray, accel: np.ndarray,
                dts: np.ndarray, start: int, count: int, g: float) -> None:
    """x_out <- x_src propagated through count samples of a ring buffer ((cap, 3) arrays) from start."""
    x_out[:] = x_src
    cap = dts.shape[0]
    for k in range(count):
        i = (start + k) % cap
        propagate(x_out, gyro[i], accel[i], dts[i], g)


@jit
def inject(x: np.ndarray, dx: np.ndarray) -> None:
    """Apply an error-state correction dx (N_ERROR,) to the nominal state x (N_NOMINAL,) in place."""
    p, v, bg, ba = x[POS], x[VEL], x[GYRO_BIAS], x[ACCEL_BIAS]
    dp, dv, dth, dbg, dba = dx[ERR_POS], dx[ERR_VEL], dx[ERR_THETA], dx[ERR_GYRO_BIAS], dx[ERR_ACCEL_BIAS]
    for i in range(3):
        p[i] += dp[i]
        v[i] += dv[i]
        bg[i] += dbg[i]
        ba[i] += dba[i]
    x[BARO_OFFSET] += dx[ERR_BARO_OFFSET]
    _rotate_quat(x[QUAT], dth[0], dth[1], dth[2], True)


@jit
def has_nan(v: np.ndarray) -> bool:
    """v (any shape) holds a NaN: an IMU vector not updated in its tick (the simulator link's
    cleared fields_updated group)."""
    for x in v.flat:
        if x != x:
            return True
    return False
