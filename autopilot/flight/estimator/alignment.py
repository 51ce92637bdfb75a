"""Ground alignment at rest: tilt from the averaged accelerometer, heading from the magnetometer.

The initial error covariance is propagated through the alignment itself, so that the unknown
accelerometer turn-on bias shows up as the tilt uncertainty it causes (bias / g, correlated with the
bias states) and the filter starts consistent. Frames: NED / FRD, quaternions [w, x, y, z].
"""
from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from autopilot.flight.estimator.config import EkfConfig
from autopilot.flight.estimator.kernels import (
    ERR_ACCEL_BIAS,
    ERR_BARO_OFFSET,
    ERR_GYRO_BIAS,
    ERR_POS,
    ERR_THETA,
    ERR_VEL,
    GYRO_BIAS,
    N_ERROR,
    N_NOMINAL,
    POS,
    QUAT,
)
from coax_model.frames import quat_from_R
from coax_model.kinematics import rot_x, rot_y, rotation_zyx
from coax_model.samples import ImuSample


def attitude_from_vectors(f_frd: np.ndarray, m_frd: np.ndarray, declination: float) -> np.ndarray:
    """Rotation FRD -> NED of a vehicle at rest from its specific force (m/s^2) and magnetic field.

    Roll and pitch make the body z axis point along -f; yaw puts the horizontal field at
    `declination` (rad, east of north). Any units for the field.
    """
    roll = math.atan2(-f_frd[1], -f_frd[2])
    pitch = math.atan2(f_frd[0], math.hypot(f_frd[1], f_frd[2]))
    m_level = rot_y(pitch) @ rot_x(roll) @ m_frd
    yaw = declination - math.atan2(m_level[1], m_level[0])
    return rotation_zyx(roll, pitch, yaw)


def _rotation_jacobian(attitude: Callable[[np.ndarray], np.ndarray], v: np.ndarray, h: float) -> np.ndarray:
    """(3, 3) d(rotation vector, NED)/dv of a rotation-valued function, by central differences (step h)."""
    J = np.empty((3, 3))
    for i in range(3):
        e = np.zeros(3)
        e[i] = h
        J[:, i] = Rotation.from_matrix(attitude(v + e) @ attitude(v - e).T).as_rotvec() / (2 * h)
    return J


@dataclass(frozen=True)
class Alignment:
    """Initial nominal state, error covariance and baro reference at time t."""
    t: float  # s, time of the last IMU sample averaged
    dt: float  # mean IMU interval, s
    x: np.ndarray  # (N_NOMINAL,) nominal state (kernels layout)
    P: np.ndarray  # (N_ERROR, N_ERROR) error covariance
    baro_ref_m: float  # pressure altitude (m AMSL) that reads as height -x[2]


class Aligner:
    """Averages IMU, magnetometer and baro samples (and keeps the last GPS fix) at rest."""

    def __init__(self, config: EkfConfig) -> None:
        self.config = config
        self.t0 = math.nan
        self.t = math.nan
        self._n_imu = 0
        self._gyro = np.zeros(3)
        self._accel = np.zeros(3)
        self._mag = np.zeros(3)
        self._n_mag = 0
        self._baro = 0.0
        self._n_baro = 0
        self._gps: tuple[np.ndarray, float] | None = None

    def add_imu(self, imu: ImuSample) -> None:
        if self._n_imu == 0:
            self.t0 = imu.t
        self.t = imu.t
        self._n_imu += 1
        self._gyro += imu.gyro_frd
        self._accel += imu.accel_frd

    def add_mag(self, field_frd: np.ndarray) -> None:
        self._n_mag += 1
        self._mag += field_frd

    def add_baro(self, pressure_alt_m: float) -> None:
        self._n_baro += 1
        self._baro += pressure_alt_m

    def add_gps(self, pos_ne: np.ndarray, std_h: float) -> None:
        """Latest 3D fix: north, east position (m, about home) and its 1-sigma noise per axis (m)."""
        self._gps = (pos_ne, std_h)

    @property
    def ready(self) -> bool:
        return (self._n_imu > 1 and self.t - self.t0 >= self.config.align_time_s
                and self._n_mag > 0 and self._n_baro > 0)

    def solve(self) -> Alignment:
        """The initial state; call once `ready`."""
        cfg = self.config
        span = self.t - self.t0
        f = self._accel / self._n_imu
        m = self._mag / self._n_mag
        decl = cfg.mag_declination_rad
        R = attitude_from_vectors(f, m, decl)
        # Horizontal position from the last fix (or home); height: the vehicle aligns at home height.
        pos = np.array([0.0, 0.0, -cfg.align_height_m])
        std_h = cfg.init_pos_std_m
        if self._gps is not None:
            pos[0:2], std_h = self._gps
        pos_var = np.array([std_h, std_h, cfg.align_height_std_m]) ** 2
        x = np.zeros(N_NOMINAL)
        x[POS] = pos
        x[QUAT] = quat_from_R(R)
        x[GYRO_BIAS] = self._gyro / self._n_imu  # at rest the mean gyro is its bias (earth rate ignored)

        # Errors of the averaged inputs: accel mean = truth + bias + noise, mag mean = truth + noise.
        J_f = _rotation_jacobian(lambda v: attitude_from_vectors(v, m, decl), f, 1e-4)
        J_m = _rotation_jacobian(lambda v: attitude_from_vectors(f, v, decl), m, 1e-4 * float(np.linalg.norm(m)))
        var_ba = cfg.accel_bias_init_std ** 2
        var_f = var_ba + cfg.accel_noise ** 2 / span
        var_m = cfg.mag_std_gauss ** 2 / self._n_mag
        P = np.zeros((N_ERROR, N_ERROR))
        P[ERR_POS, ERR_POS] = np.diag(pos_var)
        P[ERR_VEL, ERR_VEL] = np.eye(3) * cfg.init_vel_std_mps ** 2
        P[ERR_THETA, ERR_THETA] = var_f * J_f @ J_f.T + var_m * J_m @ J_m.T  # dtheta = -(J_f e_f + J_m e_m)
        P[ERR_THETA, ERR_ACCEL_BIAS] = -var_ba * J_f
        P[ERR_ACCEL_BIAS, ERR_THETA] = P[ERR_THETA, ERR_ACCEL_BIAS].T
        P[ERR_GYRO_BIAS, ERR_GYRO_BIAS] = np.eye(3) * cfg.gyro_noise ** 2 / span
        P[ERR_ACCEL_BIAS, ERR_ACCEL_BIAS] = np.eye(3) * var_ba
        # The baro reference makes the baro read align_height_m, so its offset (baro height minus
        # true height) is minus the height error plus the error of the averaged baro.
        down, baro = ERR_POS.start + 2, ERR_BARO_OFFSET
        P[baro, baro] = pos_var[2] + cfg.baro_std_m ** 2 / self._n_baro
        P[down, baro] = P[baro, down] = pos_var[2]
        return Alignment(self.t, span / (self._n_imu - 1), x, P, self._baro / self._n_baro + pos[2])
