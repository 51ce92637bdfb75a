"""What the estimator reports: the state estimate, per-sensor health and innovations.

Frames: NED local (origin at home), FRD body; quaternions [w, x, y, z] rotate FRD into NED.
"""
from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import numpy as np


class SensorHealth(enum.Enum):
    """Health of one aiding sensor, as a commander or SYS_STATUS reads it."""
    OK = "ok"  # last sample passed its innovation gate
    REJECTED = "rejected"  # last sample failed its innovation gate
    FAILED = "failed"  # dropped: failing its gate alone for EkfConfig.innovation_fail_s, or stale; tested, not fused
    TIMED_OUT = "timed_out"  # no usable sample for longer than the sensor's timeout (or never)


@dataclass(frozen=True)
class Innovation:
    """Last innovation test of one measurement (innovation = measured - predicted)."""
    t: float  # valid time of the measurement, s
    value: np.ndarray  # (k,) innovation: m (GPS north/east, baro), m/s (GPS velocity), rad (heading)
    variance: np.ndarray  # (k,) diagonal of the innovation covariance S, units^2
    test_ratio: float  # y^T S^-1 y divided by the gate's chi-square threshold; > 1 means rejected

    @property
    def accepted(self) -> bool:
        return self.test_ratio <= 1.0


@dataclass(frozen=True)
class SensorStatus:
    """Health and counters of one sensor."""
    health: SensorHealth
    last_sample_t: float  # delivery time of the last usable sample, s (nan if none)
    fused: int  # samples fused
    rejected: int  # samples rejected by the gate (any of their tests)
    last_fused_t: float = math.nan  # valid time of the last fused sample, s (nan if none)


@dataclass(frozen=True)
class EkfHealth:
    """Alignment flag, per-sensor status, the IMU parts lost and the filter's fault
    (``Ekf.fault``: why it is unhealthy, None if it is not); `ok` when aligned, without a fault,
    with the whole IMU and every aiding sensor OK."""
    aligned: bool
    gps: SensorStatus
    baro: SensorStatus
    mag: SensorStatus
    fault: str | None = None
    imu_lost: tuple[str, ...] = ()  # "gyro", "accel": no value for EkfConfig.imu_timeout_s (held)

    @property
    def ok(self) -> bool:
        return (self.aligned and self.fault is None and not self.imu_lost
                and all(s.health is SensorHealth.OK for s in (self.gps, self.baro, self.mag)))


@dataclass(frozen=True)
class Estimate:
    """State estimate at time t (the newest IMU sample). NaN until the filter is aligned.

    cov_diag is the error-state covariance diagonal at the fusion horizon (t - EkfConfig.horizon_s),
    indexed by the error-state names of ``kernels`` (ERR_POS m^2, ERR_VEL (m/s)^2, ERR_THETA rad^2
    in NED axes, ERR_GYRO_BIAS (rad/s)^2, ERR_ACCEL_BIAS (m/s^2)^2, ERR_BARO_OFFSET m^2).
    """
    t: float  # s
    pos_ned: np.ndarray  # (3,) m, about home
    vel_ned: np.ndarray  # (3,) m/s
    quat_ned_frd: np.ndarray  # (4,) [w, x, y, z], FRD -> NED
    gyro_bias_frd: np.ndarray  # (3,) rad/s
    accel_bias_frd: np.ndarray  # (3,) m/s^2
    omega_frd: np.ndarray  # (3,) bias-corrected latest gyro sample, rad/s
    baro_offset_m: float  # baro height minus true height (the alignment reference's error), m
    cov_diag: np.ndarray  # (N_ERROR,)
    innovations: dict[str, Innovation]  # keys "gps_pos", "gps_vel", "baro", "mag" once tested
    health: EkfHealth
