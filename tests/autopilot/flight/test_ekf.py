"""Tests of the error-state EKF (autopilot.flight.estimator) against synthetic truth and sensors.

All runs are seeded. The flight is a 60 s climb and 4 m circle at 2 m (tests/autopilot/flight/ekf_helpers.py)
with the `paper` sensor preset, IMU white noise, bias random walk and turn-on biases. The IMU is the
airframe's (iris SDF white noise, calibrated accelerometer: 0.02 m/s^2 turn-on), which EkfConfig's
defaults assume; tests about a large accelerometer bias use an uncalibrated one (ADIS16448 0.196 m/s^2)
with the filter told so.
"""
from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from scipy.stats import chi2

from autopilot.flight.estimator import Ekf, SensorHealth, kernels
from autopilot.flight.estimator.kernels import (
    ACCEL_BIAS,
    BARO_OFFSET,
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
    VEL,
)
from coax_model.frames import R_from_quat
from coax_model.samples import BaroSample, GpsSample
from tests.autopilot.flight.ekf_helpers import (
    CONFIG,
    HOME,
    PAPER,
    PX4_GAZEBO,
    FlightPlan,
    RunResult,
    make_truth,
    map_samples,
    run_ekf,
    shift_gps,
    simulate_sensors,
    static_motion,
)

N_RUNS = 20
ATT_FROM = 5.0  # s: attitude RMS once the yaw has turned (before, tilt and accel turn-on bias are one)

# The airframe's IMU ([sensors.imu] of coax_model/airframes/paper.toml), as EkfConfig's defaults assume.
_IMU = dict(gyro_nd=CONFIG.gyro_noise, accel_nd=CONFIG.accel_noise, accel_turn_on=CONFIG.accel_bias_init_std)
SENSORS = replace(PAPER, **_IMU)
SENSORS_GPS_GM = replace(PX4_GAZEBO, **_IMU)
# An uncalibrated accelerometer (ADIS16448 turn-on bias) and a filter whose prior says so.
UNCALIBRATED = replace(SENSORS, accel_turn_on=0.196)
UNCALIBRATED_CONFIG = replace(CONFIG, accel_bias_init_std=0.2)


def raw_gps_rms(sensors, axes=slice(0, 2)) -> float:
    return float(np.sqrt(np.mean(np.sum(sensors.gps_err[:, axes] ** 2, axis=1))))


@pytest.fixture(scope="module")
def flight():
    return make_truth(FlightPlan().motion)


@pytest.fixture(scope="module")
def paper_runs(flight) -> list[tuple[object, RunResult]]:
    runs = []
    for seed in range(N_RUNS):
        sensors = simulate_sensors(flight, SENSORS, seed)
        runs.append((sensors, run_ekf(flight, sensors)))
    return runs


# ---------------------------------------------------------------- kernels


def test_state_layout_tiles_the_nominal_and_error_states():
    """The named blocks cover each state once, in order; the error state is the nominal one with
    the quaternion (4) replaced by a rotation vector (3)."""
    def indices(*blocks):
        return [i for b in blocks for i in (range(b.start, b.stop) if isinstance(b, slice) else [b])]
    assert indices(POS, VEL, QUAT, GYRO_BIAS, ACCEL_BIAS, BARO_OFFSET) == list(range(N_NOMINAL))
    assert indices(ERR_POS, ERR_VEL, ERR_THETA, ERR_GYRO_BIAS, ERR_ACCEL_BIAS, ERR_BARO_OFFSET) == list(range(N_ERROR))
    assert (len(indices(QUAT)), len(indices(ERR_THETA))) == (4, 3)


def test_kernel_rotation_matches_frames():
    rng = np.random.default_rng(0)
    for q in rng.standard_normal((20, 4)):
        q /= np.linalg.norm(q)
        np.testing.assert_allclose(kernels.rotation(q), R_from_quat(q), atol=1e-14)


def test_covariance_prediction_equals_dense_F_P_Ft_plus_Q():
    rng = np.random.default_rng(1)
    x = np.zeros(N_NOMINAL)
    x[QUAT] = rng.standard_normal(4) / 2
    x[QUAT] /= np.linalg.norm(x[QUAT])
    x[ACCEL_BIAS] = [0.1, -0.2, 0.05]
    A = rng.standard_normal((N_ERROR, N_ERROR))
    P = A @ A.T
    gyro, accel, dt, psd = np.array([0.1, -0.3, 0.2]), np.array([0.5, 1.0, -9.0]), 0.004, CONFIG.process_noise_psd()
    R = R_from_quat(x[QUAT])
    f = R @ (accel - x[ACCEL_BIAS])
    F = np.eye(N_ERROR)
    F[ERR_POS, ERR_VEL] = np.eye(3) * dt
    F[ERR_VEL, ERR_THETA] = -np.array([[0, -f[2], f[1]], [f[2], 0, -f[0]], [-f[1], f[0], 0]]) * dt
    F[ERR_VEL, ERR_ACCEL_BIAS] = -R * dt
    F[ERR_THETA, ERR_GYRO_BIAS] = -R * dt
    expected = F @ P @ F.T + np.diag(psd) * dt
    kernels.predict(x, P, gyro, accel, dt, CONFIG.gravity_mps2, psd)
    np.testing.assert_allclose(P, expected, rtol=1e-12, atol=1e-12)


