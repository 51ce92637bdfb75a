"""Failsafes are the commander's mode switches: offboard setpoints older than COM_OF_LOSS_T
switch Offboard to Hold with a warning."""
import dataclasses

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mavlink

from autopilot.commander.modes import Mode
from tests.autopilot.navigator.loop import CMD, NAV, OK, REST, Loop

M = mavlink


def offboard_flight(loss_s: float) -> tuple[Loop, float]:
    """Airborne, 3 s in Offboard at 20 Hz, then the setpoints stop; returns the loop and the time
    of the last setpoint."""
    loop = Loop(dataclasses.replace(NAV, takeoff_alt_m=1.5), dataclasses.replace(CMD, offboard_loss_s=loss_s))
    c, offboard = loop.commander, loop.navigator.offboard
    loop.run(0.1)
    assert c.arm(loop.t) == OK and c.takeoff(loop.t) == OK
    assert loop.run(20.0, lambda lp: c.mode is Mode.HOLD)
    sp = np.array([0.5, 0.0, -(REST + 1.5)])
    offboard.set_setpoint(loop.t, pos_ned=sp)
    assert c.set_mode(loop.t, Mode.OFFBOARD) == OK
    for _ in range(3 * 20):
        offboard.set_setpoint(loop.t, pos_ned=sp)
        loop.run(0.05)
    return loop, offboard.setpoint.t


@pytest.mark.parametrize("loss_s", [1.0, 2.5])
def test_offboard_loss_switches_to_hold_after_com_of_loss_t(loss_s):
    loop, t_last = offboard_flight(loss_s)
    c = loop.commander
    n_warnings = len(loop.kinds("statustext"))
    assert c.mode is Mode.OFFBOARD
    assert loop.run(5.0, lambda lp: c.mode is Mode.HOLD)
    assert loss_s < loop.t - t_last <= loss_s + 0.02  # sim time, not before
    assert loop.kinds("mode")[-1] is Mode.HOLD
    lost = (M.MAV_SEVERITY_WARNING, "Failsafe: offboard setpoints lost: holding")
    assert loop.kinds("statustext")[n_warnings:] == [lost]
    p = loop.pos.copy()
    loop.run(3.0)
    assert np.linalg.norm(loop.pos - p) < 0.05 and c.armed  # holds there


def test_fresh_setpoints_keep_offboard():
    loop, _ = offboard_flight(1.0)
    c, offboard = loop.commander, loop.navigator.offboard
    for _ in range(3 * 20):  # 3 s more, at 20 Hz: never 1 s old
        offboard.set_setpoint(loop.t, pos_ned=np.array([0.5, 0.0, -(REST + 1.5)]))
        loop.run(0.05)
    assert c.mode is Mode.OFFBOARD and Mode.HOLD not in loop.kinds("mode")[2:]


def test_no_failsafe_while_disarmed():
    loop = Loop()
    c, offboard = loop.commander, loop.navigator.offboard
    loop.run(0.1)
    offboard.set_setpoint(loop.t, vel_ned=np.zeros(3))
    assert c.set_mode(loop.t, Mode.OFFBOARD) == OK and not c.armed
    loop.run(3.0)
    assert c.mode is Mode.OFFBOARD and loop.kinds("statustext") == []
