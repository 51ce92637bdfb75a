"""The global position check (PX4's checkPosVelValidity): 1 s of passing checks before a
position becomes valid, lost at once when the estimator's flag drops or eph reaches 2.5 times
COM_POS_FS_EPH; -1 accepts any accuracy."""
import math

from autopilot.commander.position_check import PositionCheck


def test_probation_after_a_failure_and_hysteresis_in_the_accuracy():
    p = PositionCheck()
    assert p.update(0.0, True, 1.0, 5.0)  # never failed: no probation
    assert p.update(0.1, True, 12.0, 5.0)  # valid: kept up to 2.5 x 5 m
    assert not p.update(0.2, True, 12.5, 5.0)
    assert not p.update(0.3, True, 4.0, 5.0)  # probation from the last failure
    assert not p.update(1.2, True, 4.0, 5.0)
    assert p.update(1.21, True, 4.0, 5.0)
    assert not p.update(1.3, False, 0.1, 5.0)  # the estimator's flag
    assert not p.update(2.3, True, 5.0, 5.0)  # not below the required accuracy
    assert not p.update(3.3, True, 4.9, 5.0)
    assert p.update(3.31, True, 4.9, 5.0)


def test_minus_one_accepts_any_accuracy_but_not_a_lost_one():
    p = PositionCheck()
    assert p.update(0.0, True, 1e6, -1.0)
    assert not p.update(0.1, True, math.inf, -1.0)
    assert not p.update(0.2, True, math.nan, -1.0)
