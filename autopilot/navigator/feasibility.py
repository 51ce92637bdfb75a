"""Mission feasibility at upload, as PX4's navigator checks it: a waypoint below home is refused
(docs/px4-reference.md#mission-feasibility). PX4's older checker rejected such a mission
("Mission rejected: Waypoint N below home"); here the upload itself is refused with MISSION_ACK
MAV_MISSION_INVALID_PARAM7 (z / param7, the altitude, is the bad value), so the stored mission
stays as it was.

The geofence (docs/failures.md#geofence): a mission with a waypoint outside it is refused, and
so is a fence upload that would leave home, the flying vehicle or the stored mission outside
(MAV_MISSION_INVALID: no single parameter is the bad one). PX4 marks such a mission invalid
("Geofence violation for waypoint N") and drops a fence zone without home in it."""
from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np
from numpy.typing import ArrayLike
from pymavlink.dialects.v20 import common as mavlink

from autopilot.navigator.geofence import Geofence
from autopilot.navigator.mission_item import AMSL_FRAMES, RELATIVE_FRAMES, MissionItemInt
from coax_model import frames
from coax_model.frames import Home

M = mavlink
# the items whose altitude is flown (NAV_LAND descends to the ground, a NAV_TAKEOFF below home
# + 1 m climbs to MIS_TAKEOFF_ALT)
ALTITUDE_COMMANDS = (M.MAV_CMD_NAV_WAYPOINT, M.MAV_CMD_NAV_LOITER_TIME)
Waypoint = tuple[int, np.ndarray]  # (item number from 1, NED position m about the origin; NaN: not checked)


def altitude_amsl(item: MissionItemInt, home: Home) -> float | None:
    """An item's altitude (m AMSL; a relative frame's is above home's), None in a frame without one."""
    if item.frame in RELATIVE_FRAMES:
        return home.alt_m + item.z
    return item.z if item.frame in AMSL_FRAMES else None


def below_home(items: Sequence[MissionItemInt], home: Home) -> tuple[int, str] | None:
    """(MAV_MISSION_INVALID_PARAM7, the reason) for the first item flown below home's altitude
    (relative altitude < 0, or AMSL below home's), numbered from 1 as PX4 does; None if none is."""
    for i, item in enumerate(items):
        alt = altitude_amsl(item, home)
        if item.command in ALTITUDE_COMMANDS and alt is not None and alt < home.alt_m:
            return M.MAV_MISSION_INVALID_PARAM7, f"Mission rejected: waypoint {i + 1} below home"
    return None


def waypoints(items: Sequence[MissionItemInt], home: Home, origin: Home,
              takeoff_z: Callable[[float], float]) -> list[Waypoint]:
    """The points a mission flies to, as ``MissionMode`` flies its items: a waypoint's or loiter's
    position (lat/lon 0/0: where the vehicle is, NaN north/east), a land's ground point (NaN
    down), a takeoff's height (it climbs in place: NaN north/east; ``takeoff_z(alt_amsl_m)``: the
    height it climbs to, m up about the origin). Other items, and frames without a global
    position, have none."""
    out: list[Waypoint] = []
    for i, item in enumerate(items):
        alt = altitude_amsl(item, home)
        if alt is None or item.command not in (*ALTITUDE_COMMANDS, M.MAV_CMD_NAV_LAND, M.MAV_CMD_NAV_TAKEOFF):
            continue
        if item.command == M.MAV_CMD_NAV_TAKEOFF:
            p = np.array([math.nan, math.nan, -takeoff_z(alt)])
        else:
            here = item.x == 0 and item.y == 0
            p = frames.geodetic_to_ned(home.lat_deg if here else item.lat_deg,
                                       home.lon_deg if here else item.lon_deg, alt, origin).astype(float)
            if here:
                p[:2] = math.nan
            if item.command == M.MAV_CMD_NAV_LAND:
                p[2] = math.nan
        out.append((i + 1, p))
    return out


def outside_fence(waypoints: Sequence[Waypoint], fence: Geofence, home_ned_m: ArrayLike,
                  refused: str = "Mission rejected") -> tuple[int, str] | None:
    """(MAV_MISSION_INVALID, "<refused>: waypoint N outside geofence") for the first waypoint
    outside ``fence`` (``Geofence.leaves``), None if none is."""
    points = np.array([p for _, p in waypoints], dtype=float).reshape(-1, 3)
    hit = fence.leaves(points, home_ned_m)
    if hit is None:
        return None
    return M.MAV_MISSION_INVALID, f"{refused}: waypoint {waypoints[hit[0]][0]} outside geofence"


def fence_refused(fence: Geofence, home_ned_m: ArrayLike, vehicle_ned_m: ArrayLike | None,
                  mission: Sequence[Waypoint]) -> tuple[int, str] | None:
    """(MAV_MISSION_INVALID, why) for a fence upload (``fence``: its zones, with the current
    parameters) that leaves home or the vehicle (its position m, None: not checked) outside its
    zones, or a waypoint of the stored mission outside the fence; None to accept it."""
    if fence.zone_breach(np.asarray(home_ned_m, dtype=float)[:2]) is not None:
        return M.MAV_MISSION_INVALID, "Fence rejected: home outside geofence"
    if vehicle_ned_m is not None and fence.zone_breach(np.asarray(vehicle_ned_m, dtype=float)[:2]) is not None:
        return M.MAV_MISSION_INVALID, "Fence rejected: vehicle outside geofence"
    return outside_fence(mission, fence, home_ned_m, "Fence rejected")
