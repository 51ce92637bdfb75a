"""Tests of the reference trajectories (autopilot.flight.trajectories)."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, fields

import numpy as np
import pytest

from autopilot.flight.trajectories import (
    PEAK_RATE,
    FlatOutput,
    FlatSamples,
    Helix,
    Hover,
    Sampled,
    Segment,
    Square,
    Takeoff,
    WaypointFollower,
    ramped_progress,
    smooth_step,
)

H = 1e-5  # central-difference step (s)
EPS = 1e-9  # half-gap for continuity checks (s)


# ---------------------------------------------------------------- helpers


def yaw_stack(out: FlatOutput) -> np.ndarray:
    return np.array([out.yaw, out.yaw_rate, out.yaw_acc])


def assert_derivatives_consistent(traj, times) -> None:
    """vel..snap and yaw_rate, yaw_acc match central differences of the lower derivative.

    Times are visited in increasing order, so stateful trajectories work too.
    """
    for t in sorted(times):
        lo, mid, hi = (traj.update(s) for s in (t - H, t, t + H))
        fd = (hi.stack()[:4] - lo.stack()[:4]) / (2 * H)
        np.testing.assert_allclose(fd, mid.stack()[1:], rtol=1e-6, atol=1e-6, err_msg=f"t={t}")
        fd_yaw = (yaw_stack(hi)[:2] - yaw_stack(lo)[:2]) / (2 * H)
        np.testing.assert_allclose(fd_yaw, yaw_stack(mid)[1:], rtol=1e-6, atol=1e-6, err_msg=f"t={t}")


def assert_continuous(traj, times) -> None:
    """pos..snap and yaw..yaw_acc do not jump across each of times."""
    for t in sorted(times):
        before, after = traj.update(t - EPS), traj.update(t + EPS)
        np.testing.assert_allclose(before.stack(), after.stack(), rtol=0, atol=1e-6, err_msg=f"t={t}")
        np.testing.assert_allclose(yaw_stack(before), yaw_stack(after), rtol=0, atol=1e-6, err_msg=f"t={t}")


def segment_breaks(seg: Segment) -> list[float]:
    """Start, ramp-up end, ramp-down start and end of a segment (s)."""
    return [seg.t0, seg.t0 + seg.ramp_time, seg.t_end - seg.ramp_time, seg.t_end]


def sample_times(breaks: list[float], n: int = 150) -> list[float]:
    """Uniform samples over the breaks' span plus each break and +-1 ms, spaced > 4 H."""
    lo, hi = min(breaks) - 2.0, max(breaks) + 2.0
    times = set(np.linspace(lo, hi, n)) | {b + d for b in breaks for d in (-1e-3, 0.0, 1e-3)}
    kept: list[float] = []
    for t in sorted(times):
        if not kept or t - kept[-1] > 4 * H:
            kept.append(float(t))
    return kept


def max_norm(traj, times, row: int) -> float:
    """Largest norm of derivative `row` (0 = pos .. 4 = snap) over times."""
    return max(float(np.linalg.norm(traj.update(t).stack()[row])) for t in times)


# ------------------------------------------------ one case per class/regime


FOLLOWER_T0 = 100.0
FOLLOWER_WAYPOINTS = [(0.0, 0.0, 1.0), (3.0, 0.0, 1.0), (3.0, 0.4, 1.5), (0.0, 2.0, 1.0)]


def make_follower() -> WaypointFollower:
    follower = WaypointFollower(
        FOLLOWER_WAYPOINTS,
        speed=1.0,
        acceptance_radius=0.2,
        hold_times=[0.0, 1.0, 0.0, 0.5],
        yaw=[0.0, 1.0, 3.0, -3.0],
        start_pos=(-1.0, 0.5, 0.0),
    )
    follower.update(FOLLOWER_T0)
    return follower


def follower_breaks() -> list[float]:
    """Leg breaks of a follower flown to the end without a vehicle."""
    follower, legs = make_follower(), []
    for t in np.arange(FOLLOWER_T0, FOLLOWER_T0 + 100.0, 0.01):
        follower.update(t)
        if follower.segment not in legs:
            legs.append(follower.segment)
    assert follower.finished
    return [b for leg in legs for b in segment_breaks(leg)] + [follower.duration]


@dataclass
class Case:
    make: Callable[[], object]
    breaks: Callable[[], list[float]]


