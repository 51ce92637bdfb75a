"""Land mode: down where the vehicle is, disarmed COM_DISARM_LAND after the touchdown."""
import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mavlink

from autopilot.commander.modes import Mode
from tests.autopilot.navigator.loop import OK, REST, airborne

M = mavlink


def test_land_ends_on_the_ground_and_disarms_after_com_disarm_land():
    loop = airborne(1.5)
    c = loop.commander
    assert c.land(loop.t) == OK and c.mode is Mode.LAND
    assert loop.run(15.0, lambda lp: c.landed_state == M.MAV_LANDED_STATE_ON_GROUND)
    t_down = loop.t
    assert loop.wait_disarmed(5.0)
    assert loop.t - t_down == pytest.approx(2.0, abs=0.1)  # COM_DISARM_LAND
    assert abs(loop.pos[2] - REST) < 0.01 and np.linalg.norm(loop.pos[:2]) < 0.05
    assert c.landed_state == M.MAV_LANDED_STATE_ON_GROUND and loop.kinds("armed") == [True, False]
    assert any("disarmed" in text for _, text in loop.kinds("statustext"))
