"""The failsafe policy alone (autopilot/commander/failsafe.py): one action per step, the most
severe wins, a condition acts once (again only when it asks for more), COM_FAIL_ACT_T's Hold
first, the user's takeover, and the parameters' actions as PX4's failsafe.cpp maps them."""
import pytest
from pymavlink.dialects.v20 import common as mavlink

from autopilot.commander.failsafe import (
    Action,
    FailsafeFlags,
    FailsafePolicy,
    Request,
    battery_action,
    datalink_action,
    failsafe_texts,
    geofence_action,
)

M = mavlink
W, C = M.MAV_SEVERITY_WARNING, M.MAV_SEVERITY_CRITICAL
GCS = Request("gcs", Action.RETURN, "GCS connection lost", C, hold_first=True)
POSITION = Request("position", Action.DESCEND, "no valid global position", C)


def test_the_most_severe_request_acts_and_the_first_of_equals_is_told():
    p = FailsafePolicy()
    low = Request("battery low", Action.WARN, "battery low (14 %)")
    ekf = Request("ekf", Action.DESCEND, "EKF state not finite", C)
    d = p.update(0.0, [low, GCS, ekf, POSITION], 0.0, True)
    assert d.action is Action.DESCEND
    assert d.texts == ((W, "Battery low (14 %)"), (C, "Failsafe: EKF state not finite: landing"))
    assert p.active is Action.DESCEND


def test_a_condition_acts_once_and_again_only_when_it_asks_for_more():
    p = FailsafePolicy()
    assert p.update(0.0, [GCS], 0.0, True).action is Action.RETURN
    p.takeover()  # the user changed the mode
    assert p.update(0.1, [GCS], 0.0, True) == p.update(0.2, [GCS], 0.0, True)  # nothing, twice
    assert p.update(0.3, [GCS], 0.0, True).action is None
    worse = Request("gcs", Action.LAND, "GCS connection lost", C)
    assert p.update(0.4, [worse], 0.0, True).action is Action.LAND
    d = p.update(0.5, [], 0.0, True)  # cleared: forgotten, told to the caller
    assert d.cleared == ("gcs",) and d.action is None
    assert p.update(0.6, [GCS], 0.0, True).action is None  # back, but the Land in force is more severe
    p.update(0.7, [], 0.0, True)
    p.takeover()
    assert p.update(0.8, [GCS], 0.0, True).action is Action.RETURN  # back after the user took over: it acts


def test_a_lesser_request_under_an_action_in_force_is_only_told():
    p = FailsafePolicy()
    p.update(0.0, [POSITION], 0.0, True)
    d = p.update(0.1, [POSITION, GCS], 0.0, True)
    assert d.action is None and d.texts == ((C, "Failsafe: GCS connection lost"),)


def test_hold_first_then_the_action_and_takeover_or_clearing_drops_it():
    p = FailsafePolicy()
    d = p.update(1.0, [GCS], 5.0, True)
    assert d.action is Action.HOLD and p.delayed is Action.RETURN
    assert d.texts == ((C, "Failsafe: GCS connection lost: returning in 5 s"),)
    assert p.update(5.9, [GCS], 5.0, True).action is None
    d = p.update(6.0, [GCS], 5.0, True)
    assert d.action is Action.RETURN and d.texts == ((C, "Failsafe: GCS connection lost: returning"),)
    p = FailsafePolicy()
    p.update(1.0, [GCS], 5.0, True)
    p.takeover()
    assert p.delayed is None and p.update(6.0, [GCS], 5.0, True).action is None
    p = FailsafePolicy()
    p.update(1.0, [GCS], 5.0, True)
    assert p.update(2.0, [], 5.0, True).cleared == ("gcs",) and p.delayed is None
    assert p.update(6.0, [], 5.0, True).action is None  # stays in Hold


@pytest.mark.parametrize("request_, can_hold", [(GCS, False), (POSITION, True),
                                                (Request("gcs", Action.TERMINATE, "x", C, hold_first=True), True)])
def test_no_hold_first_when_hold_cannot_fly_for_position_loss_or_termination(request_, can_hold):
    assert FailsafePolicy().update(0.0, [request_], 5.0, can_hold).action is request_.action


def test_already_returning_or_landing_is_not_restarted():
    assert FailsafePolicy().update(0.0, [GCS], 0.0, True, flying=Action.RETURN).action is None
    assert FailsafePolicy().update(0.0, [GCS], 0.0, True, flying=Action.LAND).action is None
    assert FailsafePolicy().update(0.0, [POSITION], 0.0, True, flying=Action.LAND).action is Action.DESCEND


def test_lockdown_and_termination_outlast_a_takeover_and_reset_forgets_all():
    p = FailsafePolicy()
    p.update(0.0, [Request("gcs", Action.TERMINATE, "x", C)], 0.0, True)
    p.takeover()
    assert p.active is Action.TERMINATE
    p.reset()
    assert p.active is Action.NONE and p.update(1.0, [GCS], 0.0, True).action is Action.RETURN


def test_a_text_too_long_for_one_statustext_is_said_in_two():
    assert failsafe_texts("GCS connection lost", "returning") == ["Failsafe: GCS connection lost: returning"]
    assert failsafe_texts("geofence: 52.3 m from home, max 50 m", "returning") == [
        "Failsafe: geofence: 52.3 m from home, max 50 m", "Failsafe: returning"]


def test_the_parameters_actions_are_px4s():
    assert [datalink_action(v) for v in range(7)] == [Action.WARN, Action.HOLD, Action.RETURN, Action.LAND,
                                                     Action.WARN, Action.TERMINATE, Action.LOCKDOWN]
    assert [battery_action(2, w) for w in range(4)] == [Action.NONE, Action.WARN, Action.LAND, Action.LAND]
    assert [battery_action(3, w) for w in range(4)] == [Action.NONE, Action.WARN, Action.RETURN, Action.LAND]
    assert [battery_action(0, w) for w in range(4)] == [Action.NONE, Action.WARN, Action.WARN, Action.WARN]
    assert [geofence_action(v) for v in range(6)] == [Action.NONE, Action.WARN, Action.HOLD, Action.RETURN,
                                                     Action.TERMINATE, Action.LAND]


def test_the_flags_are_integers_in_field_order():
    f = FailsafeFlags(gcs_connection_lost=True, battery_warning=2)
    assert f.values()[:3] == [1, 0, 2] and len(f.values()) == len(FailsafeFlags().values())
