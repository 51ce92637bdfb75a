"""Mission feasibility at upload, as PX4's navigator checks it: a waypoint below home is refused
(docs/px4-reference.md#mission-feasibility). PX4's older checker rejected such a mission
("Mission rejected: Waypoint N below home"); here the upload itself is refused with MISSION_ACK
MAV_MISSION_INVALID_PARAM7 (z / param7, the altitude, is the bad value), so the stored mission
stays as it was."""
from __future__ import annotations

from collections.abc import Sequence

from pymavlink.dialects.v20 import common as mavlink

from autopilot.navigator.mission_item import AMSL_FRAMES, RELATIVE_FRAMES, MissionItemInt
from coax_model.frames import Home

M = mavlink
# the items whose altitude is flown (NAV_LAND descends to the ground, a NAV_TAKEOFF below home
# + 1 m climbs to MIS_TAKEOFF_ALT)
ALTITUDE_COMMANDS = (M.MAV_CMD_NAV_WAYPOINT, M.MAV_CMD_NAV_LOITER_TIME)


def below_home(items: Sequence[MissionItemInt], home: Home) -> tuple[int, str] | None:
    """(MAV_MISSION_INVALID_PARAM7, the reason) for the first item flown below home's altitude
    (relative altitude < 0, or AMSL below home's), numbered from 1 as PX4 does; None if none is."""
    for i, item in enumerate(items):
        if item.command not in ALTITUDE_COMMANDS:
            continue
        if item.frame in RELATIVE_FRAMES:
            below = item.z < 0.0
        elif item.frame in AMSL_FRAMES:
            below = item.z < home.alt_m
        else:
            continue
        if below:
            return M.MAV_MISSION_INVALID_PARAM7, f"Mission rejected: waypoint {i + 1} below home"
    return None
