"""The sim clock, deadlines and progress lines of the ground-station scripts (no MAVSDK link)."""
import math

import pytest
from mavsdk.asyncio.plugins.telemetry import FlightMode, Health, LandedState

from gcs_scripts import common
from gcs_scripts.common import SimClock, State, budget, format_progress, health_problems
from gcs_scripts.geometry import HelixPath, Waypoint
from gcs_scripts.offboard_helix import next_tick, setpoint


class Wall:
    """A settable wall clock (s)."""
    def __init__(self):
        self.t = 100.0

    def __call__(self):
        return self.t


def run_sim(clock, wall, sim_rate, wall_s, step=0.05):
    """Advance wall by wall_s, sim time at sim_rate sim s per wall s, in steps."""
    for _ in range(round(wall_s / step)):
        wall.t += step
        clock.update(round((clock.now + sim_rate * step) * 1e6))


def started_clock():
    wall = Wall()
    clock = SimClock(wall)
    clock.update(3_000_000)
    return clock, wall


def test_clock_follows_timestamps_and_never_runs_backwards():
    wall = Wall()
    clock = SimClock(wall)
    assert clock.now is None
    with pytest.raises(RuntimeError):
        clock.deadline(1.0, "x")
    clock.update(12_345_000)
    assert clock.now == pytest.approx(12.345)
    wall.t = 101.0
    clock.update(12_000_000)  # an older sample: ignored, and not an advance
    assert (clock.now, clock.advanced_wall) == (pytest.approx(12.345), 100.0)
    clock.update(12_400_000)
    assert (clock.now, clock.advanced_wall) == (pytest.approx(12.4), 101.0)


def test_deadline_counts_sim_time_at_speed_factor_10():
    clock, wall = started_clock()
    d = clock.deadline(200.0, "fly")
    run_sim(clock, wall, sim_rate=10.0, wall_s=19.9)
    assert d.expired() is None  # 199 s sim after 19.9 s wall
    run_sim(clock, wall, sim_rate=10.0, wall_s=0.2)
    assert d.expired() == "fly: not done within 200 s sim"


def test_short_deadline_waits_at_least_min_wall():
    clock, wall = started_clock()
    d = clock.deadline(5.0, "arm")
    run_sim(clock, wall, sim_rate=10.0, wall_s=common.MIN_WALL_S - 1.0)
    assert clock.now - 3.0 > 5.0 and d.expired() is None
    run_sim(clock, wall, sim_rate=10.0, wall_s=1.05)
    assert d.expired().startswith("arm: not done")


def test_backstop_ends_a_wait_on_a_very_slow_simulator():
    clock, wall = started_clock()
    d = clock.deadline(100.0, "hold")
    backstop = common.backstop_wall_s(100.0)
    assert backstop == common.WALL_PER_SIM_S * 100.0 + common.WALL_MARGIN_S
    run_sim(clock, wall, sim_rate=0.1, wall_s=backstop - 0.5)
    assert d.expired() is None
    run_sim(clock, wall, sim_rate=0.1, wall_s=1.0)
    assert "wall-clock backstop of 160 s passed" in d.expired()


def test_frozen_sim_time_ends_a_wait():
    clock, wall = started_clock()
    d = clock.deadline(1000.0, "climb")
    wall.t += common.STALL_WALL_S - 0.1
    assert d.expired() is None
    wall.t += 0.2
    assert d.expired() == f"climb: sim time stuck at 3.0 s for {common.STALL_WALL_S:g} s wall (simulator or link dead?)"


def test_budget_doubles_the_expected_time_plus_a_margin():
    assert budget(10.0) == 2 * 10.0 + 30.0
    assert budget(0.0) == common.BUDGET_MARGIN_S


def test_next_tick_is_strictly_later_and_skips_missed_ticks():
    assert next_tick(10.0, 10.0, 0.05) == pytest.approx(10.05)
    assert next_tick(10.0, 10.12, 0.05) == pytest.approx(10.15)
    assert next_tick(10.0, 10.5, 0.05) == pytest.approx(10.55)


def test_offboard_setpoint_is_ned_with_the_path_velocity_and_holds_the_end():
    h = HelixPath(radius=2.0, turns=0.25, climb=1.0, start=Waypoint(0.0, 0.0, 2.0))
    sp, vel, acc = setpoint(h, 0.0, 10.0, 45.0)
    assert (sp.north_m, sp.east_m, sp.down_m, sp.yaw_deg) == pytest.approx((0.0, 0.0, -2.0, 45.0))
    # at the start the circle heads north (counter-clockwise about a centre to the west), climbing
    speed = h.length / 10.0
    assert math.hypot(vel.north_m_s, vel.east_m_s, vel.down_m_s) == pytest.approx(speed, rel=1e-3)
    assert vel.north_m_s > 0 and abs(vel.east_m_s) < 1e-3 * speed and vel.down_m_s == pytest.approx(-0.1, rel=1e-3)
    for elapsed in (10.0, 13.0):
        sp, vel, acc = setpoint(h, elapsed, 10.0, 45.0)
        assert (sp.north_m, sp.east_m, sp.down_m) == pytest.approx((2.0, -2.0, -3.0))
        assert (vel.north_m_s, vel.east_m_s, vel.down_m_s) == (0.0, 0.0, 0.0)
    _, _, acc = setpoint(h, 5.0, 10.0, 45.0)  # mid-way: centripetal, towards the centre, v^2 / r
    v_h = 2 * math.pi * 2.0 * 0.25 / 10.0
    assert math.hypot(acc.north_m_s2, acc.east_m_s2) == pytest.approx(v_h**2 / 2.0, rel=1e-3)
    assert acc.down_m_s2 == pytest.approx(0.0, abs=1e-6)


def test_health_problems_name_the_missing_checks():
    assert health_problems(None) == ["no health report"]
    assert health_problems(Health(is_global_position_ok=True, is_home_position_ok=False, is_armable=False)) == [
        "home", "armable"]
    assert health_problems(Health(is_global_position_ok=True, is_home_position_ok=True, is_armable=True)) == []


def test_progress_line_shows_time_mode_position_altitude_and_mission():
    ok = Health(is_global_position_ok=True, is_home_position_ok=True, is_armable=True)
    s = State(armed=True, in_air=True, mode=FlightMode.MISSION, ned=(1.0, -0.5, -2.0), alt=2.0, health=ok,
              mission=(3, 28))
    assert format_progress(12.34, s) == ("t=   12.3 s | MISSION | armed | in air | NED  +1.00  -0.50  -2.00 m"
                                         " | alt  2.00 m | item 3/28")
    s = State(landed=LandedState.ON_GROUND, armed=False, alt=math.nan)
    line = format_progress(None, s)
    assert line.startswith("t=    -- s | UNKNOWN | disarmed | on ground | NED --")
    assert line.endswith("not ok: no health report")
