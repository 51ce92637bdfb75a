"""Paths of the ground-station scripts, their mission items, and the scripts' defaults."""
import math

import pytest

from coax_model.frames import Home, geodetic_to_ned
from coax_sim.scenarios import ScenarioParams
from gcs_scripts import common, helix, hover, offboard_helix, square, takeoff
from gcs_scripts.geodesy import GeoPoint
from gcs_scripts.geometry import HelixPath, Waypoint, path_length, segment_lengths, square_corners

START = Waypoint(1.0, -3.0, 2.0)


def test_helix_waypoints_lie_on_the_circle_climb_evenly_and_are_evenly_spaced():
    h = HelixPath(radius=2.0, turns=2.0, climb=4.0, start=START)
    pts = h.waypoints(8)
    assert len(pts) == 2 * 8 + 1
    assert pts[0] == pytest.approx(START)
    assert h.center == pytest.approx((1.0, -5.0))  # radius west of the start
    for p in pts:
        assert math.hypot(p.north - 1.0, p.east + 5.0) == pytest.approx(2.0)
    assert [b.alt - a.alt for a, b in zip(pts, pts[1:], strict=False)] == pytest.approx([0.25] * 16)
    chord = math.hypot(2 * 2.0 * math.sin(math.pi / 8), 0.25)
    assert segment_lengths(pts) == pytest.approx([chord] * 16)
    assert pts[-1] == pytest.approx(Waypoint(1.0, -3.0, 6.0))  # whole turns end above the start


def test_helix_turns_counter_clockwise_seen_from_above():
    pts = HelixPath(radius=2.0, turns=1.0, climb=0.0).waypoints(4)
    # start east of the centre, then north of it, west, south: north before west
    assert [tuple(round(c, 9) + 0.0 for c in p) for p in pts] == [
        (0.0, 0.0, 0.0), (2.0, -2.0, 0.0), (0.0, -4.0, 0.0), (-2.0, -2.0, 0.0), (0.0, 0.0, 0.0)]


def test_fractional_turns_round_the_point_count_and_end_on_the_path_end():
    h = HelixPath(radius=2.0, turns=2.25, climb=4.5)
    pts = h.waypoints(12)
    assert len(pts) == 28
    assert pts[-1] == pytest.approx(Waypoint(2.0, -2.0, 4.5))  # 2.25 turns: a quarter past start
    assert h.point(1.5) == h.point(1.0) and h.point(-1.0) == h.point(0.0)


def test_helix_length_is_the_unrolled_path():
    h = HelixPath(radius=2.0, turns=2.25, climb=4.5)
    assert h.length == pytest.approx(math.hypot(2 * math.pi * 2.0 * 2.25, 4.5))
    assert path_length(h.waypoints(400)) == pytest.approx(h.length, rel=1e-4)


@pytest.mark.parametrize("kwargs", [dict(radius=0.0, turns=1.0, climb=0.0), dict(radius=1.0, turns=0.0, climb=0.0)])
def test_degenerate_helix_is_refused(kwargs):
    with pytest.raises(ValueError):
        HelixPath(**kwargs)
    with pytest.raises(ValueError):
        HelixPath(radius=1.0, turns=1.0, climb=0.0).waypoints(0)


def test_square_goes_east_north_west_south_at_constant_altitude():
    pts = square_corners(4.0, START)
    assert pts == [Waypoint(1.0, -3.0, 2.0), Waypoint(1.0, 1.0, 2.0), Waypoint(5.0, 1.0, 2.0),
                   Waypoint(5.0, -3.0, 2.0), Waypoint(1.0, -3.0, 2.0)]
    assert path_length(pts) == pytest.approx(16.0)
    with pytest.raises(ValueError):
        square_corners(0.0, START)


def test_defaults_reproduce_the_paper_scenarios():
    p = ScenarioParams()
    assert takeoff.parser().parse_args([]).alt == p.height == 2.0
    assert takeoff.parser().parse_args([]).hold == 5.0
    hv = hover.parser().parse_args([])
    assert (hv.alt, hv.time) == (2.0, p.hover_time) == (2.0, 20.0)
    for parser in (helix.parser(), offboard_helix.parser()):
        a = parser.parse_args([])
        assert (a.alt, a.radius, a.turns, a.climb) == pytest.approx((2.0, 2.0, 2.25, 4.5))
        h = HelixPath(a.radius, a.turns, a.climb)
        duration = h.length / a.speed
        assert duration == pytest.approx(p.t_end - p.t_start)  # the paper's 45 s circle
        assert duration / a.turns == pytest.approx(p.period)  # 20 s per turn
        assert a.climb / duration == pytest.approx(p.climb_rate)  # 0.1 m/s
        assert a.url == "udpin://0.0.0.0:14540"
    sq = square.parser().parse_args([])
    assert (sq.side, sq.alt, sq.speed) == (p.side, p.height, p.speed) == (4.0, 2.0, 0.5)


HOME = GeoPoint(47.397742, 8.545594, 488.0)


def test_mission_items_place_the_points_about_home():
    pts = square_corners(4.0, START)
    items = common.mission_items(pts, HOME, speed=0.5, yaw_deg=90.0, acceptance_m=0.3, fly_through=False)
    assert len(items) == len(pts)
    for p, item in zip(pts, items, strict=False):
        ned = geodetic_to_ned(item.latitude_deg, item.longitude_deg, HOME.alt_m, Home(*HOME))
        assert ned[:2] == pytest.approx([p.north, p.east], abs=1e-3)
        assert (item.relative_altitude_m, item.speed_m_s, item.yaw_deg) == (2.0, 0.5, 90.0)
        assert (item.acceptance_radius_m, item.is_fly_through, item.loiter_time_s) == (0.3, False, 0.0)


def test_acceptance_radius_must_stay_below_half_the_shortest_leg():
    pts = HelixPath(radius=2.0, turns=1.0, climb=0.0).waypoints(12)  # 1.035 m legs
    assert len(common.mission_items(pts, HOME, 0.6, 0.0, 0.5, True)) == 13
    for bad in (0.52, 0.0):
        with pytest.raises(ValueError):
            common.mission_items(pts, HOME, 0.6, 0.0, bad, True)
