"""Mission mode and the navigator's mission: waypoints, DO_CHANGE_SPEED, holds, DO_JUMP,
NAV_RETURN_TO_LAUNCH (handed over to Return), NAV_TAKEOFF / NAV_LAND, pause and resume."""
import math

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

from autopilot.commander.modes import Mode
from tests.autopilot.navigator.loop import OK, REST, Loop, airborne

M = mavlink
MISSION_FRAME = M.MAV_FRAME_MISSION


def test_four_waypoint_mission_with_a_speed_change_and_a_hold():
    loop = Loop()
    c, nav = loop.commander, loop.navigator
    h = REST + 2.0
    wps = [np.array(p) for p in ([4.0, 0.0, h], [4.0, 2.0, h + 0.5], [0.0, 2.0, h], [0.0, 0.0, h])]
    items = [loop.item(0, M.MAV_CMD_NAV_WAYPOINT, wps[0], param2=0.2, current=1),
             loop.item(1, M.MAV_CMD_DO_CHANGE_SPEED, frame=MISSION_FRAME, param2=0.5, z=math.nan),
             loop.item(2, M.MAV_CMD_NAV_WAYPOINT, wps[1], param1=2.0, param2=0.2),
             loop.item(3, M.MAV_CMD_NAV_WAYPOINT, wps[2], param2=0.2),
             loop.item(4, M.MAV_CMD_NAV_WAYPOINT, wps[3], param2=0.2)]
    c.set_mission(items)
    assert nav.mission_state == M.MISSION_STATE_NOT_STARTED
    loop.run(0.1)
    assert c.mission_start(loop.t) == OK and c.armed and c.mode is Mode.MISSION
    assert nav.mission_state == M.MISSION_STATE_ACTIVE
    assert c.landed_state == M.MAV_LANDED_STATE_TAKEOFF  # the implicit takeoff
    reached_at = {}

    def note(lp):
        for t, kind, seq in lp.events:
            if kind == "reached" and seq not in reached_at:
                reached_at[seq] = (t, lp.pos)
        return nav.mission_state == M.MISSION_STATE_COMPLETE
    assert loop.run(60.0, note)
    assert list(reached_at) == [0, 2, 3, 4] == loop.kinds("reached")
    for seq, wp in zip((0, 2, 3, 4), wps, strict=True):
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
    assert c.mode is Mode.MISSION and nav.mission_state == M.MISSION_STATE_COMPLETE
    assert c.landed_state == M.MAV_LANDED_STATE_IN_AIR
    assert np.linalg.norm(loop.pos - wps[3]) < 0.02  # loitering at the last item
    assert 2 in loop.kinds("current") and loop.kinds("current")[-1] == 4
    assert loop.tracking_error().max() < 0.05
    assert any(text == "Mission finished, loitering" for _, text in loop.kinds("statustext"))


def test_do_jump_repeats_and_nav_rtl_hands_over_to_return():
    loop = airborne(1.5)
    c, nav = loop.commander, loop.navigator
    h = REST + 1.5
    items = [loop.item(0, M.MAV_CMD_NAV_WAYPOINT, [1.0, 0.0, h]),
             loop.item(1, M.MAV_CMD_NAV_WAYPOINT, [1.0, 1.0, h]),
             loop.item(2, M.MAV_CMD_DO_JUMP, frame=MISSION_FRAME, param1=0, param2=2),
             loop.item(3, M.MAV_CMD_NAV_RETURN_TO_LAUNCH, frame=MISSION_FRAME)]
    c.set_mission(items)
    assert c.set_mode(loop.t, Mode.MISSION) == OK
    assert loop.run(80.0, lambda lp: c.mode is Mode.RETURN)
    assert loop.kinds("reached") == [0, 1, 0, 1, 0, 1, 3]
    assert loop.kinds("mode")[-2:] == [Mode.MISSION, Mode.RETURN]  # the commander's switch
    assert nav.mission_state == M.MISSION_STATE_COMPLETE
    assert loop.wait_disarmed(40.0)
    assert np.linalg.norm(loop.pos[:2]) < 0.3


