"""Hold mode: a DO_REPOSITION flies there in Hold and turns to the heading."""
import math

import numpy as np
import pytest

from autopilot.commander.modes import Mode
from tests.autopilot.navigator.loop import OK, REST, airborne


def test_reposition_flies_there_in_hold_and_turns():
    loop = airborne(1.5)
    c = loop.commander
    target = np.array([-2.0, 1.5, REST + 2.5])
    lat, lon, alt = loop.geodetic(target)
    assert c.reposition(loop.t, lat, lon, alt, yaw_rad=0.0) == OK  # face north
    assert c.mode is Mode.HOLD
    loop.run(15.0)
    assert np.linalg.norm(loop.pos - target) < 0.02
    assert loop.core.plant.q[5] == pytest.approx(math.pi / 2, abs=0.02)  # north = +y in W
    assert loop.tracking_error().max() < 0.05


def test_hold_stops_a_moving_vehicle_where_it_is():
    loop = airborne(1.5)
    c = loop.commander
    assert c.reposition(loop.t, *loop.geodetic([4.0, 0.0, 0.0])[:2], math.nan) == OK
    loop.run(3.0)
    x_moving = loop.pos[0]
    assert 0.5 < x_moving < 3.5
    assert c.set_mode(loop.t, Mode.POSITION) == OK and c.set_mode(loop.t, Mode.HOLD) == OK  # a plain Hold: stop
    loop.run(8.0)
    assert x_moving < loop.pos[0] < 3.0  # braked smoothly, did not go on to the old target
    assert np.linalg.norm(np.diff(np.array(loop.truth[-10:]), axis=0), axis=1).max() < 1e-4