def _helix_breaks(h: Helix) -> list[float]:
    return [h.t_start, h.t_start + h.ramp_time, h.t_end, h.t_end + h.ramp_time]


HELIX = Helix(start_pos=[1.0, -2.0, 1.5])
HELIX_TURNS = Helix(center=[0.0, 0.0, 2.0], radius=1.5, period=8.0, climb_rate=0.2, turns=1.5, t_start=3.0,
                    ramp_time=2.0, yaw=0.4)
HELIX_OVERLAP = Helix(center=[0.0, 0.0, 1.0], radius=1.0, period=6.0, t_start=1.0, ramp_time=3.0, t_end=2.5)
TAKEOFF = Takeoff([1.0, -1.0, 0.0], 2.0, climb_speed=0.6, t0=2.0, yaw=-0.5)
TAKEOFF_SHORT = Takeoff([0.0, 0.0, 0.0], 0.1)
SQUARE = Square(side=4.0, altitude=2.0, speed=0.5, start=(1.0, -1.0), t_start=5.0, dwell=1.5)

CASES = {
    "hover": Case(lambda: Hover([1.0, 2.0, 3.0], yaw=0.3), lambda: [0.0]),
    "takeoff": Case(lambda: TAKEOFF, lambda: segment_breaks(TAKEOFF.segment)),
    "takeoff_short": Case(lambda: TAKEOFF_SHORT, lambda: segment_breaks(TAKEOFF_SHORT.segment)),
    "helix": Case(lambda: HELIX, lambda: _helix_breaks(HELIX)),
    "helix_turns": Case(lambda: HELIX_TURNS, lambda: _helix_breaks(HELIX_TURNS)),
    "helix_overlapping_ramps": Case(lambda: HELIX_OVERLAP, lambda: _helix_breaks(HELIX_OVERLAP)),
    "square": Case(lambda: SQUARE, lambda: [b for leg in SQUARE.segments for b in segment_breaks(leg)]),
    "follower": Case(make_follower, follower_breaks),
}


# ------------------------------------------------------------ generic tests


@pytest.mark.parametrize("name", CASES)
def test_derivatives_match_finite_differences(name):
    case = CASES[name]
    assert_derivatives_consistent(case.make(), sample_times(case.breaks()))


@pytest.mark.parametrize("name", CASES)
def test_continuous_across_breaks(name):
    case = CASES[name]
    assert_continuous(case.make(), case.breaks())


@pytest.mark.parametrize("name", CASES)
def test_rests_before_start_and_after_end(name):
    case = CASES[name]
    traj, breaks = case.make(), case.breaks()
    early, first = traj.update(min(breaks) - 50.0), traj.update(min(breaks) - 1e-6)
    late, last = traj.update(max(breaks) + 1e-6), traj.update(max(breaks) + 50.0)
    for a, b in ((early, first), (late, last)):
        np.testing.assert_allclose(a.stack(), b.stack(), atol=1e-9)
        np.testing.assert_allclose(a.stack()[1:], 0.0, atol=1e-9)
        assert a.yaw_rate == pytest.approx(0.0, abs=1e-9) and a.yaw_acc == pytest.approx(0.0, abs=1e-9)
        assert a.yaw == pytest.approx(b.yaw, abs=1e-12)
    if name == "hover":
        assert traj.duration == math.inf
    else:
        assert traj.duration == pytest.approx(max(breaks), abs=1e-9)
    assert traj.tracking_start == pytest.approx(min(breaks))


class _C3Step:
    """A 7th-order rest-to-rest step (only C3): the generic checks must reject it."""

    def __init__(self, snap_scale: float = 1.0):
        self.snap_scale = snap_scale

    def update(self, t: float) -> FlatOutput:
        tau = min(max(t, 0.0), 1.0)
        p = np.polynomial.Polynomial([0, 0, 0, 0, 35, -84, 70, -20])
        d = [p.deriv(k)(tau) if 0.0 < t < 1.0 else float(k == 0 and t >= 1.0) for k in range(5)]
        d[4] *= self.snap_scale
        return FlatOutput.from_stack(np.outer(d, [1.0, 0.0, 0.0]))


def test_generic_checks_can_fail():
    assert_derivatives_consistent(_C3Step(), [0.3, 0.7])
    with pytest.raises(AssertionError):
        assert_continuous(_C3Step(), [0.0])  # snap jumps at the start
    with pytest.raises(AssertionError):
        assert_derivatives_consistent(_C3Step(snap_scale=1.001), [0.3])


