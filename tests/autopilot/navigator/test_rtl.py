"""Return mode: climb to RTL_RETURN_ALT, fly home, land, disarm."""
import math

import numpy as np
import pytest

from autopilot.commander.modes import Mode
from tests.autopilot.navigator.loop import OK, REST, airborne


def test_rtl_climbs_flies_home_and_disarms():
    loop = airborne(1.0)
    c = loop.commander
    assert c.reposition(loop.t, *loop.geodetic([3.0, -2.0, 0.0])[:2], math.nan) == OK
    assert loop.run(20.0, lambda lp: np.linalg.norm(lp.pos[:2] - [3.0, -2.0]) < 0.05)
    assert c.mode is Mode.HOLD
    assert c.rtl(loop.t) == OK and c.mode is Mode.RETURN
    assert loop.wait_disarmed(40.0)
    assert max(p[2] for p in loop.truth) - REST == pytest.approx(3.0, abs=0.05)  # RTL_RETURN_ALT
    assert np.linalg.norm(loop.pos[:2]) < 0.3 and abs(loop.pos[2] - REST) < 0.01
