"""The arming state machine: phases and the auto-disarms, in sim time."""
import pytest

from autopilot.commander.arming import ArmStateMachine, Phase
from autopilot.commander.config import CommanderConfig


def test_phases_follow_arm_takeoff_land_disarm():
    a = ArmStateMachine()
    assert a.arm(0.0, on_ground=False) == (False, "not on the ground") and a.phase is Phase.DISARMED
    assert not a.takeoff() and not a.land()
    assert a.arm(0.0, on_ground=True)[0] and a.phase is Phase.ARMED and a.armed
    assert not a.land()  # only a flying vehicle lands
    assert a.takeoff() and a.phase is Phase.FLYING and not a.takeoff()
    assert a.land() and a.phase is Phase.LANDING and not a.touched_down
    assert a.resume() and a.phase is Phase.FLYING  # a landing aborted before the touchdown
    assert a.land()
    a.update(5.0, landed=True)
    assert a.touched_down and not a.resume() and a.phase is Phase.LANDING
    a.disarm()
    assert a.phase is Phase.DISARMED and not a.touched_down


@pytest.mark.parametrize("delay", [0.5, 2.0])
def test_disarm_after_land_counts_from_the_touchdown(delay):
    a = ArmStateMachine(CommanderConfig(disarm_after_land_s=delay))
    a.arm(0.0, True), a.takeoff(), a.land()
    a.update(9.0, landed=False)
    a.update(10.0, landed=True)  # touchdown
    a.update(10.0 + delay - 1e-6, landed=False)  # the rotors spool down: stays touched down
    assert a.armed and a.touched_down
    a.update(10.0 + delay, landed=False)
    assert not a.armed


def test_never_disarm_after_land_with_minus_one():
    a = ArmStateMachine(CommanderConfig(disarm_after_land_s=-1.0))
    a.arm(0.0, True), a.takeoff(), a.land()
    for t in (1.0, 100.0, 1000.0):
        a.update(t, landed=True)
    assert a.touched_down


def test_preflight_disarm_and_a_config_replaced_at_run_time():
    a = ArmStateMachine()  # COM_DISARM_PRFLT 10 s
    a.arm(1.0, True)
    a.update(10.9, landed=True)
    assert a.armed
    a.config = CommanderConfig(disarm_preflight_s=0.0)  # <= 0: never
    a.update(30.0, landed=True)
    assert a.armed
    a.config = CommanderConfig(disarm_preflight_s=4.0)
    a.update(4.9, landed=True)
    assert a.armed
    a.update(5.0, landed=True)
    assert not a.armed


def test_a_takeoff_stops_the_preflight_timer():
    a = ArmStateMachine(CommanderConfig(disarm_preflight_s=1.0))
    a.arm(0.0, True)
    a.takeoff()
    a.update(5.0, landed=True)
    assert a.phase is Phase.FLYING


def test_flying_in_any_mode_touches_down_after_landed_trigger_s_with_low_thrust():
    """PX4's land detector: airborne first, then landed with low thrust for LNDMC_TRIG_TIME (1 s);
    COM_DISARM_LAND counts from there, whatever the mode (not only in a landing)."""
    a = ArmStateMachine(CommanderConfig(disarm_after_land_s=2.0))
    a.arm(0.0, True), a.takeoff()
    a.update(1.0, landed=True, low_thrust=True)
    a.update(3.0, landed=True, low_thrust=True)  # still on the ground at the takeoff: not airborne yet
    assert a.phase is Phase.FLYING
    a.update(4.0, landed=False)  # airborne
    a.update(5.0, landed=True, low_thrust=False)  # down at the ground, thrust up: a hover there
    a.update(6.5, landed=True, low_thrust=False)
    a.update(7.0, landed=True, low_thrust=True)  # ground contact, low thrust
    a.update(7.5, landed=False)  # bounced: the trigger starts again
    a.update(8.0, landed=True, low_thrust=True)
    a.update(8.99, landed=True, low_thrust=True)
    assert a.phase is Phase.FLYING and a.armed
    a.update(9.0, landed=True, low_thrust=True)  # 1 s
    assert a.touched_down and a.armed
    a.update(10.99, landed=False)
    assert a.armed
    a.update(11.0, landed=False)
    assert not a.armed
