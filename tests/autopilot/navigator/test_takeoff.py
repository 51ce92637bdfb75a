"""Takeoff mode: a NaN takeoff climbs to MIS_TAKEOFF_ALT, then hands over to Hold."""
import pytest
from pymavlink.dialects.v20 import common as mavlink

from autopilot.commander.modes import Mode
from tests.autopilot.navigator.loop import REST, airborne

M = mavlink


@pytest.mark.parametrize("alt", [1.5, 2.0])
def test_takeoff_reaches_the_takeoff_altitude_then_holds(alt):
    loop = airborne(alt)
    c = loop.commander
    assert loop.pos[2] - REST == pytest.approx(alt, abs=0.1)
    assert loop.kinds("mode") == [Mode.TAKEOFF, Mode.HOLD] and loop.kinds("armed") == [True]
    loop.run(3.0)
    assert c.mode is Mode.HOLD and c.landed_state == M.MAV_LANDED_STATE_IN_AIR
    assert loop.pos[2] - REST == pytest.approx(alt, abs=0.01)
    assert loop.tracking_error().max() < 0.02


def test_landed_state_is_takeoff_during_the_climb():
    from tests.autopilot.navigator.loop import OK, Loop
    loop = Loop()
    c = loop.commander
    loop.run(0.1)
    assert c.takeoff(loop.t, loop.geodetic([0.0, 0.0, REST + 1.5])[2]) == OK and not c.armed  # Takeoff, waiting
    assert c.mode is Mode.TAKEOFF and c.landed_state == M.MAV_LANDED_STATE_ON_GROUND
    assert c.arm(loop.t) == OK and c.landed_state == M.MAV_LANDED_STATE_TAKEOFF  # arming starts the climb
    assert loop.run(20.0, lambda lp: c.mode is Mode.HOLD)
    assert c.landed_state == M.MAV_LANDED_STATE_IN_AIR
    assert loop.pos[2] - REST == pytest.approx(1.5, abs=0.1)  # the command's altitude, not MIS_TAKEOFF_ALT
