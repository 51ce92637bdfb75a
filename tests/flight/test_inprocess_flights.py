"""In-process flights on true state: the tracking bounds of the control issue."""
import numpy as np
import pytest

import autopilot.flight.control.lqr as lqr_module
from autopilot.flight.control.design import ControllerConfig
from coax_model.airframe import load_airframe
from coax_sim.runner import fly
from coax_sim.scenarios import ScenarioParams

pytestmark = pytest.mark.slow  # flies whole scenarios or starts the SITL processes

AF = load_airframe()


@pytest.fixture(scope="module")
def helix():
    return fly("helix", plant_airframe=AF)


@pytest.fixture(scope="module")
def square():
    return fly("square", plant_airframe=AF)


def test_helix_tracking(helix):
    m = helix.metrics
    assert m["rms_pos_err_m"] <= 0.005 and m["max_pos_err_m"] <= 0.015
    assert m["landed_and_disarmed"]
    # the path was really flown: 2 m radius, climbing 4.5 m over the 45 s circle
    d = helix.data
    assert np.ptp(d.truth[:, 0]) == pytest.approx(4.0, abs=0.05)
    assert d.truth[:, 2].max() - AF.rest_height == pytest.approx(2.0 + 0.1 * 45, abs=0.05)


def test_helix_without_feedforward_lags(helix):
    m = fly("helix", plant_airframe=AF, controller=ControllerConfig(feedforward=False)).metrics
    assert m["rms_pos_err_m"] > 5 * helix.metrics["rms_pos_err_m"]  # the paper's design chases the path


def test_square_tracking_corners_included(square):
    m = square.metrics
    assert m["rms_pos_err_m"] <= 0.010 and m["max_pos_err_m"] <= 0.030
    corners = np.array([[0, 0], [4, 0], [4, 4], [0, 4]])
    xy = square.data.truth[:, :2]
    for c in corners:
        assert np.min(np.linalg.norm(xy - c, axis=1)) < 0.01


def test_commands_within_actuator_limits(helix, square):
    for r in (helix, square):
        u = r.data.command
        assert np.all(np.abs(u[:, :2]) <= AF.servo.tau_max)
        assert np.all((u[:, 2:] >= 0) & (u[:, 2:] <= AF.rotor.w_max))
        assert 0.0 <= r.metrics["servo_sat_fraction"] <= 1.0


def test_hover_with_ten_percent_more_mass_and_inertia():
    heavy = AF.scaled(mass=1.1, inertia=1.1)
    with_int = fly("hover", plant_airframe=heavy, autopilot_airframe=AF)
    d = with_int.data
    t0, t1 = d.tracking  # from 5 s after reaching the hover height
    m = (d.t >= t0) & (d.t <= t1)
    assert np.max(np.abs(d.truth[m, 2] - d.reference[m, 2])) <= 0.005
    no_int = fly("hover", plant_airframe=heavy, autopilot_airframe=AF,
                 controller=ControllerConfig(integral=False)).metrics
    assert no_int["rms_alt_err_m"] > 0.5  # sags ~0.7 m without integral action


def test_delay_aware_design_flies_a_loop_with_one_sample_of_latency():
    r = fly("hover", plant_airframe=AF, controller=ControllerConfig(delay_samples=1), command_delay=1)
    assert r.metrics["max_pos_err_m"] < 0.005 and r.metrics["landed_and_disarmed"]


def test_any_heading_flies_the_same(helix):
    m = fly("helix", plant_airframe=AF, params=ScenarioParams(yaw=2.0)).metrics
    assert m["rms_pos_err_m"] <= 0.005 and m["max_pos_err_m"] <= 0.015
    assert m["rms_pos_err_m"] == pytest.approx(helix.metrics["rms_pos_err_m"], rel=0.5)


def test_same_seed_same_flight_bit_for_bit(monkeypatch):
    calls = []
    real = lqr_module.design
    monkeypatch.setattr(lqr_module, "design", lambda *a, **k: calls.append(1) or real(*a, **k))
    a = fly("takeoff", plant_airframe=AF, seed=3)
    b = fly("takeoff", plant_airframe=AF, seed=3)
    assert len(calls) == 2  # the gain is designed once per flight, never per step
    for key in ("truth", "estimate", "reference", "command", "applied"):
        assert np.array_equal(getattr(a.data, key), getattr(b.data, key), equal_nan=True)
    timing = {"wall_time_s", "rtf"}
    assert {k: v for k, v in a.metrics.items() if k not in timing} == \
           {k: v for k, v in b.metrics.items() if k not in timing}


def test_a_landing_longer_than_20_s_ends_disarmed_and_the_flight_ends_at_the_disarm():
    """The runner once cut a flight 20 s after the landing command: a landing from 10 m at
    0.4 m/s (24 s) ended "not disarmed". It now ends 0.5 s after the disarm."""
    r = fly("hover", plant_airframe=AF, params=ScenarioParams(height=10.0, hover_time=8.0))
    d = r.data
    assert r.metrics["landed_and_disarmed"] and r.metrics["goal_reached"]
    landing = d.t[np.flatnonzero(d.phase == "landing")[0]]
    disarmed = d.t[np.flatnonzero((d.phase == "disarmed") & (d.t > landing))[0]]
    assert disarmed - landing > 24.0 and d.t[-1] - disarmed == pytest.approx(0.5, abs=0.01)


def test_a_landing_that_outlasts_the_timeout_fails_the_goal(monkeypatch):
    import coax_sim.runner as runner
    monkeypatch.setattr(runner, "LAND_TIMEOUT_S", 5.0)  # s after the landing command
    m = fly("hover", plant_airframe=AF, params=ScenarioParams(height=10.0, hover_time=8.0)).metrics
    assert not m["landed_and_disarmed"] and "landed_and_disarmed" in m["goal_failures"] and not m["goal_reached"]
