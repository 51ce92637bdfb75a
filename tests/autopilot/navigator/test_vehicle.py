"""The PX4-style vehicle flown in process on the true state: commands, modes, missions,
offboard, and every denial with its MAV_RESULT and reason."""
import math

import numpy as np
import pytest

from autopilot.navigator.mission_item import MissionItem
from autopilot.commander.modes import Mode
from autopilot.commander.vehicle import (ACCEPTED, ACTIVE, COMPLETE, DENIED, NO_MISSION, NOT_STARTED, PAUSED,
                               TEMPORARILY_REJECTED)
from tests.autopilot.navigator.loop import AF, Loop

REST = AF.rest_height
NAV_WAYPOINT, NAV_LOITER_TIME, NAV_RTL, NAV_LAND, NAV_TAKEOFF, NAV_DELAY = 16, 19, 20, 21, 22, 93
DO_JUMP, DO_CHANGE_SPEED = 177, 178


def airborne(alt: float = 2.0) -> Loop:
    """A vehicle hovering alt m above home after a NaN takeoff."""
    loop = Loop(MIS_TAKEOFF_ALT=alt)
    v = loop.vehicle
    loop.run(0.1)
    assert v.arm(loop.t) == (ACCEPTED, "") and v.takeoff(loop.t) == (ACCEPTED, "")
    assert loop.run(20.0, lambda lp: v.mode is Mode.HOLD)
    return loop


def item(loop: Loop, seq: int, command: int, pos_w=None, frame: int = 3, **params) -> MissionItem:
    """A mission item; pos_w (m, W) becomes lat/lon degE7 and an altitude above home."""
    x = y = 0
    z = params.pop("z", 0.0)
    if pos_w is not None:
        lat, lon, _ = loop.geodetic(pos_w)
        x, y, z = round(lat * 1e7), round(lon * 1e7), pos_w[2] - REST
    return MissionItem(seq, frame, command, x=x, y=y, z=z, **params)


def wait_disarmed(loop: Loop, seconds: float) -> bool:
    return loop.run(seconds, lambda lp: not lp.vehicle.armed)


def test_takeoff_reaches_the_takeoff_altitude_then_holds():
    loop = airborne(2.0)
    v = loop.vehicle
    assert loop.pos[2] - REST == pytest.approx(2.0, abs=0.1)
    assert loop.kinds("mode") == [Mode.TAKEOFF, Mode.HOLD] and loop.kinds("armed") == [True]
    loop.run(3.0)
    assert v.mode is Mode.HOLD and v.landed_state == 2
    assert loop.pos[2] - REST == pytest.approx(2.0, abs=0.01)
    assert loop.tracking_error().max() < 0.02


def test_land_ends_on_the_ground_and_disarms_after_com_disarm_land():
    loop = airborne(1.5)
    v = loop.vehicle
    assert v.land(loop.t) == (ACCEPTED, "") and v.mode is Mode.LAND
    assert loop.run(15.0, lambda lp: v.landed_state == 1)
    t_down = loop.t
    assert wait_disarmed(loop, 5.0)
    assert loop.t - t_down == pytest.approx(2.0, abs=0.1)  # COM_DISARM_LAND
    assert abs(loop.pos[2] - REST) < 0.01 and np.linalg.norm(loop.pos[:2]) < 0.05
    assert v.landed_state == 1 and loop.kinds("armed") == [True, False]
    assert any("disarmed" in text for _, text in loop.kinds("statustext"))