def test_mission_pause_resume_and_nav_takeoff_land():
    loop = Loop()
    c, nav = loop.commander, loop.navigator
    items = [loop.item(0, M.MAV_CMD_NAV_TAKEOFF, z=1.5),
             loop.item(1, M.MAV_CMD_NAV_WAYPOINT, [2.0, 0.0, REST + 1.5]),
             loop.item(2, M.MAV_CMD_NAV_LAND)]
    c.set_mission(items)
    loop.run(0.1)
    assert c.set_mode(loop.t, Mode.MISSION) == OK  # waits for arming
    assert c.arm(loop.t) == OK and nav.mission_state == M.MISSION_STATE_ACTIVE
    assert loop.run(20.0, lambda lp: 0 in lp.kinds("reached"))
    assert np.linalg.norm(loop.pos[:2]) < 0.01  # NAV_TAKEOFF climbs in place
    loop.run(1.0)
    assert c.set_mode(loop.t, Mode.HOLD) == OK and nav.mission_state == M.MISSION_STATE_PAUSED
    loop.run(4.0)
    x_paused = loop.pos[0]
    loop.run(2.0)
    assert 0.0 < x_paused < 2.0 and abs(loop.pos[0] - x_paused) < 0.01
    assert c.set_mode(loop.t, Mode.MISSION) == OK and nav.mission_state == M.MISSION_STATE_ACTIVE
    assert loop.wait_disarmed(40.0)
    assert loop.kinds("reached") == [0, 1, 2] and nav.mission_state == M.MISSION_STATE_COMPLETE
    assert np.linalg.norm(loop.pos[:2] - [2.0, 0.0]) < 0.02 and abs(loop.pos[2] - REST) < 0.01
    assert loop.tracking_error().max() < 0.05


def test_set_current_and_an_upload_restart_a_running_mission():
    loop = airborne(1.5)
    c, nav = loop.commander, loop.navigator
    h = REST + 1.5
    far, near = [3.0, 0.0, h], [0.0, 1.0, h]
    c.set_mission([loop.item(0, M.MAV_CMD_NAV_WAYPOINT, far), loop.item(1, M.MAV_CMD_NAV_WAYPOINT, near)])
    assert c.set_mode(loop.t, Mode.MISSION) == OK
    loop.run(1.0)
    assert nav.set_current(1) and nav.mission_seq == 1
    assert not nav.set_current(2)  # out of range
    loop.run(0.01)
    assert loop.kinds("current") == [1]
    assert loop.run(15.0, lambda lp: 1 in lp.kinds("reached"))
    assert loop.kinds("reached") == [1] and np.linalg.norm(loop.pos - near) < 0.3  # item 0 skipped
    assert nav.mission_state == M.MISSION_STATE_COMPLETE
    c.set_mission([loop.item(0, M.MAV_CMD_NAV_WAYPOINT, far, current=1)])  # a new upload flies at once
    assert nav.mission_state == M.MISSION_STATE_ACTIVE and c.mode is Mode.MISSION
    assert loop.run(15.0, lambda lp: 0 in lp.kinds("reached"))
    c.set_mission([])  # cleared: Mission gives way to Hold
    assert c.mode is Mode.HOLD and nav.mission_state == M.MISSION_STATE_NO_MISSION


def test_unsupported_items_are_skipped_with_a_warning():
    loop = airborne(1.5)
    c = loop.commander
    c.set_mission([loop.item(0, M.MAV_CMD_DO_SET_SERVO, frame=MISSION_FRAME),
                   loop.item(1, M.MAV_CMD_NAV_WAYPOINT, [0.5, 0.0, REST + 1.5], frame=M.MAV_FRAME_LOCAL_NED),
                   loop.item(2, M.MAV_CMD_NAV_WAYPOINT, [0.5, 0.0, REST + 1.5])])
    assert c.set_mode(loop.t, Mode.MISSION) == OK
    assert loop.run(10.0, lambda lp: 2 in lp.kinds("reached"))
    warnings = [text for sev, text in loop.kinds("statustext") if sev == M.MAV_SEVERITY_WARNING]
    assert warnings == [f"Mission item 0: command {M.MAV_CMD_DO_SET_SERVO} not supported, skipped",
                        f"Mission item 1: frame {M.MAV_FRAME_LOCAL_NED} not supported, skipped"]
    assert loop.kinds("reached") == [2]


def test_change_speed_answers():
    nav = Loop().navigator
    assert nav.change_speed(math.nan) == OK and nav.cruise is None
    assert nav.change_speed(0.0) == (M.MAV_RESULT_DENIED, "Speed change denied: speed must be > 0")
    assert nav.change_speed(0.8) == OK and nav.cruise == 0.8
