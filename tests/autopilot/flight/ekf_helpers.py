"""Synthetic truth, sensors and an EKF runner for the estimator tests (no dependency on sitl/).

Truth: a multirotor-like flight in NED (body z along -(a - g), yaw rotating slowly), sampled at the
IMU rate, with exact body rates from central differences of the attitude. Sensors: the `paper`
preset (white GPS noise) or a px4-gazebo-like one (plus Gauss-Markov GPS error), IMU with white
noise, bias random walk and turn-on bias, 1 Pa baro, 4e-4 gauss/sqrt(Hz) magnetometer.
"""
from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np
from numpy.polynomial import Polynomial

from autopilot.flight.estimator import Ekf, EkfConfig
from coax_model.environment import earth_field_ned_gauss, isa_altitude_m, isa_pressure_pa
from coax_model.frames import (
    Home,
    R_from_quat,
    euler_zyx_from_R,
    geodetic_to_ned,
    ned_to_geodetic,
    quat_from_R,
    wrap_pi,
)
from coax_model.kinematics import rotation_zyx
from coax_model.samples import BaroSample, GpsSample, ImuSample, MagSample

G = 9.80665
HOME = Home()
# Earth field near PX4's home (gauss, NED): declination 3 deg, inclination 63 deg, 0.48 gauss.
DECLINATION = math.radians(3.0)
_INCL = math.radians(63.0)
MAG_NED = earth_field_ned_gauss(3.0, 63.0, 0.48)
MAG_RATE = 125.0  # Hz (every 2nd IMU sample)
# The filter tuned to these sensors; the synthetic vehicle aligns at exactly 0 m height.
CONFIG = EkfConfig(mag_declination_rad=DECLINATION, mag_inclination_rad=_INCL,
                   mag_std_gauss=4e-4 * math.sqrt(MAG_RATE), align_height_std_m=0.01)

# C4 smooth step s(tau) on [0, 1] and its integral (as in autopilot.flight.trajectories.profiles), vectorised.
_STEP = Polynomial([0, 0, 0, 0, 0, 126, -420, 540, -315, 70])
_STEP_INT = _STEP.integ()