def test_four_waypoint_mission_with_a_speed_change_and_a_hold():
    loop = Loop()
    v = loop.vehicle
    h = REST + 2.0
    wps = [np.array(p) for p in ([4.0, 0.0, h], [4.0, 2.0, h + 0.5], [0.0, 2.0, h], [0.0, 0.0, h])]
    items = [item(loop, 0, NAV_WAYPOINT, wps[0], param2=0.2, current=1),
             item(loop, 1, DO_CHANGE_SPEED, frame=2, param2=0.5, z=math.nan),
             item(loop, 2, NAV_WAYPOINT, wps[1], param1=2.0, param2=0.2),
             item(loop, 3, NAV_WAYPOINT, wps[2], param2=0.2),
             item(loop, 4, NAV_WAYPOINT, wps[3], param2=0.2)]
    v.set_mission(items)
    assert v.mission_state == NOT_STARTED
    loop.run(0.1)
    assert v.mission_start(loop.t) == (ACCEPTED, "") and v.armed and v.mode is Mode.MISSION
    assert v.mission_state == ACTIVE and v.landed_state == 3  # the implicit takeoff
    reached_at = {}

    def note(lp):
        for t, kind, seq in lp.events:
            if kind == "reached" and seq not in reached_at:
                reached_at[seq] = (t, lp.pos)
        return v.mission_state == COMPLETE
    assert loop.run(60.0, note)
    assert list(reached_at) == [0, 2, 3, 4] == loop.kinds("reached")
    for seq, wp in zip((0, 2, 3, 4), wps):
        assert np.linalg.norm(reached_at[seq][1] - wp) <= 0.2
    ts, truth = np.array(loop.ts), np.array(loop.truth)
    # the hold: 2 s at waypoint 2 before leaving for waypoint 3
    t2 = reached_at[2][0]
    at_wp1 = (ts > t2 - 2.0) & (ts <= t2)
    assert np.linalg.norm(truth[at_wp1] - wps[1], axis=1).max() < 0.02
    # after the speed change the legs fly at <= 0.5 m/s; before it at up to 1 m/s
    speed = np.linalg.norm(np.diff(truth[:, :2], axis=0), axis=1) / loop.core.period
    t0 = reached_at[0][0]
    assert speed[ts[1:] < t0].max() > 0.85 and speed[ts[1:] > t0].max() < 0.55
    loop.run(2.0)
    assert v.mode is Mode.MISSION and v.mission_state == COMPLETE and v.landed_state == 2
    assert np.linalg.norm(loop.pos - wps[3]) < 0.02  # loitering at the last item
    assert 2 in loop.kinds("current") and loop.kinds("current")[-1] == 4
    assert loop.tracking_error().max() < 0.05


def test_do_jump_repeats_and_nav_rtl_returns():
    loop = airborne(1.5)
    v = loop.vehicle
    h = REST + 1.5
    items = [item(loop, 0, NAV_WAYPOINT, [1.0, 0.0, h]),
             item(loop, 1, NAV_WAYPOINT, [1.0, 1.0, h]),
             item(loop, 2, DO_JUMP, frame=2, param1=0, param2=2),
             item(loop, 3, NAV_RTL, frame=2)]
    v.set_mission(items)
    assert v.set_mode(loop.t, Mode.MISSION) == (ACCEPTED, "")
    assert loop.run(80.0, lambda lp: v.mode is Mode.RETURN)
    assert loop.kinds("reached") == [0, 1, 0, 1, 0, 1, 3]
    assert wait_disarmed(loop, 40.0)
    assert np.linalg.norm(loop.pos[:2]) < 0.3


def test_rtl_climbs_flies_home_and_disarms():
    loop = airborne(1.0)
    v = loop.vehicle
    assert v.reposition(loop.t, *loop.geodetic([3.0, -2.0, 0.0])[:2], math.nan) == (ACCEPTED, "")
    assert loop.run(20.0, lambda lp: np.linalg.norm(lp.pos[:2] - [3.0, -2.0]) < 0.05)
    assert v.mode is Mode.HOLD
    assert v.rtl(loop.t) == (ACCEPTED, "") and v.mode is Mode.RETURN
    assert wait_disarmed(loop, 40.0)
    assert max(p[2] for p in loop.truth) - REST == pytest.approx(3.0, abs=0.05)  # RTL_RETURN_ALT
    assert np.linalg.norm(loop.pos[:2]) < 0.3 and abs(loop.pos[2] - REST) < 0.01


