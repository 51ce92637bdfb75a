"""Tuning of the error-state EKF: noise assumptions, gates, delays and timeouts (SI units).

Defaults match the simulated sensors, i.e. the airframe's [sensors] section (docs/estimator.md,
"Tuning"): the PX4 Gazebo iris IMU (white noise and bias random walks of iris.sdf.jinja) with a
calibrated accelerometer (0.02 m/s^2 turn-on residual), 1 Pa baro noise, 4e-4 gauss/sqrt(Hz)
magnetometer noise at 100 Hz and the `paper` GPS preset (0.3 m / 0.5 m / 0.1 m/s, 120 ms delay).

The accelerometer turn-on prior matters most: at constant yaw the horizontal accel bias, the tilt
and (through the magnetometer) the yaw form one barely observable direction, and the filter lets
sensor noise move its estimate along it by up to about half its prior sigma (docs/estimator.md,
"Tilt at constant yaw"). A prior ten times the sensor's bias cost 0.3-0.8 deg of roll/pitch.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.stats import chi2, norm

from autopilot.flight.estimator.kernels import ERR_ACCEL_BIAS, ERR_GYRO_BIAS, ERR_THETA, ERR_VEL, N_ERROR


@dataclass(frozen=True)
class EkfConfig:
    """Every number the estimator assumes. Frames: NED local, FRD body."""

    # --- IMU process noise (continuous-time densities) ---
    gravity_mps2: float = 9.80665  # local gravity magnitude, m/s^2
    gyro_noise: float = 1.8665e-4  # angular random walk, rad/s/sqrt(Hz) (iris SDF)
    accel_noise: float = 1.86e-3  # velocity random walk, m/s^2/sqrt(Hz) (iris SDF)
    gyro_bias_rw: float = 3.879e-5  # gyro bias random walk, rad/s^2/sqrt(Hz) (iris SDF)
    accel_bias_rw: float = 6e-3  # accel bias random walk, m/s^3/sqrt(Hz) (iris SDF)

    # --- initial uncertainty (alignment) ---
    align_time_s: float = 1.0  # IMU averaging time at rest before the filter starts, s
    # Turn-on accel bias, per axis, m/s^2: the residual after PX4's accelerometer calibration, as the
    # airframe's [sensors.imu.accel] turn_on_sigma (an uncalibrated ADIS16448 would be 0.196). Keep it
    # at the sensor's value: a larger prior makes the tilt wander at constant yaw (module docstring).
    accel_bias_init_std: float = 0.02
    init_vel_std_mps: float = 0.1  # velocity at rest during alignment, per axis, m/s
    init_pos_std_m: float = 1.0  # horizontal position if no GPS fix arrived before alignment, m
    align_height_m: float = 0.0  # height above home (up) while aligning, e.g. CoM on its gear, m
    align_height_std_m: float = 0.05  # its uncertainty (the baro reference makes baro read it), m

    # --- measurement noise (1-sigma per sample and axis) ---
    gps_pos_h_std_m: float = 0.3  # floor of the horizontal GPS noise (max with the fix's eph), m
    gps_pos_v_std_m: float = 0.5  # floor of the GPS height noise (max with the fix's epv), m: the
    # height fallback while the baro is failed (``Ekf.height_source``)
    gps_vel_std_mps: float = 0.1  # GPS velocity noise, m/s
    baro_std_m: float = 0.09  # baro height noise (1 Pa at 488 m AMSL = 0.087 m), m
    mag_std_gauss: float = 4e-3  # magnetometer noise per sample (4e-4 gauss/sqrt(Hz) at 100 Hz), gauss
    # Earth field direction; defaults: PX4's home 47.397742 N, 8.545594 E (WMM-2020), as Home().
    mag_declination_rad: float = math.radians(3.27)  # east of true north positive, rad
    mag_inclination_rad: float = math.radians(63.14)  # field below the horizontal positive, rad

    # --- latency of each sensor (valid time = delivery time - delay), s ---
    gps_delay_s: float = 0.12  # EKF2_GPS_DELAY
    baro_delay_s: float = 0.0  # EKF2_BARO_DELAY
    mag_delay_s: float = 0.0  # EKF2_MAG_DELAY

    # --- innovation gates, in standard deviations (chi-square with the same tail probability) ---
    gps_pos_gate: float = 5.0  # EKF2_GPS_P_GATE
    gps_vel_gate: float = 5.0  # EKF2_GPS_V_GATE
    baro_gate: float = 5.0  # EKF2_BARO_GATE
    mag_gate: float = 5.0  # heading gate

    # --- a sensor is timed out when its last usable sample is older than this (sim time), s ---
    gps_timeout_s: float = 1.0
    baro_timeout_s: float = 0.5
    mag_timeout_s: float = 0.5
    # a gyro or accel value not delivered (NaN in the ImuSample) is held; older than this, that
    # part of the IMU is lost and the filter faulted (25 samples at 250 Hz; PX4's sensor
    # DataValidator times a sensor out after 40 ms, at IMU rates of 1 kHz and more), s
    imu_timeout_s: float = 0.1

    # --- health (``Ekf.fault``) ---
    # Variance bounds of position (m^2) and velocity ((m/s)^2) per axis: PX4 EKF2 constrains its
    # variances to 1e6 (covariance.cpp, constrainStateVariances); beyond them the filter diverged.
    pos_var_max_m2: float = 1e6
    vel_var_max: float = 1e6
    # An aiding sensor whose samples keep failing their innovation gate for this long (no run
    # of passes lasting sensor_recover_s in between) while no other one does is FAILED: tested,
    # no longer fused (PX4's commander: test ratios >= 1 for 2 s is a navigation failure). Two
    # failing together blame the prediction: the IMU is inconsistent (``Ekf.fault``), s
    innovation_fail_s: float = 2.0
    # A rejection episode ends (and a FAILED sensor is fused again) when its samples pass their
    # gate for this long in a row, s
    sensor_recover_s: float = 1.0
    # Two aiding sensors failing their gates together for this long (each in its episode) make
    # the IMU inconsistent at once (PX4 resets its height after a bad vertical accel for 0.5 s), s
    imu_inconsistent_s: float = 0.5
    # While the accel is lost or the IMU inconsistent, and for bad_imu_probation_s after, the
    # prediction ignores the accel (an unaccelerated vehicle) with this velocity process noise,
    # so that baro and GPS carry the estimate (PX4's bad_acc_vertical keeps the accel with
    # BADACC_BIAS_PNOISE = 4.9 m/s^2 per 10 ms EKF step; BADACC_PROBATION = 10 s)
    bad_accel_noise: float = 0.49  # m/s^2/sqrt(Hz)
    bad_imu_probation_s: float = 10.0
    # When the IMU turns inconsistent (or a stale sensor had pulled the estimate away from the
    # others), position, velocity and accel bias are made this uncertain (their covariance rows
    # reset), so that the next samples pass their gates and reset the state to them (PX4 resets
    # height and velocity to its sensors after a bad vertical accel), m, m/s, m/s^2
    reset_pos_std_m: float = 10.0
    reset_vel_std_mps: float = 5.0
    reset_accel_bias_std: float = 0.3

    @property
    def horizon_s(self) -> float:
        """Lag of the fusion horizon behind the newest IMU sample: the largest sensor delay, s."""
        return max(self.gps_delay_s, self.baro_delay_s, self.mag_delay_s)

    def process_noise_psd(self, bad_accel: bool = False) -> np.ndarray:
        """(N_ERROR,) diagonal power spectral density of the error-state process noise (units^2/s);
        ``bad_accel``: with ``bad_accel_noise`` on the velocity.

        Position is driven only through velocity, and the baro offset is constant: nothing
        absolute observes height, so a drift could not be tracked.
        """
        density = np.zeros(N_ERROR)
        density[ERR_VEL] = self.bad_accel_noise if bad_accel else self.accel_noise
        density[ERR_THETA] = self.gyro_noise
        density[ERR_GYRO_BIAS] = self.gyro_bias_rw
        density[ERR_ACCEL_BIAS] = self.accel_bias_rw
        return density ** 2


def chi2_threshold(gate_sigma: float, dof: int) -> float:
    """Chi-square threshold with the two-sided tail probability of a gate_sigma scalar test.

    For dof = 1 it is gate_sigma^2; a measurement is rejected when y^T S^-1 y exceeds it.
    """
    return float(chi2.isf(2.0 * norm.sf(gate_sigma), dof))