def _step(tau: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """s, ds/dtau, d2s/dtau2 of the smooth step (constant outside [0, 1])."""
    c = np.clip(tau, 0.0, 1.0)
    return _STEP(c), _STEP.deriv(1)(c), _STEP.deriv(2)(c)


def _ramped(t: np.ndarray, t_on: float, t_off: float, ramp: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """u, du/dt, d2u/dt2 of a unit rate switched smoothly on at t_on and off at t_off (ramps of `ramp` s)."""
    out = []
    for t0 in (t_on, t_off):
        tau = (t - t0) / ramp
        s, ds, _ = _step(tau)
        c = np.clip(tau, 0.0, 1.0)
        out.append((ramp * (_STEP_INT(c) + np.maximum(tau - 1.0, 0.0)), s, ds / ramp))
    return tuple(a - b for a, b in zip(*out, strict=False))


@dataclass(frozen=True)
class FlightPlan:
    """Rest, climb to `altitude`, a circle of `radius` at `speed` with yaw rotating at `yaw_rate`."""
    altitude: float = 2.0  # m
    radius: float = 2.0  # m (a 4 m wide circle)
    speed: float = 0.8  # m/s
    t_takeoff: float = 2.0  # s
    climb_time: float = 4.0  # s
    circle: tuple[float, float] = (5.0, 55.0)  # rate switched on / off, s
    yaw0: float = math.radians(30.0)  # rad, NED heading
    yaw_rate: float = 0.3  # rad/s, switched on at t_takeoff
    ramp: float = 3.0  # s

    def motion(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """pos, vel, acc (n, 3) NED and R (n, 3, 3) FRD -> NED at times t (n,)."""
        s, ds, dds = _step((t - self.t_takeoff) / self.climb_time)
        z = np.stack([-self.altitude * d / self.climb_time ** k for k, d in enumerate((s, ds, dds))])
        w = self.speed / self.radius
        u, du, ddu = _ramped(t, *self.circle, self.ramp)
        th, dth, ddth = w * u, w * du, w * ddu
        c, sn = np.cos(th), np.sin(th)
        r = self.radius
        x = np.stack([r * (c - 1), -r * sn * dth, -r * (sn * ddth + c * dth ** 2)])
        y = np.stack([r * sn, r * c * dth, r * (c * ddth - sn * dth ** 2)])
        pos, vel, acc = (np.stack([x[k], y[k], z[k]], axis=-1) for k in range(3))
        yaw = self.yaw0 + self.yaw_rate * _ramped(t, self.t_takeoff, 1e9, self.ramp)[0]
        return pos, vel, acc, _thrust_attitude(acc, yaw)


def _thrust_attitude(acc: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    """(n, 3, 3) FRD -> NED with body z along -(a - g) (thrust balances gravity) and heading yaw."""
    z_b = -(acc - [0.0, 0.0, G])
    z_b /= np.linalg.norm(z_b, axis=-1, keepdims=True)
    x_c = np.stack([np.cos(yaw), np.sin(yaw), np.zeros_like(yaw)], axis=-1)
    y_b = np.cross(z_b, x_c)
    y_b /= np.linalg.norm(y_b, axis=-1, keepdims=True)
    return np.stack([np.cross(y_b, z_b), y_b, z_b], axis=-1)


def static_motion(roll: float, pitch: float, yaw: float) -> Callable:
    """Motion of a vehicle at rest at the origin with a fixed attitude (rad)."""
    R = rotation_zyx(roll, pitch, yaw)

    def motion(t):
        zero = np.zeros((len(t), 3))
        return zero, zero, zero, np.broadcast_to(R, (len(t), 3, 3))
    return motion


@dataclass(frozen=True)
class Truth:
    """Truth at the IMU times t (n,): NED position/velocity/acceleration, attitude, body rates, specific force."""
    t: np.ndarray
    pos: np.ndarray
    vel: np.ndarray
    acc: np.ndarray
    R: np.ndarray
    quat: np.ndarray
    omega_frd: np.ndarray
    force_frd: np.ndarray


def make_truth(motion: Callable, duration: float = 60.0, rate: float = 250.0) -> Truth:
    t = np.arange(1, int(round(duration * rate)) + 1) / rate
    pos, vel, acc, R = motion(t)
    h = 1e-4
    dR = (motion(t + h)[3] - motion(t - h)[3]) / (2 * h)
    W = np.einsum("nji,njk->nik", R, dR)  # R^T dR/dt = [omega x]
    omega = np.stack([W[:, 2, 1], W[:, 0, 2], W[:, 1, 0]], axis=-1)
    force = np.einsum("nji,nj->ni", R, acc - [0.0, 0.0, G])
    quat = np.array([quat_from_R(Rk) for Rk in R])
    return Truth(t, pos, vel, acc, R, quat, omega, force)


@dataclass(frozen=True)
class SensorNoise:
    """Sensor model of the tests (SI units; densities per sqrt(Hz), random walks per sqrt(s))."""
    gyro_nd: float = 8.7266e-4
    gyro_rw: float = 3.879e-5
    gyro_turn_on: float = 8.73e-3
    accel_nd: float = 6.37e-3
    accel_rw: float = 6e-3
    accel_turn_on: float = 0.196
    baro_pa: float = 1.0
    mag_nd: float = 4e-4
    gps_h: float = 0.3
    gps_v: float = 0.5
    gps_vel: float = 0.1
    gps_gm: float = 0.0  # Gauss-Markov GPS position error, per axis, m
    gps_gm_tau: float = 5.0  # s
    gps_delay: float = 0.12  # s
    decimation: tuple[int, int, int] = (5, 2, 25)  # baro, mag, GPS every n-th IMU sample (250 Hz)


PAPER = SensorNoise()
PX4_GAZEBO = replace(PAPER, gps_gm=1.0, gps_gm_tau=5.0)


@dataclass(frozen=True)
class SensorRun:
    """Samples per IMU step (each step: IMU first, then baro/mag/GPS delivered at that time)."""
    steps: list[list]
    gyro_bias: np.ndarray  # (n, 3) true gyro bias, rad/s
    accel_bias: np.ndarray  # (n, 3) true accel bias, m/s^2
    gps_err: np.ndarray  # (m, 3) raw GPS position error (NED, at valid time), m
    baro_err: np.ndarray  # (k,) raw baro altitude error, m


def simulate_sensors(truth: Truth, noise: SensorNoise = PAPER, seed: int = 0) -> SensorRun:
    rng = np.random.default_rng(seed)
    n = len(truth.t)
    dt = truth.t[1] - truth.t[0]

    def bias(turn_on: float, rw: float) -> np.ndarray:
        return turn_on * rng.standard_normal(3) + np.cumsum(rw * math.sqrt(dt) * rng.standard_normal((n, 3)), 0)

    bg, ba = bias(noise.gyro_turn_on, noise.gyro_rw), bias(noise.accel_turn_on, noise.accel_rw)
    gyro = truth.omega_frd + bg + noise.gyro_nd / math.sqrt(dt) * rng.standard_normal((n, 3))
    accel = truth.force_frd + ba + noise.accel_nd / math.sqrt(dt) * rng.standard_normal((n, 3))
    steps = [[ImuSample(t, a, w)] for t, a, w in zip(truth.t, accel, gyro, strict=False)]
    d_baro, d_mag, d_gps = noise.decimation

    alt = HOME.alt_m - truth.pos[d_baro - 1::d_baro, 2]
    p = isa_pressure_pa(alt) + noise.baro_pa * rng.standard_normal(len(alt))
    baro_alt = isa_altitude_m(p)
    for k, pa, ha, a in zip(range(d_baro - 1, n, d_baro), p, baro_alt, alt, strict=False):
        steps[k].append(BaroSample(truth.t[k], float(pa), 15.0 - 0.0065 * float(a), float(ha)))

    mag_std = noise.mag_nd / math.sqrt(dt * d_mag)
    for k in range(d_mag - 1, n, d_mag):
        steps[k].append(MagSample(truth.t[k], truth.R[k].T @ MAG_NED + mag_std * rng.standard_normal(3)))

    lag = int(round(noise.gps_delay / dt))
    ks = np.arange(lag + d_gps - 1, n, d_gps)
    white = rng.standard_normal((len(ks), 3)) * [noise.gps_h, noise.gps_h, noise.gps_v]
    phi = math.exp(-dt * d_gps / noise.gps_gm_tau)
    gm = np.zeros((len(ks), 3))
    gm[0] = noise.gps_gm * rng.standard_normal(3)
    for i in range(1, len(ks)):
        gm[i] = phi * gm[i - 1] + noise.gps_gm * math.sqrt(1 - phi ** 2) * rng.standard_normal(3)
    err = white + gm
    vel_err = noise.gps_vel * rng.standard_normal((len(ks), 3))
    eph, epv = math.hypot(noise.gps_h, noise.gps_gm), math.hypot(noise.gps_v, noise.gps_gm)
    for k, e, ev in zip(ks, err, vel_err, strict=False):
        lat, lon, h = ned_to_geodetic(truth.pos[k - lag] + e, HOME)
        steps[k].append(GpsSample(truth.t[k], lat, lon, h, truth.vel[k - lag] + ev, 3, eph, epv, 10))
    return SensorRun(steps, bg, ba, err, baro_alt - alt)


def map_samples(sensors: SensorRun, fn: Callable) -> SensorRun:
    """A copy of sensors with every aiding sample s replaced by fn(s) (None drops it); IMU kept."""
    steps = [[step[0]] + [m for m in map(fn, step[1:]) if m is not None] for step in sensors.steps]
    return replace(sensors, steps=steps)


def shift_gps(gps: GpsSample, offset_ned: np.ndarray) -> GpsSample:
    """The fix moved by offset_ned (m)."""
    lat, lon, alt = ned_to_geodetic(geodetic_to_ned(gps.lat_deg, gps.lon_deg, gps.alt_m, HOME) + offset_ned, HOME)
    return replace(gps, lat_deg=lat, lon_deg=lon, alt_m=alt)


@dataclass(frozen=True)
class RunResult:
    """EKF errors (estimate - truth) at evaluation times after alignment."""
    t: np.ndarray
    pos_err: np.ndarray  # (m, 3) m
    vel_err: np.ndarray  # (m, 3) m/s
    rpy_err: np.ndarray  # (m, 3) roll, pitch, yaw, rad
    nees: np.ndarray  # (m,) 9-dim
    ekf: Ekf

    def rms(self, values: np.ndarray, t_from: float = 0.0) -> float:
        """RMS of the row norms of values over evaluation times >= t_from."""
        v = values[self.t >= t_from]
        return float(np.sqrt(np.mean(np.sum(v.reshape(len(v), -1) ** 2, axis=1))))


def run_ekf(truth: Truth, sensors: SensorRun, config: EkfConfig = CONFIG, every: int = 25,
            until: float = math.inf, probe: Callable[[float, Ekf], None] | None = None) -> RunResult:
    """Feed the samples (up to time `until`) and compare with truth every `every` IMU steps.

    probe(t, ekf), if given, is called after every IMU step.
    """
    ekf = Ekf(config, HOME)
    rows = []
    for k, step in enumerate(sensors.steps):
        if truth.t[k] > until:
            break
        for sample in step:
            ekf.handle(sample)
        if probe is not None:
            probe(truth.t[k], ekf)
        if k % every == 0 and ekf.aligned:
            est = ekf.estimate
            rpy_est = euler_zyx_from_R(R_from_quat(est.quat_ned_frd))
            rpy_true = euler_zyx_from_R(truth.R[k])
            rows.append((truth.t[k], est.pos_ned - truth.pos[k], est.vel_ned - truth.vel[k],
                         [wrap_pi(a - b) for a, b in zip(rpy_est, rpy_true, strict=False)],
                         ekf.nees(truth.pos[k], truth.vel[k], truth.quat[k])))
    t, pos, vel, rpy, nees = (np.array(c) for c in zip(*rows, strict=False))
    return RunResult(t, pos, vel, rpy, nees, ekf)
