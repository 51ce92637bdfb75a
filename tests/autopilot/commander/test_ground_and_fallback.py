"""The land detector sees the ground in every mode (issue 12: a vehicle on the ground in
Mission with its rotors at 0 stayed "in air, armed"), and the guarded fallback: a non-finite
estimate or command never reaches the actuators; the stack descends or stops the motors and
the commander lands and reports it (true-state vehicles, sim time)."""
import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mavlink

from autopilot.commander.modes import Mode
from autopilot.flight.stack import FALLBACK_THRUST_FRAC, FlightStack
from coax_model.dynamics import hover_input
from tests.autopilot.navigator.loop import AF, CMD, OK, REST, Loop, airborne

M = mavlink
W_HOVER = hover_input(AF)[2:]


def recording(loop: Loop) -> list[np.ndarray]:
    """Every command the commander returns from now on."""
    commands: list[np.ndarray] = []
    step = loop.commander.step
    loop.commander.step = lambda t: commands.append(step(t)) or commands[-1]
    return commands


def estimate_goes_nan(loop: Loop) -> None:
    """From now on the stack's true-state input is NaN."""
    stack = loop.stack
    stack.set_truth = lambda q, qd: FlightStack.set_truth(stack, np.full(8, np.nan), qd)


def test_a_waypoint_under_the_ground_lands_and_disarms_in_mission():
    """The flight of reproduction 4 (the upload check now refuses the mission; set directly)."""
    loop = airborne(1.0)
    c = loop.commander
    c.set_mission([loop.item(0, M.MAV_CMD_NAV_WAYPOINT, z=-100.0)])
    assert c.set_mode(loop.t, Mode.MISSION) == OK
    assert loop.run(20.0, lambda lp: lp.commander.landed_state == M.MAV_LANDED_STATE_ON_GROUND)
    t_down = loop.t
    assert c.armed and c.mode is Mode.MISSION and abs(loop.pos[2] - REST) < 0.01
    assert loop.wait_disarmed(5.0)
    assert loop.t - t_down == pytest.approx(CMD.disarm_after_land_s, abs=0.01)  # COM_DISARM_LAND
    assert loop.kinds("statustext")[-1] == (M.MAV_SEVERITY_INFO, "Landed: disarmed")


def test_a_non_finite_estimate_in_flight_descends_blind_and_disarms():
    loop = airborne(2.0)
    c = loop.commander
    commands = recording(loop)
    estimate_goes_nan(loop)
    t0 = loop.t
    assert loop.wait_disarmed(10.0)
    assert np.isfinite(commands).all()
    descent = commands[1]
    np.testing.assert_allclose(descent, [0.0, 0.0, *(np.sqrt(FALLBACK_THRUST_FRAC) * W_HOVER)])
    # the fall from 2 m (+ 0.5 m) at 5 % below hover thrust, plus 1 s
    blind = np.sqrt(2 * 2.5 / (AF.environment.g * (1 - FALLBACK_THRUST_FRAC))) + 1.0
    assert loop.t - t0 == pytest.approx(blind, abs=0.02)
    assert c.mode is Mode.LAND and loop.kinds("mode")[-1] is Mode.LAND
    assert loop.kinds("statustext")[-2:] == [(M.MAV_SEVERITY_CRITICAL, "Failsafe: estimate not finite: descending"),
                                             (M.MAV_SEVERITY_CRITICAL, "Failsafe: estimate not finite: disarmed")]
    assert loop.pos[2] < REST + 0.3  # it came down
    loop.run(0.5)
    assert np.isfinite(commands).all() and not np.any(commands[-1])


def test_a_non_finite_estimate_armed_on_the_ground_stops_the_motors_at_once():
    loop = Loop()
    c = loop.commander
    loop.run(0.1)
    assert c.arm(loop.t) == OK
    loop.run(0.5)
    commands = recording(loop)
    estimate_goes_nan(loop)
    loop.step()
    assert not c.armed and not np.any(commands[0])
    assert loop.kinds("statustext")[-1] == (M.MAV_SEVERITY_CRITICAL, "Failsafe: estimate not finite: disarmed")


def test_a_non_finite_command_descends_on_the_live_estimate_and_disarms_on_the_ground():
    loop = airborne(1.0)
    c, stack = loop.commander, loop.stack
    commands = recording(loop)
    stack.plan.hold(loop.t, np.full(3, np.nan), 0.0)  # a reference gone NaN
    t0 = loop.t
    loop.step()
    assert stack.fallback == "command not finite" and np.isfinite(commands).all()
    assert loop.wait_disarmed(8.0)
    assert loop.t - t0 < 5.0  # the land detector saw the ground before the blind limit
    assert abs(loop.pos[2] - REST) < CMD.landed_height_m and np.isfinite(commands).all()
    assert loop.kinds("statustext")[-2:] == [(M.MAV_SEVERITY_CRITICAL, "Failsafe: command not finite: descending"),
                                             (M.MAV_SEVERITY_CRITICAL, "Failsafe: command not finite: disarmed")]
    assert c.arm(loop.t) == OK and stack.fallback is None  # a new flight