# ---------------------------------------------------------------- primitives


def test_smooth_step_ends_and_shape():
    np.testing.assert_array_equal(smooth_step(0.0), np.zeros(5))
    np.testing.assert_array_equal(smooth_step(1.0), [1.0, 0.0, 0.0, 0.0, 0.0])
    # The polynomial itself meets the clamped values: C4 at both ends.
    np.testing.assert_allclose(smooth_step(1e-12), np.zeros(5), atol=1e-7)
    np.testing.assert_allclose(smooth_step(1.0 - 1e-12), [1.0, 0.0, 0.0, 0.0, 0.0], atol=1e-7)
    taus = np.linspace(0.0, 1.0, 1001)
    values = np.array([smooth_step(tau) for tau in taus])
    np.testing.assert_allclose(values[:, 0] + values[::-1, 0], 1.0, atol=1e-12)  # odd symmetry
    assert (values[:, 1] >= 0.0).all()
    assert values[:, 1].max() == pytest.approx(PEAK_RATE) == smooth_step(0.5)[1]


def test_smooth_step_derivatives_match_finite_differences():
    for tau in np.linspace(0.01, 0.99, 37):
        fd = (smooth_step(tau + 1e-6)[:4] - smooth_step(tau - 1e-6)[:4]) / 2e-6
        np.testing.assert_allclose(fd, smooth_step(tau)[1:], rtol=1e-6, atol=1e-5)


def test_ramped_progress_plateau_and_total():
    t_on, t_off, ramp = 2.0, 7.0, 1.5
    for t in np.linspace(t_on + ramp, t_off, 11):
        u = ramped_progress(t, t_on, t_off, ramp)
        assert u[1] == pytest.approx(1.0) and u[0] == pytest.approx(t - t_on - ramp / 2)
        np.testing.assert_allclose(u[2:], 0.0, atol=1e-12)
    np.testing.assert_array_equal(ramped_progress(t_on, t_on, t_off, ramp), np.zeros(5))
    np.testing.assert_allclose(ramped_progress(t_off + ramp + 3.0, t_on, t_off, ramp), [t_off - t_on, 0, 0, 0, 0],
                               atol=1e-12)
    rates = [ramped_progress(t, 0.0, 1.0, 2.0)[1] for t in np.linspace(0.0, 3.0, 301)]
    assert 0.0 <= min(rates) and max(rates) < 1.0  # overlapping ramps peak below the rate


@pytest.mark.parametrize("length", [0.05, 0.5, 10.0])
def test_segment_respects_speed_and_accel_limits(length):
    seg = Segment([0.0, 0.0, 0.0], [length, 0.0, 0.0], t0=1.0, speed=0.8, accel=0.4)
    times = np.linspace(seg.t0, seg.t_end, 2001)
    speeds = [seg.update(t).vel[0] for t in times]
    assert min(speeds) >= 0.0
    assert max(speeds) == pytest.approx(seg.cruise_speed, rel=1e-5) and seg.cruise_speed <= 0.8
    assert max_norm(seg, times, 2) == pytest.approx(0.4, rel=1e-4)
    assert seg.cruise_speed == (0.8 if length == 10.0 else pytest.approx(math.sqrt(0.4 * length / PEAK_RATE)))
    np.testing.assert_allclose(seg.update(seg.t_end).pos, [length, 0.0, 0.0], atol=1e-12)


def test_zero_length_segment_holds_point():
    seg = Segment([1.0, 2.0, 3.0], [1.0, 2.0, 3.0], t0=4.0, speed=1.0, accel=1.0, yaw0=0.0, yaw1=0.5)
    assert seg.t_end == 4.0
    out = seg.update(3.0)
    np.testing.assert_array_equal(out.pos, [1.0, 2.0, 3.0])
    assert out.yaw == 0.0 and seg.update(4.0).yaw == 0.5


# ------------------------------------------------------------------- Hover


def test_hover_holds_pose():
    out = Hover([1.0, 2.0, 3.0], yaw=0.3).update(12.0)
    np.testing.assert_array_equal(out.pos, [1.0, 2.0, 3.0])
    np.testing.assert_array_equal(out.stack()[1:], 0.0)
    assert out.yaw == 0.3


