"""The geofence (PX4's navigator/geofence.cpp): circles and polygons on arrays, PX4's rule for
several zones (inside every inclusion, outside every exclusion), GF_MAX_HOR_DIST /
GF_MAX_VER_DIST from home (0 = off), the GF_PREDICT look-ahead (the navigator's own stop
distance plus 0.2 s), no items = no fence, and the navigator's upload checks against it."""
import dataclasses
import math

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mavlink

from autopilot.commander.arming import Phase
from autopilot.flight.setpoints import Blend, brake_time
from autopilot.flight.trajectories import FlatOutput
from autopilot.navigator.geofence import (
    CHECK_PERIOD_S,
    STOP_FRACTION,
    Circle,
    Geofence,
    GeofenceConfig,
    GfAction,
    Polygon,
    horizon_s,
    inside_circle,
    inside_polygon,
    zones_of,
)
from autopilot.navigator.mission_block import ACCEL
from autopilot.navigator.mission_item import FENCE, MISSION, MissionItemInt
from coax_model.frames import Home, geodetic_to_ned, ned_to_geodetic
from tests.autopilot.navigator.loop import Loop

M = mavlink
NAN = math.nan
HOME = np.zeros(3)
STILL = np.zeros(3)
ORIGIN = Home()
# an L-shaped (concave) polygon, north/east m: the notch (5..10, 5..10) is outside
L_SHAPE = np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 5.0], [5.0, 5.0], [5.0, 10.0], [0.0, 10.0]])


def fence_item(cmd, north, east, param1, frame=M.MAV_FRAME_GLOBAL_INT, origin=ORIGIN):
    lat, lon, _ = ned_to_geodetic(np.array([north, east, 0.0]), origin)
    return MissionItemInt(0, frame, cmd, param1, x=round(lat * 1e7), y=round(lon * 1e7), mission_type=FENCE)


def polygon_items(cmd, vertices_ne, frame=M.MAV_FRAME_GLOBAL_INT, origin=ORIGIN):
    return [fence_item(cmd, n, e, len(vertices_ne), frame, origin) for n, e in vertices_ne]


def square(half_m):
    return [(-half_m, -half_m), (half_m, -half_m), (half_m, half_m), (-half_m, half_m)]


def fence(*zones, **config):
    g = Geofence(GeofenceConfig(**config))
    g.zones = zones
    return g


def test_point_in_circle_and_polygon_on_arrays():
    pts = np.array([[0.0, 0.0], [2.9, 0.0], [3.0, 0.0], [2.2, 2.2]])
    assert inside_circle(pts, [0.0, 0.0], 3.0).tolist() == [True, True, False, False]  # strictly inside, as PX4
    pts = np.array([[2.0, 2.0], [7.0, 2.0], [2.0, 7.0], [7.0, 7.0], [-1.0, 2.0], [11.0, 2.0], [2.0, 11.0]])
    assert inside_polygon(pts, L_SHAPE).tolist() == [True, True, True, False, False, False, False]
    assert inside_polygon(pts, L_SHAPE[::-1]).tolist() == inside_polygon(pts, L_SHAPE).tolist()  # either winding
    assert inside_polygon([1.0, 1.0], L_SHAPE).shape == (1,)


def test_no_items_and_zero_limits_is_no_fence():
    g = Geofence()
    assert GeofenceConfig() == GeofenceConfig(int(GfAction.HOLD), 0.0, 0.0, True)  # PX4's defaults
    assert not g.active
    far = np.array([5000.0, -3000.0, -800.0])
    assert g.breach(far, np.array([30.0, 0.0, -10.0]), HOME) is None
    assert g.leaves([far, -far], HOME) is None
    g.set_fence([], ORIGIN)
    assert g.zones == () and not g.active


def test_max_horizontal_distance_and_height_from_home():
    home = np.array([3.0, 4.0, -1.0])  # home need not be the origin
    g = fence(max_hor_dist_m=50.0, max_ver_dist_m=5.0, predict=False)
    assert g.breach(home + [48.0, 14.0, 0.0], STILL, home) == "geofence: 50.0 m from home, max 50 m"  # PX4: < max
    assert g.breach(home + [49.0, 0.0, -4.9], STILL, home) is None
    assert g.breach(home + [0.0, 0.0, -6.0], STILL, home) == "geofence: 6.0 m above home, max 5 m"  # up = -z
    assert g.breach(home + [0.0, 0.0, 30.0], STILL, home) is None  # below home: PX4 has no lower limit
    off = fence(max_hor_dist_m=0.0, max_ver_dist_m=0.0, predict=False)
    assert off.breach(home + [900.0, 0.0, -900.0], STILL, home) is None