# ---------------------------------------------------------------- alignment


def test_alignment_gives_tilt_and_heading():
    roll, pitch, yaw = math.radians(4.0), math.radians(-3.0), math.radians(120.0)
    truth = make_truth(static_motion(roll, pitch, yaw), duration=3.0)
    sensors = simulate_sensors(truth, replace(SENSORS, accel_turn_on=0.0), seed=2)
    ekf = Ekf(CONFIG, HOME)
    for step in sensors.steps:
        assert np.isnan(ekf.estimate.pos_ned).all()
        for sample in step:
            ekf.handle(sample)
        if ekf.aligned:
            break
    assert ekf.estimate.t == pytest.approx(CONFIG.align_time_s, abs=0.01)
    err = R_from_quat(ekf.estimate.quat_ned_frd) @ truth.R[0].T
    tilt = math.degrees(math.acos(np.clip(err[2, 2], -1, 1)))
    heading = math.degrees(abs(math.atan2(err[1, 0], err[0, 0])))
    assert tilt < 0.1
    assert heading < 0.5
    np.testing.assert_allclose(ekf.estimate.gyro_bias_frd, sensors.gyro_bias[-1], atol=2e-3)


def test_alignment_reports_the_tilt_an_accel_bias_causes():
    """The turn-on accel bias is indistinguishable from tilt at rest: the covariance must say so."""
    truth = make_truth(static_motion(0.0, 0.0, 0.3), duration=2.0)
    for sensor_model, config in ((UNCALIBRATED, UNCALIBRATED_CONFIG), (SENSORS, CONFIG)):
        sensors = simulate_sensors(truth, sensor_model, seed=3)
        result = run_ekf(truth, sensors, config, every=1)
        sigma_tilt = np.sqrt(result.ekf.estimate.cov_diag[ERR_THETA][:2])
        np.testing.assert_allclose(sigma_tilt, config.accel_bias_init_std / 9.80665, rtol=0.05)
        assert result.nees[0] < chi2.ppf(0.99, 9)
        if sensor_model is UNCALIBRATED:  # a bias well above the noise: the tilt error is bias / g
            bias_h = np.linalg.norm(sensors.accel_bias[0, :2])
            tilt_err = np.linalg.norm(result.rpy_err[0, :2])
            assert tilt_err == pytest.approx(bias_h / 9.80665, rel=0.1)


# ---------------------------------------------------------------- flight accuracy and consistency


@pytest.mark.slow
def test_paper_preset_accuracy(paper_runs):
    for sensors, r in paper_runs:
        assert r.rms(r.pos_err[:, :2]) <= 0.5 * raw_gps_rms(sensors)
        assert r.rms(r.pos_err[:, 2]) <= 0.5 * np.sqrt(np.mean(sensors.baro_err ** 2))
        assert r.rms(r.vel_err) <= 0.1
        roll, pitch, yaw = (math.degrees(r.rms(r.rpy_err[:, i], ATT_FROM)) for i in range(3))
        assert max(roll, pitch) <= 0.5
        assert yaw <= 2.0
        health = r.ekf.health
        assert health.ok
        assert (health.gps.rejected, health.baro.rejected, health.mag.rejected) == (0, 0, 0)


@pytest.mark.slow
def test_average_nees_within_chi2_band(paper_runs):
    anees = np.mean([r.nees for _, r in paper_runs], axis=0)  # per time, over the runs
    lo, hi = chi2.ppf([0.025, 0.975], 9 * N_RUNS) / N_RUNS
    assert lo <= anees.mean() <= hi
    assert np.mean((anees >= lo) & (anees <= hi)) >= 0.85


@pytest.mark.slow
def test_estimate_fields(paper_runs):
    sensors, r = paper_runs[0]
    est = r.ekf.estimate
    assert est.t == pytest.approx(60.0)
    assert np.linalg.norm(est.quat_ned_frd) == pytest.approx(1.0)
    np.testing.assert_allclose(est.omega_frd, sensors.steps[-1][0].gyro_frd - est.gyro_bias_frd)
    assert set(est.innovations) == {"gps_pos", "gps_vel", "baro", "mag"}
    assert all(i.accepted and (i.variance > 0).all() for i in est.innovations.values())
    # fixes delivered while aligning, or valid before the filter started, are not fused
    started = CONFIG.align_time_s + CONFIG.gps_delay_s
    assert est.health.gps.fused == sum(isinstance(s, GpsSample) and s.t >= started
                                       for step in sensors.steps for s in step)


