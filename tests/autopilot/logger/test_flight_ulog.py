"""The flight log: a short EKF flight written as ULog reads back (pyulog) with the right topics,
frames, units and sample counts, equal to the in-memory flight; read_flight round-trips it."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from pyulog import ULog

from autopilot.commander.failsafe import FLAG_NAMES, FailsafeFlags
from autopilot.commander.modes import Mode
from autopilot.flight.estimator.kernels import BARO_OFFSET, GYRO_BIAS, N_ERROR, N_NOMINAL, POS, QUAT
from autopilot.flight.estimator.status import EkfHealth, Estimate, Innovation, SensorHealth, SensorStatus
from autopilot.logger.flight_ulog import PHASES, TOPICS, FlightUlog, read_flight, write_flight
from coax_model import frames
from coax_model.airframe import load_airframe
from coax_model.frames import Home
from coax_model.kinematics import rotation_zyx
from coax_model.samples import BatterySample, MagSample, ServoSample
from coax_sim.runner import fly

AF = load_airframe()
PARAMS = {"COAX_FF_EN": 1, "EKF2_GPS_NOISE": 0.3}
INFO = {"scenario": "takeoff", "seed": 1, "estimator": "ekf"}
PER_STEP = ("vehicle_local_position_groundtruth", "vehicle_attitude_groundtruth", "coax_state_groundtruth",
            "vehicle_local_position", "vehicle_attitude", "coax_state_estimate", "trajectory_setpoint",
            "coax_reference", "coax_actuator_command", "coax_actuator_applied")
LIVE_ONLY = ("estimator_states", "estimator_innovations", "estimator_innovation_variances",
             "estimator_innovation_test_ratios", "sensor_mag", "coax_hinge_encoder", "battery_status", "failsafe_flags",
             "mavlink_signing")


def f32(a) -> np.ndarray:
    return np.asarray(a, float).astype(np.float32)


def cols(d: dict, name: str, n: int) -> np.ndarray:
    return np.column_stack([d[f"{name}[{i}]"] for i in range(n)])


@pytest.fixture(scope="module")
def flight(tmp_path_factory):
    data = fly("takeoff", plant_airframe=AF, estimator="ekf", seed=1).data
    path = tmp_path_factory.mktemp("flight") / "flight.ulg"
    write_flight(data, path, PARAMS, INFO, airframe=AF)
    ulog = ULog(str(path))
    return data, path, ulog, {d.name: d.data for d in ulog.data_list}


def test_topics_and_sample_counts(flight):
    data, _, ulog, topics = flight
    assert not ulog.file_corruption
    assert set(topics) == set(TOPICS) - set(LIVE_ONLY) - {"coax_wind"}  # still air: no wind rows
    n = len(data.t)
    for name in PER_STEP:
        assert len(topics[name]["timestamp"]) == n, name
        np.testing.assert_array_equal(topics[name]["timestamp"], np.round(data.t * 1e6).astype(np.uint64))
    assert len(topics["sensor_combined"]["timestamp"]) == len(data.imu) > 1000
    assert len(topics["vehicle_gps_position"]["timestamp"]) == len(data.gps) > 50
    assert len(topics["vehicle_air_data"]["timestamp"]) == len(data.baro) > 200
    changes = 1 + np.count_nonzero(data.phase[1:] != data.phase[:-1])
    assert len(topics["vehicle_status"]["timestamp"]) == changes >= 4  # disarmed, armed, flying, landing, ...


def test_ned_frd_topics_are_the_paper_state_converted(flight):
    data, _, _, topics = flight
    X = data.truth
    gt = topics["vehicle_local_position_groundtruth"]
    np.testing.assert_array_equal(gt["x"], f32(X[:, 1]))  # north = W y
    np.testing.assert_array_equal(gt["y"], f32(X[:, 0]))  # east = W x
    np.testing.assert_array_equal(gt["z"], f32(-X[:, 2]))  # down = -up
    np.testing.assert_array_equal(gt["vz"], f32(-X[:, 10]))
    assert gt["z"].min() < -1.0 < 0 < -gt["z"].min()  # the takeoff climbs: NED z negative
    np.testing.assert_allclose(gt["heading"], [frames.wrap_pi(np.pi / 2 - p) for p in X[:, 5]], atol=1e-6)
    q = cols(topics["vehicle_attitude_groundtruth"], "q", 4)
    for k in np.linspace(0, len(X) - 1, 25).astype(int):
        want = frames.quat_from_R(frames.R_ned_frd_from_R_wb(rotation_zyx(*X[k, 3:6])))
        np.testing.assert_allclose(q[k] * np.sign(q[k, 0]), want, atol=1e-6)
    est = topics["vehicle_local_position"]
    np.testing.assert_array_equal(est["x"], f32(data.estimate[:, 1]))
    sp = topics["trajectory_setpoint"]
    ref = data.reference
    np.testing.assert_array_equal(cols(sp, "position", 3), f32(frames.enu_to_ned(ref[:, 0:3])))
    np.testing.assert_array_equal(cols(sp, "acceleration", 3), f32(frames.enu_to_ned(ref[:, 6:9])))
    np.testing.assert_array_equal(np.isnan(sp["yaw"]), np.isnan(data.reference_yaw[:, 0]))  # NaN until armed
    assert np.isnan(sp["yaw"]).any() and not np.isnan(sp["yaw"]).all()


def test_paper_frame_topics_and_actuators_are_exact(flight):
    data, _, _, topics = flight
    np.testing.assert_array_equal(np.column_stack([cols(topics["coax_state_groundtruth"], "q", 8),
                                                   cols(topics["coax_state_groundtruth"], "qd", 8),
                                                   cols(topics["coax_state_groundtruth"], "w", 2)]), data.truth)
    np.testing.assert_array_equal(cols(topics["coax_reference"], "q_ref", 8), data.q_ref)
    for name, want in (("coax_actuator_command", data.command), ("coax_actuator_applied", data.applied)):
        got = np.column_stack([topics[name][f] for f in ("tau_p", "tau_r", "w1", "w2")])
        np.testing.assert_array_equal(got, want)
    status = topics["vehicle_status"]
    assert [PHASES[i] for i in status["coax_phase"][:3]] == ["disarmed", "armed", "flying"]
    np.testing.assert_array_equal(status["arming_state"], np.where(status["coax_phase"] == 0, 1, 2))


def test_raw_sensors(flight):
    data, _, _, topics = flight
    imu = topics["sensor_combined"]
    np.testing.assert_array_equal(cols(imu, "gyro_rad", 3), f32(data.imu[:, 4:7]))
    np.testing.assert_array_equal(cols(imu, "accelerometer_m_s2", 3), f32(data.imu[:, 1:4]))
    assert np.median(imu["accelerometer_m_s2[2]"]) == pytest.approx(-9.8, abs=0.1)  # FRD: gravity reads -g on z
    gps = topics["vehicle_gps_position"]
    np.testing.assert_allclose(gps["timestamp_sample"] / 1e6, data.gps[:, 0], atol=1e-6)
    np.testing.assert_allclose((gps["timestamp"] - gps["timestamp_sample"]) / 1e6, AF.sensors.gps.delay_s, atol=1e-6)
    ned = np.array(frames.geodetic_to_ned(gps["latitude_deg"], gps["longitude_deg"], gps["altitude_msl_m"], Home())).T
    np.testing.assert_allclose(frames.ned_to_enu(ned), data.gps[:, 1:4], atol=1e-6)
    np.testing.assert_array_equal(gps["vel_d_m_s"], f32(-data.gps[:, 6]))
    baro = topics["vehicle_air_data"]
    np.testing.assert_allclose(baro["baro_alt_meter"] - Home().alt_m, data.baro[:, 1], atol=1e-4)


def test_params_and_info(flight):
    _, _, ulog, _ = flight
    assert ulog.initial_parameters == {"COAX_FF_EN": 1, "EKF2_GPS_NOISE": pytest.approx(0.3)}
    info = ulog.msg_info_dict
    assert {k: info[k] for k in INFO} == INFO
    assert info["sys_name"] == "coax-sitl" and info["coax_airframe"] == AF.name
    assert float(info["coax_tau_max"]) == AF.servo.tau_max and float(info["coax_w_max"]) == AF.rotor.w_max


def test_read_flight_round_trips_the_flight_data(flight):
    data, path, _, _ = flight
    got = read_flight(path)
    for f in dataclasses.fields(data):
        want, have = getattr(data, f.name), getattr(got, f.name)
        if f.name == "gps":
            np.testing.assert_allclose(have, want, atol=1e-6)
        elif f.name == "baro":
            np.testing.assert_allclose(have, want, atol=1e-4)
        elif f.name == "imu":
            np.testing.assert_array_equal(have[:, 0], want[:, 0])
            np.testing.assert_array_equal(have[:, 1:], f32(want[:, 1:]))
        elif f.name == "tracking":
            assert have == tuple(want)
        else:
            np.testing.assert_array_equal(have, want, err_msg=f.name)
    assert got.tau_max == AF.servo.tau_max and got.params["COAX_FF_EN"] == 1


def _estimate(t: float, k: int) -> Estimate:
    status = SensorStatus(SensorHealth.OK, t, k, 0)
    innovations = {"gps_pos": Innovation(t, np.array([0.1, -0.2]) * k, np.array([0.09, 0.1]), 0.01 * k),
                   "gps_vel": Innovation(t, np.array([0.01, 0.02, -0.03]), np.array([0.01] * 3), 0.2)}
    if k % 2:
        innovations["baro"] = Innovation(t, np.array([0.05]), np.array([0.008]), 0.3)
    return Estimate(t=t, pos_ned=np.array([1.0, 2.0, -3.0]) + k, vel_ned=np.array([0.1, 0.2, -0.3]),
                    quat_ned_frd=np.array([1.0, 0.0, 0.0, 0.0]), gyro_bias_frd=np.full(3, 1e-3),
                    accel_bias_frd=np.full(3, -2e-2), omega_frd=np.zeros(3), baro_offset_m=0.5 * k,
                    cov_diag=np.linspace(1e-4, 1.0, N_ERROR) * (k + 1), innovations=innovations,
                    health=EkfHealth(True, status, status, status))


def test_live_recorder_estimator_mag_encoders_params_text(tmp_path):
    path = tmp_path / "live.ulg"
    with FlightUlog(path, {"MPC_XY_VEL_MAX": 2.0}, {}, airframe=AF) as log:
        state, ref = np.zeros(16), np.zeros(15)
        for k in range(5):
            t = 0.1 * k
            log.step(t, None, state, ref, np.zeros(3), np.zeros(8), np.ones(4), None,
                     "flying" if k else "disarmed", Mode.HOLD if k else None)
            log.estimator(t, _estimate(t, k))
            log.sensor(MagSample(t, np.array([0.2, 0.0, 0.4])))
            log.sensor(ServoSample(t, np.array([0.01, -0.02])))
            log.sensor(BatterySample(t, 12.1 - 0.1 * k, 11.4, 3.2 * k, 1.0 - 0.01 * k))
        log.param("MPC_XY_VEL_MAX", 3.0)
        log.text(0.5, 4, "GPS glitch")
        with pytest.raises(TypeError, match="not a sensor sample"):
            log.sensor(object())
    ulog = ULog(str(path))
    topics = {d.name: d.data for d in ulog.data_list}
    assert "coax_state_groundtruth" not in topics and "coax_actuator_applied" not in topics  # not known live
    st = topics["estimator_states"]
    np.testing.assert_array_equal(cols(st, "covariances", N_ERROR)[3], f32(np.linspace(1e-4, 1.0, N_ERROR) * 4))
    states = cols(st, "states", N_NOMINAL)  # the kernels' layout
    np.testing.assert_array_equal(states[2, POS], f32([3.0, 4.0, -1.0]))
    np.testing.assert_array_equal(states[2, QUAT], [1.0, 0.0, 0.0, 0.0])
    np.testing.assert_array_equal(states[2, GYRO_BIAS], f32([1e-3] * 3))
    assert states[2, BARO_OFFSET] == 1.0 and (st["n_states"] == N_NOMINAL).all()
    inn, var, ratio = (topics[n] for n in ("estimator_innovations", "estimator_innovation_variances",
                                           "estimator_innovation_test_ratios"))
    np.testing.assert_array_equal(cols(inn, "gps_hpos", 2)[2], f32([0.2, -0.4]))
    np.testing.assert_array_equal(inn["gps_vvel"], f32([-0.03] * 5))
    np.testing.assert_array_equal(np.isnan(inn["baro_vpos"]), [True, False, True, False, True])
    assert np.isnan(inn["heading"]).all()  # never tested
    np.testing.assert_array_equal(var["baro_vpos"][1], f32(0.008))
    np.testing.assert_array_equal(cols(ratio, "gps_hpos", 2)[3], f32([0.03, 0.03]))
    np.testing.assert_array_equal(topics["sensor_mag"]["z"], f32([0.4] * 5))
    np.testing.assert_array_equal(topics["coax_hinge_encoder"]["theta_r"], [-0.02] * 5)
    bat = topics["battery_status"]  # PX4's topic, from the simulator's BATTERY_STATUS
    np.testing.assert_array_equal(bat["voltage_v"], f32(12.1 - 0.1 * np.arange(5)))
    np.testing.assert_array_equal(bat["discharged_mah"], f32(3.2 * np.arange(5)))
    status = topics["vehicle_status"]
    np.testing.assert_array_equal(status["nav_state"], [255, 4])  # written on change; 4: AUTO_LOITER
    assert ulog.changed_parameters == [(400_000, "MPC_XY_VEL_MAX", 3.0)]
    assert [(m.timestamp, m.message) for m in ulog.logged_messages] == [(500_000, "GPS glitch")]
    got = read_flight(path)
    assert np.isnan(got.truth).all() and got.truth.shape == (5, 18)
    np.testing.assert_array_equal(got.ekf.t, np.arange(5) / 10)
    np.testing.assert_array_equal(got.mag[:, 3], f32([0.4] * 5))


def test_failsafe_flags_are_written_on_a_change_and_once_a_second(tmp_path):
    """PX4's failsafe_flags topic (our FailsafeFlags fields, uint8_t): a row when a flag changes,
    else one per FAILSAFE_FLAGS_PERIOD_S (1 s), not one per step."""
    path = tmp_path / "autopilot.ulg"
    calm, lost = FailsafeFlags(), FailsafeFlags(gcs_connection_lost=True, battery_warning=2)
    with FlightUlog(path, {}, {}, airframe=AF) as log:
        for k in range(1000):  # 4 s at 250 Hz, the link lost from 2.5 s
            log.failsafe(k * 0.004, lost if k >= 625 else calm)
    d = next(d.data for d in ULog(str(path)).data_list if d.name == "failsafe_flags")
    np.testing.assert_array_equal(d["timestamp"], [0, 1_000_000, 2_000_000, 2_500_000, 3_500_000])
    np.testing.assert_array_equal(d["gcs_connection_lost"], [0, 0, 0, 1, 1])
    np.testing.assert_array_equal(d["battery_warning"], [0, 0, 0, 2, 2])
    assert [f.split("[")[0] for f in d if f != "timestamp"] == list(FLAG_NAMES)