# ----------------------------------------------------------------- Takeoff


@pytest.mark.parametrize("height", [2.0, 0.1])
def test_takeoff_climbs_to_target_within_speed(height):
    climb = Takeoff([1.0, -1.0, 0.2], height, climb_speed=0.6, t0=2.0, accel=0.5)
    start = climb.update(climb.t0)
    np.testing.assert_allclose(start.pos, [1.0, -1.0, 0.2])
    np.testing.assert_array_equal(start.stack()[1:], 0.0)  # starts at rest
    np.testing.assert_allclose(climb.update(climb.duration).pos, [1.0, -1.0, 0.2 + height], atol=1e-12)
    times = np.linspace(climb.t0, climb.duration, 2001)
    states = np.array([climb.update(t).stack() for t in times])
    np.testing.assert_allclose(states[:, 0, :2], [[1.0, -1.0]] * len(times))  # vertical only
    vz = states[:, 1, 2]
    assert vz.min() >= 0.0 and vz.max() <= 0.6 + 1e-12
    assert np.abs(states[:, 2, 2]).max() <= 0.5 + 1e-9
    if height == 2.0:
        assert vz.max() == pytest.approx(0.6)  # long climb cruises at climb_speed


# ------------------------------------------------------------------- Helix


def test_helix_default_center_puts_hover_point_on_circle():
    np.testing.assert_allclose(HELIX.center, [-1.0, -2.0, 1.5])
    np.testing.assert_allclose(Helix(center=[0.0, 0.0, 1.0], radius=3.0).start_pos, [3.0, 0.0, 1.0])
    with pytest.raises(ValueError):
        Helix(center=[0.0, 0.0, 1.0], radius=2.0, start_pos=[1.0, 0.0, 1.0])
    with pytest.raises(ValueError):
        Helix()


def test_helix_geometry_and_rates():
    h = HELIX
    omega = 2 * math.pi / h.period
    assert h.tracking_start == 15.0 and h.duration == 65.0
    for t in np.linspace(-5.0, 80.0, 851):
        out = h.update(t)
        rel = out.pos - h.center
        assert math.hypot(rel[0], rel[1]) == pytest.approx(h.radius, abs=1e-12)
        rate = (rel[0] * out.vel[1] - rel[1] * out.vel[0]) / h.radius**2
        assert -1e-12 <= rate <= omega + 1e-12
        assert -1e-12 <= out.vel[2] <= h.climb_rate + 1e-12
        assert np.linalg.norm(out.vel[:2]) <= h.radius * omega + 1e-12
        if t <= h.t_start:
            np.testing.assert_allclose(out.pos, h.start_pos, atol=1e-12)
            np.testing.assert_allclose(out.stack()[1:], 0.0, atol=1e-15)
        elif h.t_start + h.ramp_time <= t <= h.t_end:
            assert rate == pytest.approx(omega)
            assert out.vel[2] == pytest.approx(h.climb_rate)
            assert np.linalg.norm(out.vel[:2]) == pytest.approx(h.radius * omega)
            np.testing.assert_allclose(out.acc[:2], -(omega**2) * rel[:2], atol=1e-12)  # uniform circle
            np.testing.assert_allclose(out.acc[2], 0.0, atol=1e-12)
    end = h.update(h.duration).pos - h.center
    cruise = h.t_end - h.t_start
    assert end[2] == pytest.approx(h.climb_rate * cruise)
    assert math.atan2(end[1], end[0]) == pytest.approx(math.remainder(omega * cruise, 2 * math.pi))


def test_helix_turns_end_above_start():
    h = HELIX_TURNS
    assert h.t_end == pytest.approx(3.0 + 1.5 * 8.0)
    end = h.update(h.duration + 1.0)
    np.testing.assert_allclose(end.pos[:2], [-1.5, 0.0], atol=1e-12)  # half-turn past the start
    assert end.pos[2] == pytest.approx(2.0 + 0.2 * 12.0)
    two_turns = Helix(center=[0.0, 0.0, 2.0], radius=1.5, period=8.0, turns=2, t_start=3.0, ramp_time=2.0)
    np.testing.assert_allclose(two_turns.update(100.0).pos[:2], two_turns.start_pos[:2], atol=1e-12)


# ------------------------------------------------------------------ Square


