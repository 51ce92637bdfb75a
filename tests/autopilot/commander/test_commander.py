"""The commander: arming and disarming with PX4's MAV_RESULT codes and reasons, the mode
selection at arming, auto-disarms."""
import math

import pytest
from pymavlink.dialects.v20 import common as mavlink

from autopilot.commander.config import CommanderConfig
from autopilot.commander.modes import Mode
from autopilot.flight.stack import FlightStack
from tests.autopilot.navigator.loop import AF, CMD, OK, REST, Loop, airborne, vehicle

M = mavlink


def test_denials_return_the_px4_codes_and_a_reason():
    loop = Loop()
    c = loop.commander
    loop.run(0.1)
    assert c.mission_start(loop.t) == (M.MAV_RESULT_DENIED, "Mission start denied: no mission")
    assert c.set_mode(loop.t, Mode.MISSION) == (M.MAV_RESULT_DENIED, "Mission denied: no mission")
    assert loop.navigator.mission_state == M.MISSION_STATE_NO_MISSION
    code, why = c.reposition(loop.t, 47.0, 8.0, 500.0)
    assert code == M.MAV_RESULT_TEMPORARILY_REJECTED and why
    assert c.disarm() == OK  # already disarmed: idempotent
    assert c.arm(loop.t) == OK and c.arm(loop.t) == OK
    loop.run(0.01)
    assert loop.kinds("armed") == [True]
    c.disarm()
    loop = airborne(1.0)
    c = loop.commander
    assert c.disarm() == (M.MAV_RESULT_DENIED, "Disarming denied: not landed") and c.armed
    code, why = c.orbit(loop.t, 0.0, 1.0, math.nan, math.nan, math.nan)
    assert code == M.MAV_RESULT_DENIED and "radius" in why
    assert c.arm(loop.t) == OK  # armed in the air: idempotent
    assert c.disarm(force=True) == OK and not c.armed
    loop.run(0.2)
    code, why = c.arm(loop.t)  # falling, in the air
    assert code == M.MAV_RESULT_DENIED and "ground" in why and not c.armed


def test_arming_needs_the_estimator_ready():
    c = vehicle(FlightStack(AF, estimator="ekf"))
    code, why = c.arm(0.0)
    assert code == M.MAV_RESULT_TEMPORARILY_REJECTED and "EKF aligning" in why and not c.armed


def test_preflight_auto_disarm_after_com_disarm_prflt():
    loop = Loop(cmd=CommanderConfig(disarm_preflight_s=3.0))
    c = loop.commander
    loop.run(0.1)
    t_arm = loop.t
    assert c.arm(t_arm) == OK and c.landed_state == M.MAV_LANDED_STATE_ON_GROUND
    assert loop.wait_disarmed(5.0)
    assert loop.t - t_arm == pytest.approx(3.0, abs=0.01)
    assert loop.kinds("armed") == [True, False]
    assert loop.kinds("statustext") == [(M.MAV_SEVERITY_INFO, "Disarmed: no takeoff")]
    assert abs(loop.pos[2] - REST) < 0.005  # never left the ground


@pytest.mark.parametrize("mode", [Mode.LAND, Mode.RETURN])
def test_land_or_return_on_the_ground_disarms_after_com_disarm_land(mode):
    loop = Loop(cmd=CommanderConfig(disarm_after_land_s=1.5))
    c = loop.commander
    loop.run(0.1)
    assert c.arm(loop.t) == OK
    loop.run(1.0)
    t_cmd = loop.t
    assert (c.land if mode is Mode.LAND else c.rtl)(t_cmd) == OK and c.mode is mode
    assert loop.wait_disarmed(5.0)
    assert loop.t - t_cmd == pytest.approx(1.5, abs=0.01)  # not COM_DISARM_PRFLT (10 s)
    assert abs(loop.pos[2] - REST) < 0.005


def test_arming_in_a_mode_that_cannot_fly_now_holds():
    loop = Loop()
    c = loop.commander
    loop.run(0.1)
    assert c.land(loop.t) == OK and c.mode is Mode.LAND and not c.armed
    assert c.arm(loop.t) == OK and c.mode is Mode.HOLD
    assert loop.kinds("mode") == []  # events are collected by step
    loop.run(0.01)
    assert loop.kinds("mode") == [Mode.LAND, Mode.HOLD]


def test_a_takeoff_is_refused_after_the_touchdown():
    loop = airborne(1.0)
    c = loop.commander
    assert c.land(loop.t) == OK
    assert loop.run(15.0, lambda lp: lp.stack.arming.touched_down)
    assert c.takeoff(loop.t) == (M.MAV_RESULT_TEMPORARILY_REJECTED, "Takeoff denied: landing")
    assert c.mode is Mode.LAND


def test_the_config_reaches_the_arming_state_machine_and_the_land_detector():
    loop = Loop()
    cfg = CommanderConfig(disarm_after_land_s=7.0, landed_height_m=0.05)
    loop.commander.config = cfg
    assert loop.stack.arming.config is cfg and loop.stack.land_detector.config is cfg
    assert loop.commander.config is cfg and CMD is not cfg