def test_inside_every_inclusion_and_outside_every_exclusion():
    """PX4's isInsidePolygonOrCircle: every zone must pass, so overlapping inclusions intersect."""
    g = fence(Circle(np.array([0.0, 0.0]), 10.0, True), Circle(np.array([0.0, 12.0]), 10.0, True),
              Polygon(np.array(square(1.0)) + [0.0, 6.0], False), predict=False)
    assert g.breach([0.0, 8.0, -2.0], STILL, HOME) is None  # in both circles, beside the hole
    assert g.breach([0.0, -5.0, -2.0], STILL, HOME) == "geofence: outside circle 2"
    assert g.breach([0.0, 17.0, -2.0], STILL, HOME) == "geofence: outside circle 1"
    assert g.breach([0.5, 6.0, -2.0], STILL, HOME) == "geofence: inside exclusion polygon 3"
    assert fence(Polygon(L_SHAPE, True)).breach([7.0, 7.0, -1.0], STILL, HOME) == "geofence: outside polygon 1"


def test_the_prediction_is_the_navigators_stop_plus_one_check_period():
    for v in (0.1, 0.5, 1.0, 2.0):  # a stop (ReferencePlan.stop's Blend) from speed v
        ref = FlatOutput(np.zeros(3), np.array([v, 0.0, 0.0]), np.zeros(3), np.zeros(3), np.zeros(3))
        rest, _ = Blend(ref, 0.0, brake_time(ref, ACCEL)).end
        assert rest[0] == pytest.approx(STOP_FRACTION * v * brake_time(ref, ACCEL), rel=1e-9)
        assert horizon_s(ref.vel) * v == pytest.approx(rest[0] + CHECK_PERIOD_S * v, rel=1e-9)


def test_prediction_breaches_ahead_of_the_fence_and_only_with_gf_predict():
    out = np.array([0.0, 1.0, 0.0])  # east, m/s
    pos = np.array([0.0, 8.5, -2.0])  # 1.5 m inside a 10 m limit; it would stop 1.31 + 0.2 s ahead
    ahead = pos + out * horizon_s(out)
    g = fence(max_hor_dist_m=10.0)
    assert g.breach(pos, out, HOME) == f"geofence ahead: {ahead[1]:.1f} m from home, max 10 m"
    assert g.breach(pos, -out, HOME) is None  # flying back in
    g.config = dataclasses.replace(g.config, predict=False)
    assert g.breach(pos, out, HOME) is None
    zone = fence(Circle(np.array([0.0, 0.0]), 10.0, True))  # zones are predicted too
    assert zone.breach(pos, out, HOME) == "geofence ahead: outside circle 1"
    up = fence(max_ver_dist_m=3.0)  # and heights
    assert up.breach([0.0, 0.0, -2.5], [0.0, 0.0, -0.5], HOME).startswith("geofence ahead: 3.")


def test_leaves_names_the_first_point_outside_and_skips_kept_coordinates():
    g = fence(Circle(np.array([0.0, 0.0]), 5.0, True), max_ver_dist_m=4.0)
    pts = [[1.0, 1.0, -2.0], [NAN, NAN, -3.0], [9.0, 0.0, NAN], [0.0, 0.0, -4.5]]
    assert g.leaves(pts, HOME) == (2, "outside circle 1")
    assert g.leaves(pts[:2], HOME) is None  # NaN north/east: where the vehicle is, not checked
    assert g.leaves([[NAN, NAN, -4.5]], HOME) == (0, "4.5 m above home, max 4 m")
    assert g.leaves([1.0, 1.0, NAN], HOME) is None  # one point, NaN height: kept


def test_fence_items_become_zones_in_ned_about_the_origin():
    origin = Home(47.0, 8.0, 500.0)
    tri = [(0.0, 0.0), (20.0, 0.0), (0.0, 20.0)]
    items = (polygon_items(M.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION, square(30.0), origin=origin)
             + [fence_item(M.MAV_CMD_NAV_FENCE_RETURN_POINT, 0.0, 0.0, 0.0, origin=origin)]
             + [fence_item(M.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION, 5.0, -5.0, 2.5, origin=origin)]
             + polygon_items(M.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION, tri, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                             origin))
    zones = zones_of(items, origin)
    assert [(z.kind, z.inclusion) for z in zones] == [("polygon", True), ("circle", False), ("polygon", False)]
    assert zones[0].vertices_ne_m == pytest.approx(np.array(square(30.0)), abs=0.02)  # degE7: about 1 cm
    assert zones[1].center_ne_m == pytest.approx([5.0, -5.0], abs=0.02) and zones[1].radius_m == 2.5
    assert zones[2].vertices_ne_m == pytest.approx(np.array(tri), abs=0.02)


# --- the navigator's upload checks -------------------------------------------------------------
def waypoint(nav, seq, north, east, rel_alt, cmd=M.MAV_CMD_NAV_WAYPOINT):
    lat, lon, _ = ned_to_geodetic(np.array([north, east, 0.0]), nav.origin)
    return MissionItemInt(seq, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, cmd, x=round(lat * 1e7), y=round(lon * 1e7),
                          z=rel_alt)