def test_reposition_flies_there_in_hold_and_turns():
    loop = airborne(1.5)
    v = loop.vehicle
    target = np.array([-2.0, 1.5, REST + 2.5])
    lat, lon, alt = loop.geodetic(target)
    assert v.reposition(loop.t, lat, lon, alt, yaw_rad=0.0) == (ACCEPTED, "")  # face north
    assert v.mode is Mode.HOLD
    loop.run(15.0)
    assert np.linalg.norm(loop.pos - target) < 0.02
    assert loop.core.plant.q[5] == pytest.approx(math.pi / 2, abs=0.02)  # north = +y in W
    assert loop.tracking_error().max() < 0.05


def test_orbit_flies_a_circle_reported_as_position():
    loop = airborne(1.5)
    v = loop.vehicle
    lat, lon, _ = loop.geodetic([0.0, 0.0, 0.0])
    assert v.orbit(loop.t, 1.0, 0.5, lat, lon, math.nan) == (ACCEPTED, "")
    assert v.mode is Mode.POSITION
    t0 = loop.t
    loop.run(30.0)
    ts, truth = np.array(loop.ts), np.array(loop.truth)
    on = ts > t0 + 8.0
    r = np.linalg.norm(truth[on, :2], axis=1)
    assert np.abs(r - 1.0).max() < 0.02
    ang = np.unwrap(np.arctan2(truth[on, 1], truth[on, 0]))
    assert ang[-1] < ang[0] - 2.0  # clockwise (radius > 0), about half a turn per 6.3 s
    assert v.set_mode(loop.t, Mode.HOLD) == (ACCEPTED, "")
    loop.run(5.0)
    assert np.linalg.norm(np.diff(np.array(loop.truth[-10:]), axis=0), axis=1).max() < 1e-4


def test_offboard_position_setpoints_and_loss_to_hold():
    loop = airborne(1.5)
    v = loop.vehicle
    sp = np.array([1.0, -1.0, -(REST + 2.0)])  # NED: 1 m north, 1 m west, 2 m up
    assert v.set_mode(loop.t, Mode.OFFBOARD) == (TEMPORARILY_REJECTED, "Offboard denied: no recent setpoint")
    v.offboard_setpoint(loop.t, pos_ned=sp, yaw_rad=math.pi / 2)  # face east
    assert v.set_mode(loop.t, Mode.OFFBOARD) == (ACCEPTED, "") and v.mode is Mode.OFFBOARD
    for _ in range(10 * 20):  # 10 s at 20 Hz
        v.offboard_setpoint(loop.t, pos_ned=sp, yaw_rad=math.pi / 2)
        loop.run(0.05)
    target = np.array([-1.0, 1.0, REST + 2.0])
    assert np.linalg.norm(loop.pos - target) < 0.02
    assert loop.core.plant.q[5] == pytest.approx(0.0, abs=0.02)
    t_last = loop.t
    assert loop.run(3.0, lambda lp: v.mode is Mode.HOLD)
    assert loop.t - t_last == pytest.approx(1.0, abs=0.05)  # COM_OF_LOSS_T
    assert any("Hold" in text for _, text in loop.kinds("statustext"))
    loop.run(3.0)
    assert np.linalg.norm(loop.pos - target) < 0.02
    assert loop.tracking_error().max() < 0.05


def test_offboard_velocity_setpoints():
    loop = airborne(1.5)
    v = loop.vehicle
    v.offboard_setpoint(loop.t, vel_ned=np.array([0.0, 0.5, 0.0]))  # 0.5 m/s east
    assert v.set_mode(loop.t, Mode.OFFBOARD) == (ACCEPTED, "")
    for _ in range(8 * 20):
        v.offboard_setpoint(loop.t, vel_ned=np.array([0.0, 0.5, 0.0]))
        loop.run(0.05)
    assert loop.core.plant.qd[:3] == pytest.approx([0.5, 0.0, 0.0], abs=0.01)