def distance_to_edges(point: np.ndarray, corners: np.ndarray) -> float:
    dists = []
    for a, b in zip(corners[:-1], corners[1:], strict=False):
        s = np.clip(np.dot(point - a, b - a) / np.dot(b - a, b - a), 0.0, 1.0)
        dists.append(np.linalg.norm(point - (a + s * (b - a))))
    return min(dists)


def test_square_visits_corners_in_order_with_dwell():
    sq = SQUARE
    corners = np.array([[1, -1, 2], [5, -1, 2], [5, 3, 2], [1, 3, 2], [1, -1, 2]], dtype=float)
    np.testing.assert_allclose(sq.corners, corners)
    np.testing.assert_allclose(sq.update(0.0).pos, corners[0])
    leg_time = sq.segments[0].t_end - sq.segments[0].t0
    for k, leg in enumerate(sq.segments):
        assert leg.t0 == pytest.approx(sq.t_start + k * (leg_time + sq.dwell))
        np.testing.assert_allclose(sq.update(leg.t_end).pos, corners[k + 1], atol=1e-12)
        if k < 3:
            mid_dwell = sq.update(leg.t_end + sq.dwell / 2)
            np.testing.assert_allclose(mid_dwell.pos, corners[k + 1], atol=1e-12)
            np.testing.assert_allclose(mid_dwell.stack()[1:], 0.0, atol=1e-12)
    assert sq.duration == pytest.approx(sq.t_start + 4 * leg_time + 3 * sq.dwell)


def test_square_stays_on_edges_at_constant_altitude_within_speed():
    sq = SQUARE
    times = np.linspace(0.0, sq.duration + 5.0, 4001)
    speeds = []
    for t in times:
        out = sq.update(t)
        assert out.pos[2] == 2.0
        np.testing.assert_array_equal(out.stack()[1:, 2], 0.0)
        assert distance_to_edges(out.pos, sq.corners) < 1e-12
        speeds.append(np.linalg.norm(out.vel))
    assert max(speeds) <= sq.speed + 1e-12
    assert max(speeds) == pytest.approx(sq.speed)  # 4 m legs are long enough to cruise
    assert max_norm(sq, times, 2) <= sq.accel + 1e-9


# -------------------------------------------------------- WaypointFollower


def run(follower: WaypointFollower, t0: float, t1: float, vehicle=None, dt: float = 0.01) -> list[FlatOutput]:
    return [follower.update(t, vehicle) for t in np.arange(t0, t1, dt)]


def test_follower_waits_for_vehicle_within_acceptance_radius():
    wps = [(0.0, 0.0, 1.0), (2.0, 0.0, 1.0), (2.0, 2.0, 1.0)]
    f = WaypointFollower(wps, speed=1.0, acceptance_radius=0.3)
    f.update(10.0, vehicle_pos=(0.1, 0.0, 1.0))
    assert f.reached == [(0, 10.0)] and f.current_index == 1
    arrival = f.segment.t_end
    # The vehicle sits on waypoint 1 before the reference gets there: no advance yet.
    run(f, 10.0, arrival - 0.05, vehicle=wps[1])
    assert f.current_index == 1 and len(f.reached) == 1
    # The reference has arrived but the vehicle is 0.35 m away: hold waypoint 1.
    for out in run(f, arrival, arrival + 20.0, vehicle=(1.65, 0.0, 1.0)):
        np.testing.assert_allclose(out.pos, wps[1], atol=1e-12)
        np.testing.assert_allclose(out.stack()[1:], 0.0, atol=1e-12)
    assert f.current_index == 1 and len(f.reached) == 1 and not f.finished
    # Vehicle enters the acceptance radius: reached, and the next leg starts then.
    t_in = arrival + 20.0
    f.update(t_in, vehicle_pos=(1.75, 0.0, 1.0))
    assert f.reached[-1] == (1, t_in) and f.current_index == 2 and f.segment.t0 == t_in
    assert f.update(t_in + 1.0, vehicle_pos=(1.75, 0.0, 1.0)).pos[1] > 0.0
    run(f, t_in + 1.0, t_in + 30.0, vehicle=(2.0, 1.0, 1.0))
    assert not f.finished and f.duration == math.inf
    f.update(t_in + 30.0, vehicle_pos=(2.0, 2.2, 1.0))
    assert f.finished and [i for i, _ in f.reached] == [0, 1, 2] and f.duration == t_in + 30.0


