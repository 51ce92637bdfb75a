"""Flights with sensors, noise and the EKF in the loop (the paper's second experiment)."""
import numpy as np
import pytest

from coax_model.airframe import load_airframe
from coax_sim.metrics import corridor_distance
from coax_sim.runner import fly

pytestmark = pytest.mark.slow  # flies whole scenarios or starts the SITL processes

AF = load_airframe()


@pytest.fixture(scope="module")
def paper_square():
    return fly("square", plant_airframe=AF, estimator="ekf", sensor_preset="paper", seed=0)


def test_square_on_the_ekf_tracks_the_path(paper_square):
    m = paper_square.metrics
    assert m["rms_pos_err_m"] <= 0.2 and m["max_pos_err_m"] <= 0.5
    assert m["landed_and_disarmed"] and m["servo_sat_fraction"] < 0.01


def test_ekf_accuracy_on_the_square(paper_square):
    m = paper_square.metrics
    assert m["ekf_rms_roll_err_deg"] <= 0.5 and m["ekf_rms_pitch_err_deg"] <= 0.5
    assert m["ekf_rms_yaw_err_deg"] <= 2.0
    assert m["ekf_rms_horiz_pos_err_m"] <= 0.5 * m["gps_rms_horiz_err_m"]
    assert m["ekf_rms_vert_pos_err_m"] <= 0.5 * m["baro_rms_err_m"]
    assert m["ekf_rms_vel_err_mps"] <= 0.1
    # the raw sensors really were as noisy as the preset says
    assert m["gps_rms_horiz_err_m"] == pytest.approx(0.3 * np.sqrt(2), rel=0.15)
    assert m["baro_rms_err_m"] == pytest.approx(0.087, rel=0.2)


def test_px4_gazebo_gps_stays_in_a_corridor():
    r = fly("square", plant_airframe=AF, estimator="ekf", sensor_preset="px4-gazebo", seed=0)
    m, d = r.metrics, r.data
    t0, t1 = d.tracking
    k = (d.t >= t0) & (d.t <= t1)
    start = d.reference[k][0, :3]
    corners = start[:2] + 4.0 * np.array([[0, 0], [1, 0], [1, 1], [0, 1]])
    assert corridor_distance(d.truth[k, :3], corners, start[2]).max() <= 1.5
    assert m["ekf_rms_horiz_pos_err_m"] <= m["gps_rms_horiz_err_m"]  # no worse than raw GPS
    assert m["landed_and_disarmed"]


def test_same_seed_same_ekf_flight_other_seed_differs():
    a = fly("takeoff", plant_airframe=AF, estimator="ekf", seed=7)
    b = fly("takeoff", plant_airframe=AF, estimator="ekf", seed=7)
    c = fly("takeoff", plant_airframe=AF, estimator="ekf", seed=8)
    for key in ("truth", "estimate", "command", "imu", "gps", "baro"):
        assert np.array_equal(getattr(a.data, key), getattr(b.data, key), equal_nan=True)
    assert not np.array_equal(a.data.truth, c.data.truth)
