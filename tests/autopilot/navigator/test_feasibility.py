"""The feasibility check of a mission upload: a waypoint or loiter below home is refused with
MAV_MISSION_INVALID_PARAM7 and the item's number (from 1, as PX4); what does not fly its
altitude (land, a takeoff that climbs to MIS_TAKEOFF_ALT) and other lists pass."""
from pymavlink.dialects.v20 import common as mavlink

from autopilot.navigator.feasibility import below_home
from autopilot.navigator.mission_item import FENCE, MissionItemInt
from coax_model.frames import Home
from tests.autopilot.navigator.loop import Loop

M = mavlink
HOME = Home(47.4, 8.5, 500.0)
REL, AMSL = M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, M.MAV_FRAME_GLOBAL_INT
WP, LOITER = M.MAV_CMD_NAV_WAYPOINT, M.MAV_CMD_NAV_LOITER_TIME


def item(seq, command, frame, z):
    return MissionItemInt(seq, frame, command, z=z)


def test_below_home_relative_or_amsl():
    assert below_home([item(0, WP, REL, 2.0), item(1, WP, REL, -100.0)], HOME) == (
        M.MAV_MISSION_INVALID_PARAM7, "Mission rejected: waypoint 2 below home")
    assert below_home([item(0, LOITER, AMSL, 499.9)], HOME) == (
        M.MAV_MISSION_INVALID_PARAM7, "Mission rejected: waypoint 1 below home")
    assert below_home([item(0, WP, REL, 0.0), item(1, WP, AMSL, 500.0)], HOME) is None  # at home: fine


def test_items_that_do_not_fly_their_altitude_pass():
    items = [item(0, M.MAV_CMD_NAV_TAKEOFF, REL, -5.0), item(1, M.MAV_CMD_NAV_LAND, AMSL, 0.0),
             item(2, M.MAV_CMD_DO_CHANGE_SPEED, M.MAV_FRAME_MISSION, -1.0)]
    assert below_home(items, HOME) is None


def test_the_navigator_checks_missions_only():
    nav = Loop().navigator
    bad = [item(0, WP, REL, -1.0)]
    assert nav.check_upload(M.MAV_MISSION_TYPE_MISSION, bad)[0] == M.MAV_MISSION_INVALID_PARAM7
    assert nav.check_upload(FENCE, bad) is None