def test_follower_hold_times_and_reached_events():
    wps = [(0.0, 0.0, 1.0), (1.0, 0.0, 1.0), (1.0, 3.0, 1.0)]
    f = WaypointFollower(wps, speed=0.8, acceptance_radius=0.1, hold_times=[1.0, 2.0, 0.5], accel=0.6)
    leg1 = Segment(wps[0], wps[1], 101.0, 0.8, 0.6)
    leg2 = Segment(wps[1], wps[2], leg1.t_end + 2.0, 0.8, 0.6)
    f.update(100.0)
    np.testing.assert_allclose(f.update(100.99).pos, wps[0])  # holds waypoint 0 for 1 s
    f.update(101.01)
    assert f.current_index == 1 and f.segment.t0 == 101.0
    np.testing.assert_allclose(f.update(leg1.t_end + 1.99).pos, wps[1], atol=1e-12)
    assert f.current_index == 1
    assert f.update(leg1.t_end + 2.1).pos[1] > 0.0
    assert f.current_index == 2
    f.update(leg2.t_end + 0.49)
    assert not f.finished
    f.update(leg2.t_end + 0.51)
    assert f.finished and f.current_index == 2
    expected = [(0, 100.0), (1, leg1.t_end), (2, leg2.t_end)]
    assert [i for i, _ in f.reached] == [0, 1, 2]
    np.testing.assert_allclose([t for _, t in f.reached], [t for _, t in expected], atol=1e-9)
    assert f.duration == pytest.approx(leg2.t_end + 0.5)


def test_follower_set_speed_applies_from_next_leg():
    wps = [(0.0, 0.0, 1.0), (5.0, 0.0, 1.0), (5.0, 5.0, 1.0)]
    fast, changed = (WaypointFollower(wps, speed=1.0, acceptance_radius=0.1) for _ in range(2))
    fast.update(0.0), changed.update(0.0)
    fast.update(0.01), changed.update(0.01)  # now on the first leg (0 -> 5 m)
    changed.set_speed(0.3)
    first = fast.segment.t_end
    for t in np.arange(0.02, first, 0.05):
        np.testing.assert_array_equal(fast.update(t).stack(), changed.update(t).stack())
    speeds = [np.linalg.norm(changed.update(t).vel) for t in np.arange(first, first + 40.0, 0.05)]
    assert max(speeds) == pytest.approx(0.3)
    assert max(np.linalg.norm(fast.update(t).vel) for t in np.arange(first, first + 40.0, 0.05)) == (
        pytest.approx(1.0))


def test_follower_starts_from_start_pos_at_any_time():
    f = WaypointFollower([(3.0, 0.0, 2.0)], speed=0.5, acceptance_radius=0.2, start_pos=(0.0, 0.0, 0.0))
    assert f.tracking_start == math.inf
    np.testing.assert_array_equal(f.update(1234.5).pos, [0.0, 0.0, 0.0])
    assert f.tracking_start == 1234.5 and f.current_index == 0 and not f.reached
    run(f, 1234.5, 1234.5 + 30.0)
    assert f.finished and f.reached[0][0] == 0
    np.testing.assert_allclose(f.update(1300.0).pos, [3.0, 0.0, 2.0], atol=1e-12)


def test_follower_yaw_turns_short_way():
    wps = [(0.0, 0.0, 1.0), (2.0, 0.0, 1.0), (4.0, 0.0, 1.0)]
    f = WaypointFollower(wps, speed=1.0, acceptance_radius=0.1, yaw=[0.0, 3.0, -3.0])
    yaws = [out.yaw for out in run(f, 0.0, 30.0)]
    assert f.finished
    assert yaws[0] == 0.0 and np.all(np.diff(yaws) >= -1e-12)  # always counter-clockwise
    assert yaws[-1] == pytest.approx(2 * math.pi - 3.0)  # -3 reached via +pi, not back through 0


def test_follower_rejects_bad_arguments():
    with pytest.raises(ValueError):
        WaypointFollower([], speed=1.0, acceptance_radius=0.1)
    with pytest.raises(ValueError):
        WaypointFollower([(0, 0, 1)], speed=1.0, acceptance_radius=0.1, hold_times=[1.0, 2.0])
    with pytest.raises(ValueError):
        WaypointFollower([(0, 0, 1)], speed=0.0, acceptance_radius=0.1)