def test_denials_return_the_px4_codes_and_a_reason():
    loop = Loop()
    v = loop.vehicle
    loop.run(0.1)
    assert v.mission_start(loop.t) == (DENIED, "Mission start denied: no mission")
    assert v.set_mode(loop.t, Mode.MISSION) == (DENIED, "Mission denied: no mission")
    assert v.mission_state == NO_MISSION
    code, why = v.reposition(loop.t, 47.0, 8.0, 500.0)
    assert code == TEMPORARILY_REJECTED and why
    assert v.disarm(loop.t) == (ACCEPTED, "")  # already disarmed: idempotent
    assert v.arm(loop.t) == (ACCEPTED, "") and v.arm(loop.t) == (ACCEPTED, "")
    loop.run(0.01)
    assert loop.kinds("armed") == [True]
    v.disarm(loop.t)
    loop = airborne(1.0)
    v = loop.vehicle
    assert v.disarm(loop.t) == (DENIED, "Disarming denied: not landed") and v.armed
    code, why = v.orbit(loop.t, 0.0, 1.0, math.nan, math.nan, math.nan)
    assert code == DENIED and "radius" in why
    assert v.arm(loop.t) == (ACCEPTED, "")  # armed in the air: idempotent
    assert v.disarm(loop.t, force=True) == (ACCEPTED, "") and not v.armed
    loop.run(0.2)
    code, why = v.arm(loop.t)  # falling, in the air
    assert code == DENIED and "ground" in why and not v.armed


def test_arming_needs_the_estimator_ready():
    from autopilot.flight.stack import FlightStack
    from autopilot.commander.vehicle import Vehicle
    from tests.autopilot.navigator.loop import PARAMS
    stack = FlightStack(AF, estimator="ekf")
    v = Vehicle(stack, PARAMS)
    code, why = v.arm(0.0)
    assert code == TEMPORARILY_REJECTED and "estimator" in why and not v.armed


def test_preflight_auto_disarm_after_com_disarm_prflt():
    loop = Loop(COM_DISARM_PRFLT=3.0)
    v = loop.vehicle
    loop.run(0.1)
    t_arm = loop.t
    assert v.arm(t_arm) == (ACCEPTED, "") and v.landed_state == 1
    assert wait_disarmed(loop, 5.0)
    assert loop.t - t_arm == pytest.approx(3.0, abs=0.01)
    assert loop.kinds("armed") == [True, False] and loop.kinds("statustext")
    assert abs(loop.pos[2] - REST) < 0.005  # never left the ground


def test_mission_pause_resume_and_nav_takeoff_land():
    loop = Loop()
    v = loop.vehicle
    items = [item(loop, 0, NAV_TAKEOFF, z=1.5),
             item(loop, 1, NAV_WAYPOINT, [2.0, 0.0, REST + 1.5]),
             item(loop, 2, NAV_LAND)]
    v.set_mission(items)
    loop.run(0.1)
    assert v.set_mode(loop.t, Mode.MISSION) == (ACCEPTED, "")  # waits for arming
    assert v.arm(loop.t) == (ACCEPTED, "") and v.mission_state == ACTIVE
    assert loop.run(20.0, lambda lp: 0 in lp.kinds("reached"))
    assert np.linalg.norm(loop.pos[:2]) < 0.01  # NAV_TAKEOFF climbs in place
    loop.run(1.0)
    assert v.set_mode(loop.t, Mode.HOLD) == (ACCEPTED, "") and v.mission_state == PAUSED
    loop.run(4.0)
    x_paused = loop.pos[0]
    loop.run(2.0)
    assert 0.0 < x_paused < 2.0 and abs(loop.pos[0] - x_paused) < 0.01
    assert v.set_mode(loop.t, Mode.MISSION) == (ACCEPTED, "") and v.mission_state == ACTIVE
    assert wait_disarmed(loop, 40.0)
    assert loop.kinds("reached") == [0, 1, 2] and v.mission_state == COMPLETE
    assert np.linalg.norm(loop.pos[:2] - [2.0, 0.0]) < 0.02 and abs(loop.pos[2] - REST) < 0.01
    assert loop.tracking_error().max() < 0.05
