"""Actuator failure detection (autopilot/commander/actuator_check.py) on in-process flights: the
simulator breaks a rotor or a servo (``coax_sim.runner.fly`` with a scheduled fault), and the
check is fed, every armed step, the estimate the controller saw and the command that acted over
the last period (the flight's FlightData rows, as the commander feeds it). Detection times are
sim seconds after the fault; docs/failures.md#actuator-failure-detection has the table."""
import dataclasses
import functools

import numpy as np
import pytest

from autopilot.app.compose import build_vehicle
from autopilot.commander.actuator_check import (
    AIRBORNE_MARGIN_M,
    CBRK_FLIGHTTERM_ENGAGED,
    ActuatorCheck,
    ActuatorCheckConfig,
    ActuatorFailure,
)
from autopilot.mavlink.params import PARAM_DEFS, ParamStore
from coax_model.airframe import load_airframe
from coax_sim.runner import FlightData, fly
from coax_sim.scenarios import SCENARIOS
from sitl.fault_schedule import parse_fault

AF = load_airframe()
T_FAULT = 7.0  # the hover scenario holds 2 m from about 5.5 s


@functools.cache
def flight(scenario: str, estimator: str, fault: str | None = None, t_fault: float = T_FAULT,
           seconds_after: float | None = 0.8, plant_mass: float = 1.0, preset: str = "paper", seed: int = 0):
    """A flight with ``fault`` ("motor1:off") scheduled at t_fault, cut ``seconds_after`` it
    (None: the whole scenario)."""
    faults = [parse_fault(f"t={t_fault}:{fault}")] if fault else []
    end = None if seconds_after is None else t_fault + seconds_after
    return fly(scenario, plant_airframe=AF.scaled(plant_mass, plant_mass), autopilot_airframe=AF,
               estimator=estimator, sensor_preset=preset, seed=seed, faults=faults, max_time_s=end)


def detections(data: FlightData, check: ActuatorCheck | None = None,
               config: ActuatorCheckConfig = ActuatorCheckConfig()) -> list[tuple[float, ActuatorFailure]]:
    """(t, failure) as the check reports them, fed as the commander feeds it: every armed step,
    the estimate at t and the command of the step before."""
    check = check or ActuatorCheck(AF, config)
    out = []
    for k in range(1, len(data.t)):
        if data.phase[k] != "disarmed":
            t = float(data.t[k])
            out += [(t, f) for f in check.update(t, data.estimate[k, :8], data.estimate[k, 8:], data.command[k - 1])]
    return out


def test_the_parameters_are_px4s_failure_detector_and_flight_termination_breaker():
    defs = {d.name: d for d in PARAM_DEFS}
    assert (defs["FD_ACT_EN"].kind, defs["FD_ACT_EN"].default) == ("INT32", 1)  # PX4's default: on
    assert (defs["FD_ACT_MOT_TOUT"].kind, defs["FD_ACT_MOT_TOUT"].default, defs["FD_ACT_MOT_TOUT"].unit) == \
        ("INT32", 100, "ms")
    assert (defs["FD_ACT_MOT_THR"].default, defs["FD_ACT_MOT_THR"].unit) == (pytest.approx(0.2), "norm")
    assert defs["FD_ACT_SRV_RES"].unit == "rad/s^2" and defs["FD_ACT_MOT_RES"].default == pytest.approx(0.3)
    # PX4 ships the breaker engaged (121212: no termination); one rotor cannot fly this vehicle
    assert defs["CBRK_FLIGHTTERM"].default == 0 and defs["CBRK_FLIGHTTERM"].max == CBRK_FLIGHTTERM_ENGAGED
    assert {d.group for n, d in defs.items() if n.startswith("FD_ACT")} == {"Failure Detector"}
    assert not any(d.inert for n, d in defs.items() if n.startswith(("FD_ACT", "CBRK")))
    assert ActuatorCheckConfig().termination_enabled
    assert not ActuatorCheckConfig(termination_breaker=CBRK_FLIGHTTERM_ENGAGED).termination_enabled


def test_a_parameter_set_reaches_the_flights_check():
    store = ParamStore()
    commander, _ = build_vehicle(AF, store, estimator="truth")
    store.set("FD_ACT_MOT_TOUT", 300)
    store.set("CBRK_FLIGHTTERM", CBRK_FLIGHTTERM_ENGAGED)
    config = commander.actuator_check.config
    assert config.motor_timeout_ms == 300 and not config.termination_enabled


@pytest.mark.parametrize("estimator", ["ekf", "truth"])
@pytest.mark.parametrize("instance, name", [(1, "upper"), (2, "lower")])
def test_a_rotor_off_is_named_within_half_a_second(estimator, instance, name):
    """One rotor off: the vehicle yaws (the sign names the rotor) and sinks against the model."""
    found = detections(flight("hover", estimator, f"motor{instance}:off").data)
    assert [f for _, f in found] == [ActuatorFailure("motor", instance, f"motor {instance} ({name}) failure")]
    assert 0.1 < found[0][0] - T_FAULT < 0.5  # the spin-down (25 ms), the window, FD_ACT_MOT_TOUT


@pytest.mark.parametrize("fault, texts, scenario, t_fault", [
    ("servo1:stuck", ("servo 1 (pitch) stuck",), "hover", T_FAULT),
    ("servo2:stuck", ("servo 2 (roll) stuck",), "hover", T_FAULT),
    ("servo1:off", ("servo 1 (pitch) failure", "servo 1 (pitch) stuck"), "square", 17.0),
    ("servo2:off", ("servo 2 (roll) failure", "servo 2 (roll) stuck"), "hover", T_FAULT)])