@pytest.mark.slow
def test_gps_delay_compensation(flight, paper_runs):
    sensors, r = paper_runs[0]
    ignored = run_ekf(flight, sensors, replace(CONFIG, gps_delay_s=0.0))
    assert r.rms(r.pos_err[:, :2]) < 0.8 * ignored.rms(ignored.pos_err[:, :2])
    assert ignored.nees.mean() > chi2.ppf(0.975, 9 * N_RUNS) / N_RUNS > r.nees.mean()


def test_correlated_gps_error_position_no_worse_than_gps(flight):
    for seed in range(2):
        sensors = simulate_sensors(flight, SENSORS_GPS_GM, seed)
        r = run_ekf(flight, sensors)
        assert r.rms(r.pos_err[:, :2]) <= raw_gps_rms(sensors)
        assert r.rms(r.pos_err) <= raw_gps_rms(sensors, slice(0, 3))


@pytest.mark.slow
def test_constant_yaw_tilt_does_not_wander():
    """At constant yaw the tilt, the horizontal accel bias and (through the magnetometer's tilt term)
    the yaw share one barely observable direction. Along it the filter moves its estimate with the
    GPS velocity noise by up to about half its prior sigma, so a bias prior far above the sensor's
    (0.2 against 0.02 m/s^2) costs tilt accuracy the sensor does not explain (docs/estimator.md)."""
    flight = make_truth(FlightPlan(yaw_rate=0.0).motion)
    tilt = {}
    for name, config in (("matched", CONFIG), ("oversized", UNCALIBRATED_CONFIG)):
        rows = []
        for seed in range(6):
            r = run_ekf(flight, simulate_sensors(flight, SENSORS, seed), config)
            rows.append([math.degrees(r.rms(r.rpy_err[:, i])) for i in range(3)])
        tilt[name] = np.array(rows)
    assert tilt["matched"][:, :2].max() <= 0.5  # from alignment on, although the yaw never turns
    assert tilt["matched"][:, 2].max() <= 2.0
    assert tilt["oversized"][:, :2].mean() > 2 * tilt["matched"][:, :2].mean()


# ---------------------------------------------------------------- at rest


def test_at_rest_60s_no_divergence_and_biases_converge():
    truth = make_truth(static_motion(0.02, -0.01, 1.0))
    sensors = simulate_sensors(truth, UNCALIBRATED, seed=5)  # a turn-on bias large enough to watch
    sigma0 = {}

    def probe(t, ekf):
        if ekf.aligned and not sigma0:
            sigma0["att"] = np.sqrt(ekf.estimate.cov_diag[ERR_THETA])

    r = run_ekf(truth, sensors, UNCALIBRATED_CONFIG, probe=probe)
    est = r.ekf.estimate
    assert r.rms(r.pos_err, 10.0) < 0.15 and np.abs(r.pos_err[r.t >= 10.0]).max() < 0.3
    assert r.rms(r.vel_err, 10.0) < 0.06 and np.abs(r.vel_err[r.t >= 10.0]).max() < 0.15
    sigma = np.sqrt(est.cov_diag)
    assert (sigma[ERR_POS] < 0.1).all() and (sigma[ERR_VEL] < 0.05).all()
    assert (sigma[ERR_THETA] <= 1.05 * sigma0["att"]).all()
    assert r.nees.mean() < 2 * 9  # not overconfident (one run: samples too correlated for a chi2 band)
    # gyro bias: from 8.7e-3 rad/s turn-on to within 5e-4; vertical accel bias: observed by the baro
    assert abs(sensors.gyro_bias[0]).max() > 5e-3
    np.testing.assert_allclose(est.gyro_bias_frd, sensors.gyro_bias[-1], atol=5e-4)
    assert abs(sensors.accel_bias[-1, 2]) > 0.1
    assert est.accel_bias_frd[2] == pytest.approx(sensors.accel_bias[-1, 2], abs=0.02)
    # horizontal accel bias is unobservable at rest: it stays within its (large) reported sigma
    assert (np.abs(est.accel_bias_frd[:2] - sensors.accel_bias[-1, :2]) < 3 * sigma[ERR_ACCEL_BIAS][:2]).all()


# ---------------------------------------------------------------- gating, health, timeouts

JUMP = (30.0, 31.0)  # s: GPS fixes moved 50 m north
SPIKE = (40.0, 40.1)  # s: baro reads 15 m high


