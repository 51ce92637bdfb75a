"""The geofence, as PX4's navigator checks it (src/modules/navigator/geofence.cpp, docs/failures.md#geofence):
the maximum distance and height from home (GF_MAX_HOR_DIST, GF_MAX_VER_DIST; 0 = off) and
the uploaded fence items (MAV_CMD_NAV_FENCE_*: inclusion and exclusion circles and polygons).
A point is inside when it is inside every inclusion zone and outside every exclusion zone, as
PX4's ``isInsidePolygonOrCircle``; zones are horizontal (no altitude limits). With GF_PREDICT
the point where the vehicle would come to rest if it stopped now is checked too (``horizon_s``).

Positions are NED (m) about the navigator's origin (the frame of LOCAL_POSITION_NED), zones as
(north, east) m. What a breach does (GF_ACTION) is the commander's failsafe; this module only
says whether, and why.
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from enum import IntEnum

import numpy as np
from numpy.typing import ArrayLike
from pymavlink.dialects.v20 import common as mavlink

from autopilot.flight.setpoints import brake_time
from autopilot.flight.trajectories import FlatOutput
from autopilot.navigator.mission_block import ACCEL
from autopilot.navigator.mission_item import MissionItemInt
from autopilot.parameters import param
from coax_model import frames
from coax_model.frames import Home

M = mavlink
GEOFENCE = "Geofence"  # QGroundControl's group, as PX4's
POLYGONS = {M.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION: True, M.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION: False}
CIRCLES = {M.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION: True, M.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION: False}
CHECK_PERIOD_S = 0.2  # PX4's GEOFENCE_CHECK_INTERVAL_US: its prediction adds this long's flight
# A stop of the reference (``ReferencePlan.stop``: a Blend from speed v to rest in T s, its end
# free) covers 4/9 v T: a property of Blend's 9th-order polynomial (tests/autopilot/navigator/test_geofence.py).
STOP_FRACTION = 4.0 / 9.0
_ZERO = np.zeros(3)


class GfAction(IntEnum):
    """GF_ACTION's values (PX4's geofence_result_s::GF_ACTION_*)."""
    NONE = 0
    WARNING = 1
    HOLD = 2
    RETURN = 3
    TERMINATE = 4
    LAND = 5


@dataclass(frozen=True)
class GeofenceConfig:
    """Distances in m from home (0: that limit is off)."""
    action: int = param("GF_ACTION", int(GfAction.HOLD), 0, 5, "",
                        "geofence breach action (0 none, 1 warning, 2 Hold, 3 Return, 4 Terminate, 5 Land); "
                        "0 and 1 also allow a reposition outside the fence", group=GEOFENCE)
    max_hor_dist_m: float = param("GF_MAX_HOR_DIST", 0.0, 0.0, 10000.0, "m",
                                  "maximum horizontal distance from home (0: off)", group=GEOFENCE)
    max_ver_dist_m: float = param("GF_MAX_VER_DIST", 0.0, 0.0, 10000.0, "m",
                                  "maximum height above home (0: off)", group=GEOFENCE)
    predict: bool = param("GF_PREDICT", True, 0, 1, "",
                          "also check where the vehicle would stop (its stop distance plus 0.2 s of flight)",
                          group=GEOFENCE)


# --- zones ------------------------------------------------------------------------------------
def inside_circle(points_ne_m: ArrayLike, center_ne_m: ArrayLike, radius_m: float) -> np.ndarray:
    """(n,) bool: each (north, east) point strictly closer than radius_m to the centre (PX4's insideCircle)."""
    d = np.asarray(points_ne_m, dtype=float).reshape(-1, 2) - np.asarray(center_ne_m, dtype=float)
    return np.einsum("ij,ij->i", d, d) < radius_m * radius_m


def inside_polygon(points_ne_m: ArrayLike, vertices_ne_m: ArrayLike) -> np.ndarray:
    """(n,) bool: each (north, east) point inside the polygon (m vertices, (m, 2), in order, not
    self-intersecting): PNPOLY (W. R. Franklin) crossing on east as PX4's insidePolygon crosses
    on longitude. A point exactly on an edge may fall either side."""
    p = np.asarray(points_ne_m, dtype=float).reshape(-1, 2)
    vi = np.asarray(vertices_ne_m, dtype=float)
    vj = np.roll(vi, 1, axis=0)  # the previous vertex of each edge
    north, east = p[:, :1], p[:, 1:]
    crosses = (vi[:, 1] >= east) != (vj[:, 1] >= east)  # (n, m): the edge spans the point's east
    with np.errstate(divide="ignore", invalid="ignore"):  # only used where it crosses (east differs)
        north_on_edge = (vj[:, 0] - vi[:, 0]) * (east - vi[:, 1]) / (vj[:, 1] - vi[:, 1]) + vi[:, 0]
    return np.count_nonzero(crosses & (north <= north_on_edge), axis=1) % 2 == 1


@dataclass(frozen=True, eq=False)
class Circle:
    center_ne_m: np.ndarray  # (2,)
    radius_m: float
    inclusion: bool
    kind = "circle"

    def contains(self, points_ne_m: ArrayLike) -> np.ndarray:
        return inside_circle(points_ne_m, self.center_ne_m, self.radius_m)


@dataclass(frozen=True, eq=False)
class Polygon:
    vertices_ne_m: np.ndarray  # (m, 2)
    inclusion: bool
    kind = "polygon"

    def contains(self, points_ne_m: ArrayLike) -> np.ndarray:
        return inside_polygon(points_ne_m, self.vertices_ne_m)


Zone = Circle | Polygon


def zones_of(items: Sequence[MissionItemInt], origin: Home) -> tuple[Zone, ...]:
    """The zones of a fence list (validated by ``mission_transfer.validate_items``), in upload
    order: a circle per circle item (param1 = radius, m), a polygon per param1 consecutive
    vertex items of one command. NAV_FENCE_RETURN_POINT is not used (PX4 does not either)."""
    zones: list[Zone] = []
    i = 0
    while i < len(items):
        head = items[i]
        if head.command in POLYGONS:
            group = items[i:i + int(head.param1)]
            ned = frames.geodetic_to_ned([v.lat_deg for v in group], [v.lon_deg for v in group], origin.alt_m, origin)
            zones.append(Polygon(np.asarray(ned[:2]).T.copy(), POLYGONS[head.command]))
            i += len(group)
            continue
        if head.command in CIRCLES:
            ned = frames.geodetic_to_ned(head.lat_deg, head.lon_deg, origin.alt_m, origin)
            zones.append(Circle(np.asarray(ned[:2], dtype=float), float(head.param1), CIRCLES[head.command]))
        i += 1
    return tuple(zones)


def horizon_s(vel_ned_mps: ArrayLike) -> float:
    """How far ahead (s, along the velocity) GF_PREDICT looks: the time-equivalent of the stop
    the navigator would fly (STOP_FRACTION of ``brake_time`` at the modes' ACCEL) plus
    CHECK_PERIOD_S, as PX4 adds its check interval to its braking distance."""
    ref = FlatOutput(_ZERO, np.asarray(vel_ned_mps, dtype=float), _ZERO, _ZERO, _ZERO)
    return CHECK_PERIOD_S + STOP_FRACTION * brake_time(ref, ACCEL)


# --- the fence --------------------------------------------------------------------------------
class Geofence:
    """The geofence of one vehicle: ``config`` (GeofenceConfig, may be replaced at any time: a
    parameter set) and the zones of the stored fence list (``set_fence``)."""

    def __init__(self, config: GeofenceConfig = GeofenceConfig()):
        self.config = config
        self.zones: tuple[Zone, ...] = ()

    def set_fence(self, items: Sequence[MissionItemInt], origin: Home) -> None:
        """The stored fence list (MAV_MISSION_TYPE_FENCE; () clears), about the local frame's origin."""
        self.zones = zones_of(items, origin)

    @property
    def active(self) -> bool:
        """Some limit is set: a zone, or a maximum distance."""
        c = self.config
        return bool(self.zones) or c.max_hor_dist_m > 0 or c.max_ver_dist_m > 0

    def breach(self, pos_ned_m: ArrayLike, vel_ned_mps: ArrayLike, home_ned_m: ArrayLike) -> str | None:
        """None while the vehicle at pos (m) flying at vel (m/s) keeps inside; else the reason,
        short enough to follow "Failsafe: " in a STATUSTEXT ("geofence: 52.3 m from home, max
        50 m"; "geofence ahead: ..." when only the GF_PREDICT point is outside)."""
        if not self.active:
            return None
        pos, home = np.asarray(pos_ned_m, dtype=float), np.asarray(home_ned_m, dtype=float)
        why = self._why(pos, home)
        if why is not None:
            return f"geofence: {why}"
        if self.config.predict:
            vel = np.asarray(vel_ned_mps, dtype=float)
            why = self._why(pos + vel * horizon_s(vel), home)
            if why is not None:
                return f"geofence ahead: {why}"
        return None

    def leaves(self, points_ned_m: ArrayLike, home_ned_m: ArrayLike) -> tuple[int, str] | None:
        """(index, why) of the first of the planned points ((n, 3) m) outside the fence, None if
        none is. A NaN north/east skips the horizontal checks of that point, a NaN down its
        height check (a coordinate the vehicle keeps)."""
        home = np.asarray(home_ned_m, dtype=float)
        for i, p in enumerate(np.asarray(points_ned_m, dtype=float).reshape(-1, 3)):
            why = self._why(p, home)
            if why is not None:
                return i, why
        return None

    def zone_breach(self, point_ne_m: ArrayLike) -> str | None:
        """Why a (north, east) point (m) is outside the zones (the first zone it fails, numbered
        from 1 in upload order), None if it is inside them all (or there are none)."""
        p = np.asarray(point_ne_m, dtype=float)[:2]
        for n, zone in enumerate(self.zones, start=1):
            if bool(zone.contains(p)[0]) != zone.inclusion:
                return f"outside {zone.kind} {n}" if zone.inclusion else f"inside exclusion {zone.kind} {n}"
        return None

    def _why(self, p: np.ndarray, home: np.ndarray) -> str | None:
        c = self.config
        flat = bool(np.isfinite(p[:2]).all())
        if c.max_hor_dist_m > 0 and flat:
            d = math.hypot(p[0] - home[0], p[1] - home[1])
            if d >= c.max_hor_dist_m:  # PX4: inside while closer than the maximum
                return f"{d:.1f} m from home, max {c.max_hor_dist_m:g} m"
        if c.max_ver_dist_m > 0 and math.isfinite(p[2]):
            h = float(home[2] - p[2])  # up = -down
            if h >= c.max_ver_dist_m:
                return f"{h:.1f} m above home, max {c.max_ver_dist_m:g} m"
        return self.zone_breach(p) if flat else None
