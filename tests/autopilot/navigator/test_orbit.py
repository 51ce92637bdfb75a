"""Position mode with a DO_ORBIT: a circle of the commanded radius, clockwise for radius > 0."""
import math

import numpy as np

from autopilot.commander.modes import Mode
from tests.autopilot.navigator.loop import OK, airborne


def test_orbit_flies_a_circle_reported_as_position():
    loop = airborne(1.5)
    c = loop.commander
    lat, lon, _ = loop.geodetic([0.0, 0.0, 0.0])
    assert c.orbit(loop.t, 1.0, 0.5, lat, lon, math.nan) == OK
    assert c.mode is Mode.POSITION
    t0 = loop.t
    loop.run(30.0)
    ts, truth = np.array(loop.ts), np.array(loop.truth)
    on = ts > t0 + 8.0
    r = np.linalg.norm(truth[on, :2], axis=1)
    assert np.abs(r - 1.0).max() < 0.02
    ang = np.unwrap(np.arctan2(truth[on, 1], truth[on, 0]))
    assert ang[-1] < ang[0] - 2.0  # clockwise (radius > 0), about half a turn per 6.3 s
    assert c.set_mode(loop.t, Mode.HOLD) == OK
    loop.run(5.0)
    assert np.linalg.norm(np.diff(np.array(loop.truth[-10:]), axis=0), axis=1).max() < 1e-4
