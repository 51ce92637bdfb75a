"""Offboard mode: position and velocity setpoints in NED about the origin, through the tracker.
(Losing them is the commander's failsafe: tests/autopilot/commander/test_failsafe.py.)"""
import math

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mavlink

from autopilot.commander.modes import Mode
from tests.autopilot.navigator.loop import OK, REST, airborne

M = mavlink


def test_offboard_position_setpoints():
    loop = airborne(1.5)
    c, offboard = loop.commander, loop.navigator.offboard
    sp = np.array([1.0, -1.0, -(REST + 2.0)])  # NED: 1 m north, 1 m west, 2 m up
    rejected = (M.MAV_RESULT_TEMPORARILY_REJECTED, "Offboard denied: no recent setpoint")
    assert c.set_mode(loop.t, Mode.OFFBOARD) == rejected
    offboard.set_setpoint(loop.t, pos_ned=sp, yaw_rad=math.pi / 2)  # face east
    assert c.set_mode(loop.t, Mode.OFFBOARD) == OK and c.mode is Mode.OFFBOARD
    for _ in range(10 * 20):  # 10 s at 20 Hz
        offboard.set_setpoint(loop.t, pos_ned=sp, yaw_rad=math.pi / 2)
        loop.run(0.05)
    target = np.array([-1.0, 1.0, REST + 2.0])
    assert np.linalg.norm(loop.pos - target) < 0.02
    assert loop.core.plant.q[5] == pytest.approx(0.0, abs=0.02)
    assert loop.tracking_error().max() < 0.05


def test_offboard_velocity_setpoints():
    loop = airborne(1.5)
    c, offboard = loop.commander, loop.navigator.offboard
    offboard.set_setpoint(loop.t, vel_ned=np.array([0.0, 0.5, 0.0]))  # 0.5 m/s east
    assert c.set_mode(loop.t, Mode.OFFBOARD) == OK
    for _ in range(8 * 20):
        offboard.set_setpoint(loop.t, vel_ned=np.array([0.0, 0.5, 0.0]))
        loop.run(0.05)
    assert loop.core.plant.qd[:3] == pytest.approx([0.5, 0.0, 0.0], abs=0.01)


def test_setpoint_age_is_what_the_mode_reports():
    loop = airborne(1.5)
    offboard = loop.navigator.offboard
    assert offboard.setpoint_age(loop.t) == math.inf
    offboard.set_setpoint(loop.t, vel_ned=np.zeros(3))
    assert offboard.setpoint_age(loop.t + 0.7) == pytest.approx(0.7)