# ------------------------------------------------------ vectorized sampling

SEGMENT = Segment([0.0, 1.0, 2.0], [3.0, -1.0, 2.5], t0=1.0, speed=0.7, accel=0.4, yaw0=0.2, yaw1=-1.0)
SEGMENT_SHORT = Segment([0.0, 0.0, 0.0], [0.05, 0.0, 0.0], t0=0.5, speed=1.0, accel=0.5)
SEGMENT_ZERO = Segment([1.0, 2.0, 3.0], [1.0, 2.0, 3.0], t0=4.0, speed=1.0, accel=1.0, yaw1=0.5)
SAMPLED_CASES = {name: case for name, case in CASES.items() if name != "follower"} | {
    name: Case(lambda seg=seg: seg, lambda seg=seg: segment_breaks(seg))
    for name, seg in (("segment", SEGMENT), ("segment_short", SEGMENT_SHORT), ("segment_zero", SEGMENT_ZERO))
}


def assert_same_outputs(got: FlatOutput, want: FlatOutput, atol: float = 0.0) -> None:
    np.testing.assert_allclose(got.stack(), want.stack(), rtol=0, atol=atol)
    np.testing.assert_allclose(yaw_stack(got), yaw_stack(want), rtol=0, atol=atol)


@pytest.mark.parametrize("name", SAMPLED_CASES)
def test_sample_matches_update(name):
    case = SAMPLED_CASES[name]
    traj, ts = case.make(), np.array(sample_times(case.breaks()))  # includes each break and +-1 ms
    samples = traj.sample(ts)
    assert samples.derivs.shape == (len(ts), 5, 3) and samples.yaw.shape == (len(ts), 3) and len(samples) == len(ts)
    for i, t in enumerate(ts):
        assert_same_outputs(samples.at(i), traj.update(t), atol=1e-12)


@pytest.mark.parametrize("name", SAMPLED_CASES)
def test_sampled_equals_update_on_grid(name):
    case = SAMPLED_CASES[name]
    traj, breaks = case.make(), case.breaks()
    dt, t0 = 0.03, min(breaks) - 1.0
    steps = [*range(int((max(breaks) + 1.0 - t0) / dt)), 5, 3, 40]  # ends by jumping back
    want = {k: traj.update(t0 + k * dt) for k in steps}
    for chunk in (1, 7, None, 10_000):
        grid = Sampled(traj, dt, t0=t0, chunk=chunk)
        for k in steps:
            assert grid.time(k) == t0 + k * dt
            assert_same_outputs(grid.at(k), want[k])  # bit for bit


def test_flat_samples_at_and_validation():
    derivs = np.arange(30.0).reshape(2, 5, 3)
    samples = FlatSamples(derivs, (0.5, 0.0, 0.0))
    out = samples.at(1)
    assert vars(out).keys() == {f.name for f in fields(FlatOutput)} | {"_rows", "_yaw3"}
    assert_same_outputs(out, FlatOutput.from_stack(derivs[1], (0.5, 0.0, 0.0)))
    np.testing.assert_array_equal(out.stack(), derivs[1])  # the cached row is the sample
    np.testing.assert_array_equal(out.yaw3(), [0.5, 0.0, 0.0])
    np.testing.assert_array_equal(samples.yaw, [[0.5, 0.0, 0.0]] * 2)
    with pytest.raises(ValueError):
        out.pos[0] = 1.0  # views into the read-only samples
    derivs[0, 0, 0] = -1.0  # the caller's array stays writable
    with pytest.raises(ValueError):
        FlatSamples(np.zeros((2, 4, 3)))


def test_profiles_broadcast_over_arrays():
    """Array arguments give the scalar results, derivative order first: shape (5, *t.shape)."""
    taus = np.linspace(-0.5, 1.5, 21).reshape(3, 7)
    want = np.moveaxis([[smooth_step(tau) for tau in row] for row in taus], -1, 0)
    np.testing.assert_array_equal(smooth_step(taus), want)
    ts = np.linspace(0.0, 10.0, 12).reshape(4, 3)
    want = np.moveaxis([[ramped_progress(t, 2.0, 6.0, 1.5) for t in row] for row in ts], -1, 0)
    np.testing.assert_array_equal(ramped_progress(ts, 2.0, 6.0, 1.5), want)