@pytest.fixture(scope="module")
def faulty_run(flight):
    def fault(s):
        if isinstance(s, GpsSample) and JUMP[0] <= s.t < JUMP[1]:
            return shift_gps(s, np.array([50.0, 0.0, 0.0]))
        if isinstance(s, BaroSample) and SPIKE[0] <= s.t < SPIKE[1]:
            return replace(s, pressure_alt_m=s.pressure_alt_m + 15.0)
        return s

    sensors = map_samples(simulate_sensors(flight, SENSORS, seed=1), fault)
    log = []
    result = run_ekf(flight, sensors, probe=lambda t, ekf: log.append((t, ekf.health, ekf.estimate.innovations)))
    n_jumped = sum(isinstance(s, GpsSample) and JUMP[0] <= s.t < JUMP[1] for step in sensors.steps for s in step)
    n_spiked = sum(isinstance(s, BaroSample) and SPIKE[0] <= s.t < SPIKE[1] for step in sensors.steps for s in step)
    return result, log, n_jumped, n_spiked


def _window(result: RunResult, t0: float, t1: float) -> np.ndarray:
    return (result.t >= t0) & (result.t <= t1)


def test_gps_jump_rejected_and_reported(faulty_run):
    result, log, n_jumped, _ = faulty_run
    assert n_jumped == 10
    assert result.ekf.health.gps.rejected == n_jumped
    during = [(h, i) for t, h, i in log if JUMP[0] + 0.2 <= t < JUMP[1]]
    assert all(h.gps.health is SensorHealth.REJECTED and i["gps_pos"].test_ratio > 1 for h, i in during)
    assert all(h.gps.health is SensorHealth.OK for t, h, _ in log if JUMP[1] + 0.2 <= t < SPIKE[0])
    assert np.abs(result.pos_err[_window(result, *JUMP), :2]).max() < 0.3


def test_baro_spike_rejected_and_reported(faulty_run):
    result, log, _, n_spiked = faulty_run
    assert n_spiked == 5
    assert result.ekf.health.baro.rejected == n_spiked
    assert any(h.baro.health is SensorHealth.REJECTED for t, h, _ in log if SPIKE[0] <= t < SPIKE[1] + 0.2)
    assert np.abs(result.pos_err[_window(result, SPIKE[0], SPIKE[1] + 1.0), 2]).max() < 0.15


def test_gps_timeout(flight):
    lost = 20.0
    sensors = map_samples(simulate_sensors(flight, SENSORS, seed=4),
                          lambda s: None if isinstance(s, GpsSample) and s.t > lost else s)
    log = {}
    result = run_ekf(flight, sensors, until=lost + 3.0, probe=lambda t, ekf: log.setdefault(round(t, 3), ekf.health))
    assert log[lost + 0.5].gps.health is SensorHealth.OK
    late = log[lost + 1.5]
    assert late.gps.health is SensorHealth.TIMED_OUT
    assert late.baro.health is SensorHealth.OK and late.mag.health is SensorHealth.OK
    assert not late.ok
    assert np.abs(result.pos_err[-1]).max() < 1.0  # 3 s of dead reckoning


def test_paper_state_kernel_matches_frames():
    """The per-step (q, qd) conversion equals the frames / kinematics maps it writes out."""
    from autopilot.flight.state_estimate import paper_state_into
    from coax_model import frames
    from coax_model.kinematics import euler_rate_matrix
    rng = np.random.default_rng(3)
    for _ in range(50):
        x = rng.normal(size=N_NOMINAL)
        x[QUAT] *= rng.uniform(0.5, 2.0)  # not normalised: the kernel normalises
        gyro, hinges = rng.normal(size=3), rng.normal(size=(2, 2))
        q, qd = np.empty(8), np.empty(8)
        paper_state_into(x, gyro, hinges, q, qd)
        R_wb = frames.R_wb_from_R_ned_frd(frames.R_from_quat(x[QUAT]))
        np.testing.assert_allclose(q[:3], frames.ned_to_enu(x[POS]), rtol=0, atol=1e-15)
        np.testing.assert_allclose(qd[:3], frames.ned_to_enu(x[VEL]), rtol=0, atol=1e-15)
        np.testing.assert_allclose(q[3:6], frames.euler_zyx_from_R(R_wb), rtol=0, atol=1e-12)
        omega_flu = frames.frd_to_flu(gyro - x[GYRO_BIAS])
        np.testing.assert_allclose(qd[3:6], np.linalg.solve(euler_rate_matrix(q[3], q[4]), omega_flu),
                                   rtol=1e-10, atol=1e-12)
        np.testing.assert_array_equal(q[6:], hinges[:, 0])
        np.testing.assert_array_equal(qd[6:], hinges[:, 1])