def test_a_stuck_or_unpowered_hinge_is_named_within_0_6_s_in_an_ekf_flight(fault, texts, scenario, t_fault):
    """With the EKF's noise the controller keeps asking the hinges for torque; a locked hinge
    does not move when it should, an unpowered one moves as with no torque (or, if nothing
    moves it, looks stuck). In an EKF hover the unpowered pitch hinge is asked for too little
    torque to show (its residual stays under 1.6 rad/s^2): it is failed on the square's first
    leg, where the controller works it."""
    found = detections(flight(scenario, "ekf", fault, t_fault=t_fault).data)
    instance = int(fault[5])
    assert len(found) == 1 and found[0][1].kind == "servo" and found[0][1].instance == instance
    assert found[0][1].text in texts
    assert 0.0 < found[0][0] - t_fault < 0.6


def test_a_stuck_hinge_in_perfect_hover_is_invisible_until_the_vehicle_manoeuvres():
    """On the true state a hovering vehicle asks its hinges for no torque: a locked hinge behaves
    exactly as a working one, so nothing can be seen. Along the square's first leg the
    controller works the pitch hinge and a dead servo is found within half a second."""
    hover = flight("hover", "truth", "servo1:stuck", seconds_after=2.0).data
    assert detections(hover) == []
    after = hover.t >= T_FAULT
    assert np.abs(hover.command[after, 0]).max() < 1e-3  # N m: the torque that was asked for
    square = flight("square", "truth", "servo1:off", t_fault=17.0, seconds_after=0.8).data
    found = detections(square)
    assert [f.instance for _, f in found] == [1] and found[0][0] - 17.0 < 0.5


def test_a_stuck_rotor_is_a_failure_once_its_command_departs_from_the_stuck_speed():
    """STUCK holds the speed the rotor had: no residual while the controller asks for about that
    speed. In hover the vehicle starts to yaw and the command departs after about 6 s; on
    the takeoff climb the rotor is named about 4.4 s after it stuck."""
    hover = flight("hover", "ekf", "motor1:stuck", seconds_after=6.5).data
    (t, failure), = detections(hover)
    assert failure.text == "motor 1 (upper) failure" and t - T_FAULT > 1.0
    first = (hover.t > T_FAULT + 0.05) & (hover.t < T_FAULT + 0.5)
    assert np.abs(hover.command[first, 2] / hover.applied[first, 2] - 1.0).max() < 0.05  # nothing to see (15 %)
    found = detections(flight("takeoff", "truth", "motor1:stuck", t_fault=3.0, seconds_after=5.0).data)
    assert [f.text for _, f in found] == ["motor 1 (upper) failure"]
    assert 1.0 < found[0][0] - 3.0 < 5.0


def test_the_check_runs_airborne_once_per_flight_while_enabled_and_holds_fd_act_mot_tout():
    data = flight("hover", "truth", "motor1:off").data
    (t0, failure), = detections(data)
    assert detections(data, config=ActuatorCheckConfig(enabled=False)) == []  # FD_ACT_EN = 0
    late, = detections(data, config=ActuatorCheckConfig(motor_timeout_ms=300))
    assert late == (pytest.approx(t0 + 0.2), failure)
    # the model does not depend on the height: 1 m higher, the same; near the ground, nothing
    higher, low = data.estimate.copy(), data.estimate.copy()
    higher[:, 2] += 1.0
    low[:, 2] = AF.rest_height + 0.5 * AIRBORNE_MARGIN_M
    assert detections(dataclasses.replace(data, estimate=higher)) == [(t0, failure)]
    assert detections(dataclasses.replace(data, estimate=low)) == []
    check = ActuatorCheck(AF)
    assert detections(data, check) == [(t0, failure)] and check.failed == (failure,)
    assert detections(data, check) == []  # once per flight
    check.reset()
    assert check.failed == () and detections(data, check) == [(t0, failure)]


def test_a_vehicle_heavier_than_its_model_is_no_motor_failure():
    """50 % heavier: both rotors fall short of the model alike (about half a hover w^2 each,
    above FD_ACT_MOT_RES), which no single rotor explains. (The vehicle climbs only to 0.8 m:
    its integrators saturate.)"""
    result = flight("hover", "truth", seconds_after=5.0, plant_mass=1.5)
    airborne = result.data.t > 8.0
    assert result.crash is None and result.data.truth[airborne, 2].min() > AF.rest_height + 0.5
    assert detections(result.data) == []


@pytest.mark.slow
@pytest.mark.parametrize("estimator", ["truth", "ekf"])
@pytest.mark.parametrize("scenario", SCENARIOS)
def test_no_false_alarm_over_the_paper_scenarios(scenario, estimator):
    """Takeoff, hold, helix, square and every landing, armed to disarmed."""
    result = flight(scenario, estimator, seconds_after=None, seed=1)
    assert result.crash is None and result.metrics["goal_reached"]
    assert detections(result.data) == []


@pytest.mark.slow
@pytest.mark.parametrize("scenario, preset, mass", [("helix", "px4-gazebo", 1.0), ("square", "paper", 1.1)])
def test_no_false_alarm_with_correlated_gps_error_or_a_heavier_plant(scenario, preset, mass):
    result = flight(scenario, "ekf", seconds_after=None, plant_mass=mass, preset=preset, seed=2)
    assert result.crash is None and detections(result.data) == []