@pytest.fixture(scope="module")
def nav():
    return Loop().navigator


@pytest.fixture
def fenced(nav):
    nav.set_fence([fence_item(M.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION, 0.0, 0.0, 10.0, origin=nav.origin)])
    nav.geofence.config = GeofenceConfig(max_ver_dist_m=6.0)
    yield nav
    nav.set_fence([])
    nav.geofence.config = GeofenceConfig()
    nav.set_mission([])


def test_a_mission_with_a_waypoint_outside_the_fence_is_refused(fenced):
    nav = fenced
    ok = [waypoint(nav, 0, 0.0, 0.0, 2.0, M.MAV_CMD_NAV_TAKEOFF), waypoint(nav, 1, 5.0, 5.0, 3.0),
          waypoint(nav, 2, 0.0, 0.0, 5.0), waypoint(nav, 3, 9.0, 0.0, 0.0, M.MAV_CMD_NAV_LAND)]
    assert nav.check_upload(MISSION, ok) is None
    invalid = M.MAV_MISSION_INVALID
    assert nav.check_upload(MISSION, ok[:2] + [waypoint(nav, 2, 12.0, 0.0, 3.0)]) == (
        invalid, "Mission rejected: waypoint 3 outside geofence")
    assert nav.check_upload(MISSION, [waypoint(nav, 0, 0.0, 0.0, 7.0, M.MAV_CMD_NAV_TAKEOFF)]) == (
        invalid, "Mission rejected: waypoint 1 outside geofence")  # a takeoff climbs above GF_MAX_VER_DIST
    here = dataclasses.replace(waypoint(nav, 0, 0.0, 0.0, 3.0, M.MAV_CMD_NAV_LOITER_TIME), x=0, y=0)
    assert nav.check_upload(MISSION, [here]) is None  # lat/lon 0/0: where the vehicle is
    assert nav.check_upload(MISSION, [waypoint(nav, 0, 12.0, 0.0, -1.0)])[0] == M.MAV_MISSION_INVALID_PARAM7


def test_a_fence_that_leaves_home_or_the_stored_mission_outside_is_refused(nav):
    nav.set_mission([waypoint(nav, 0, 0.0, 0.0, 2.0), waypoint(nav, 1, 8.0, 0.0, 2.0)])
    try:
        circle = M.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION
        assert nav.check_upload(FENCE, [fence_item(circle, 0.0, 0.0, 10.0, origin=nav.origin)]) is None
        assert nav.check_upload(FENCE, [fence_item(circle, 0.0, 0.0, 6.0, origin=nav.origin)]) == (
            M.MAV_MISSION_INVALID, "Fence rejected: waypoint 2 outside geofence")
        assert nav.check_upload(FENCE, [fence_item(circle, 30.0, 0.0, 10.0, origin=nav.origin)]) == (
            M.MAV_MISSION_INVALID, "Fence rejected: home outside geofence")
        assert nav.geofence.zones == ()  # a check only
        q = np.zeros(8)
        q[:3] = [0.0, 9.0, 2.0]  # W: 9 m north, inside a 10 m circle; flying (PX4: not landed)
        nav.stack.set_truth(q, np.zeros(8))
        nav.stack.arming.phase = Phase.FLYING
        small = [fence_item(circle, 0.0, 0.0, 8.5, origin=nav.origin)]
        assert nav.check_upload(FENCE, small) == (M.MAV_MISSION_INVALID, "Fence rejected: vehicle outside geofence")
        nav.geofence.config = GeofenceConfig(action=int(GfAction.NONE))  # PX4 checks it only with an action
        assert nav.check_upload(FENCE, small) is None
    finally:
        nav.stack.arming.phase = Phase.DISARMED
        nav.geofence.config = GeofenceConfig()
        nav.set_mission([])


def test_the_navigator_reports_the_vehicles_breach_and_refuses_repositions(fenced):
    nav = fenced
    q, qd = np.zeros(8), np.zeros(8)
    q[:3] = [0.0, 11.0, 2.0]  # W: 11 m north (ENU y), 2 m up
    nav.stack.set_truth(q, qd)
    assert nav.geofence_breach() == "geofence: outside circle 1"
    q[:3] = [0.0, 0.0, 2.0]
    assert nav.geofence_breach() is None
    lat, lon, alt = ned_to_geodetic(np.array([12.0, 0.0, -2.0]), nav.home)
    assert nav.fence_refuses(lat, lon, alt)
    assert not nav.fence_refuses(NAN, NAN, alt) and not nav.fence_refuses(NAN, NAN, NAN)
    nav.geofence.config = GeofenceConfig(action=int(GfAction.WARNING))  # PX4: only a warning, go
    assert not nav.fence_refuses(lat, lon, alt)
    assert nav.home_ned() == pytest.approx(geodetic_to_ned(nav.home.lat_deg, nav.home.lon_deg, nav.home.alt_m,
                                                           nav.origin))
