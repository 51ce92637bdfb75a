"""The run metrics every flight mode writes: one summary, in one key order, from known series."""
import numpy as np
import pytest

from coax_sim.metrics import (
    GOAL_GPS_SIGMAS,
    GOAL_RADIUS_M,
    goal_metrics,
    goal_report,
    run_metrics,
    tracking_metrics,
)
from coax_sim.runner import FlightData

DT = 0.004


def flight(offset_m: float = 0.1, n: int = 1000) -> FlightData:
    """A flight whose true position sits offset_m east of its reference all along (level)."""
    t = np.arange(n) * DT
    truth, reference = np.zeros((n, 18)), np.zeros((n, 15))
    truth[:, 0] = offset_m
    command = np.zeros((n, 4))
    command[: n // 4, 0] = 1e3  # a quarter of the steps saturate the servo
    phase = np.array(["disarmed"] + ["flying"] * (n - 2) + ["disarmed"])
    return FlightData(t=t, truth=truth, estimate=truth[:, :16].copy(), reference=reference,
                      reference_yaw=np.zeros((n, 3)), q_ref=np.zeros((n, 8)), command=command,
                      applied=command.copy(), phase=phase, tracking=(1.0, 3.0))


def test_tracking_metrics_of_a_constant_offset():
    m = tracking_metrics(flight(0.1), tau_max=0.5)
    assert m["rms_pos_err_m"] == pytest.approx(0.1) and m["max_pos_err_m"] == pytest.approx(0.1)
    assert m["rms_alt_err_m"] == 0.0 and m["rms_att_err_deg"] == 0.0
    assert m["servo_sat_fraction"] == pytest.approx(249 / 998)  # saturated armed steps / armed steps
    assert m["landed_and_disarmed"] and m["tracking_window_s"] == [1.0, 3.0]


def test_run_summary_keys_in_order_inprocess_and_split(airframe):
    data = flight()
    common = dict(scenario="hover", seed=3, feedforward=True, dt=DT, wall_time_s=2.0, sensor_preset="paper")
    truth = run_metrics(data, airframe, estimator="truth", **common)
    assert list(truth)[:7] == ["scenario", "seed", "estimator", "feedforward", "sim_time_s", "wall_time_s", "rtf"]
    assert truth["sim_time_s"] == pytest.approx(4.0) and truth["rtf"] == pytest.approx(2.0)
    assert "sensor_preset" not in truth and "ekf_rms_pos_err_m" not in truth
    split = run_metrics(data, airframe, estimator="ekf", mode="split", **common)
    assert list(split)[:4] == ["scenario", "seed", "estimator", "mode"] and split["mode"] == "split"
    assert split["sensor_preset"] == "paper" and split["ekf_rms_pos_err_m"] == 0.0  # estimate = truth
    assert {k: v for k, v in split.items() if k in truth} == {**truth, "estimator": "ekf"}


def test_hold_goal_is_the_largest_position_error_within_the_radius():
    ok = goal_metrics(flight(0.1), "hover", landed_and_disarmed=True)
    assert ok == {"goal": "hold", "goal_error_m": pytest.approx(0.1), "goal_radius_m": GOAL_RADIUS_M,
                  "goal_reached": True, "goal_failures": []}
    off = goal_metrics(flight(GOAL_RADIUS_M + 0.01), "hover", landed_and_disarmed=True)
    assert not off["goal_reached"] and off["goal_failures"] == ["hold"]
    assert goal_report(off) == "hold: error 0.260 m > 0.25 m"


def test_every_failure_is_named_in_order():
    m = goal_metrics(flight(1.0), "square", landed_and_disarmed=False, crash="crash at t = 3.0 s, impact 4 m/s")
    assert m["goal"] == "track" and m["goal_failures"] == ["track", "landed_and_disarmed", "crashed"]
    assert goal_report(m) == "track: error 1.000 m > 0.25 m; landed_and_disarmed; crashed"


def test_a_nan_flight_or_one_that_ended_early_misses_its_goal():
    data = flight(0.0)
    data.truth[500, 2] = np.nan
    assert goal_metrics(data, "hover", landed_and_disarmed=True)["goal_failures"] == ["hold"]
    short = goal_metrics(flight(0.0, n=100), "helix", landed_and_disarmed=True)  # ends at 0.4 s, window from 1 s
    assert short["goal_error_m"] is None and short["goal_failures"] == ["track"]
    assert goal_report(short) == "track: no tracking window flown"


def test_an_ekf_flights_radius_grows_with_its_gps_error():
    m = goal_metrics(flight(1.0), "hover", landed_and_disarmed=True, gps_rms_horiz_err_m=0.4)
    assert m["goal_radius_m"] == pytest.approx(GOAL_RADIUS_M + GOAL_GPS_SIGMAS * 0.4) and m["goal_reached"]


def test_takeoff_goal_is_reaching_the_altitude_and_holding_it():
    """The climb may lag (a heavier plant, before the integrator catches up); from the first
    step the reference is at its final altitude, the true altitude must stay within the radius."""
    data = flight(0.0)
    data.reference[:, 2] = np.clip(data.t - 1.0, 0.0, 1.0) * 2.0  # climbs 2 m over 1-2 s, then holds
    data.truth[:, 2] = data.reference[:, 2] - np.where(data.t < 2.0, 0.5, 0.1)
    m = goal_metrics(data, "takeoff", landed_and_disarmed=True)
    assert m["goal"] == "altitude" and m["goal_error_m"] == pytest.approx(0.1) and m["goal_reached"]
    data.truth[data.t > 2.5, 2] -= 0.3  # sinks after reaching the height
    assert goal_metrics(data, "takeoff", landed_and_disarmed=True)["goal_failures"] == ["altitude"]


def test_run_metrics_ends_with_the_goal(airframe):
    m = run_metrics(flight(0.1), airframe, scenario="hover", seed=0, estimator="truth", feedforward=True, dt=DT,
                    wall_time_s=1.0, sensor_preset="paper")
    assert list(m)[-5:] == ["goal", "goal_error_m", "goal_radius_m", "goal_reached", "goal_failures"]
    assert m["goal_reached"]
    crashed = run_metrics(flight(0.1), airframe, scenario="hover", seed=0, estimator="truth", feedforward=True,
                          dt=DT, wall_time_s=1.0, sensor_preset="paper", crash="crash at t = 2.0 s")
    assert crashed["goal_failures"] == ["crashed"]


def test_tilt_jitter_is_roll_and_pitch_against_the_feedforward_and_ignores_yaw():
    """A roll swinging +-2 deg and a pitch +-1 deg (square waves) about a feedforward attitude
    tilted 5 deg, with a 3 deg heading error: sqrt(2^2 + 1^2) deg RMS; the attitude error counts
    the heading too."""
    data = flight(0.0)
    sign = np.where(np.arange(len(data.t)) % 2 == 0, 1.0, -1.0)
    data.q_ref[:, 4] = np.radians(5.0)
    data.truth[:, 3] = np.radians(2.0) * sign
    data.truth[:, 4] = np.radians(5.0) + np.radians(1.0) * sign
    data.truth[:, 5] = np.radians(3.0)
    m = tracking_metrics(data, tau_max=0.5)
    assert m["rms_tilt_jitter_deg"] == pytest.approx(np.sqrt(5.0), rel=1e-12)
    assert m["rms_att_err_deg"] > m["rms_tilt_jitter_deg"] + 0.5
