"""The wind (sitl/wind.py): Dryden statistics against MIL-F-8785C, seeding, the 1-cosine gust,
NED in / W out, the core's per-tick air velocity, the flags and the logs."""
from __future__ import annotations

import math

import numpy as np
import pytest

from coax_model.airframe import load_airframe
from sitl.cli import main as sitl_main
from sitl.cli import wind_argv
from sitl.core import SimulatorCore
from sitl.truth_log import TRUTH_FILE, TruthLog, read_truth
from sitl.wind import KNOT, Dryden, Gust, SteadyWind, Turbulence, WindConfig, WindField, parse_gust, parse_wind

AF = load_airframe(None)


def test_dryden_has_the_mil_spec_sigmas_and_correlation_times():
    """sigma_w = 0.1 W20 (30 kt), sigma_u = sigma_w / (0.177 + 0.000823 h)^0.4 at 10 ft; over a
    long seeded run each axis's standard deviation is within 10 %, and u's autocorrelation at
    T_u = L_u / V is e^-1 (a first-order process)."""
    tb = Turbulence("moderate")
    su, sv, sw = tb.sigma_mps
    assert sw == pytest.approx(0.1 * 30 * KNOT)
    assert su == sv == pytest.approx(sw / (0.177 + 0.000823 * 10) ** 0.4)
    assert tb.length_m[2] == pytest.approx(3.048) and tb.length_m[0] == pytest.approx(3.048 / (0.177 + 0.00823) ** 1.2)
    dt = 0.02
    d = Dryden(tb, 10.0, dt, np.random.default_rng(4))
    y = np.array([d.step() for _ in range(60_000)])  # 1200 s: > 500 T_u
    np.testing.assert_allclose(y.std(axis=0), tb.sigma_mps, rtol=0.10)
    u = y[:, 0] - y[:, 0].mean()
    lag = round(d.time_constants_s[0] / dt)
    assert np.mean(u[:-lag] * u[lag:]) / u.var() == pytest.approx(math.exp(-1.0), abs=0.05)


def test_same_seed_same_wind_other_seed_differs():
    cfg = WindConfig(SteadyWind((3.0, 0.0, 0.0)), turbulence=Turbulence("light"))

    def series(seed: int) -> np.ndarray:
        f = WindField(cfg, 0.004, np.random.default_rng(seed))
        return np.array([f.velocity_ned(k * 0.004, 2.0) for k in range(500)])
    np.testing.assert_array_equal(series(1), series(1))
    assert np.abs(series(1) - series(2)).max() > 0.01


def test_gust_is_one_minus_cosine_peaking_at_mid_duration():
    g = Gust(10.0, 2.0, (0.0, 4.0, -1.0))
    assert np.array_equal(g.velocity_ned(9.999), np.zeros(3)) and np.array_equal(g.velocity_ned(12.0), np.zeros(3))
    np.testing.assert_allclose(g.velocity_ned(11.0), [0.0, 4.0, -1.0])
    np.testing.assert_allclose(g.velocity_ned(10.5), [0.0, 2.0, -0.5])  # (1 - cos(pi/2)) / 2 = 1/2
    t = np.linspace(10.0, 11.999, 200)
    east = np.array([g.velocity_ned(x)[1] for x in t])
    assert np.all(np.diff(east[t < 11.0]) > 0) and np.all(np.diff(east[t > 11.0]) < 0)


def test_height_profile_scales_the_horizontal_wind():
    from sitl.wind import HeightProfile
    f = WindField(WindConfig(SteadyWind((7.0, 0.0, 1.0)), profile=HeightProfile(10.0, 1 / 7)), 0.004,
                  np.random.default_rng(0))
    np.testing.assert_allclose(f.velocity_ned(0.0, 10.0), [7.0, 0.0, 1.0])
    np.testing.assert_allclose(f.velocity_ned(0.0, 1.0), [7.0 * 0.1 ** (1 / 7), 0.0, 1.0])
    np.testing.assert_allclose(f.velocity_ned(0.0, -5.0), f.velocity_ned(0.0, 0.1))  # clamped at h_min


def test_a_north_wind_is_plus_y_in_w_and_set_on_the_plant_every_tick():
    core = SimulatorCore(AF, seed=0, wind=WindConfig(SteadyWind((5.0, 0.0, 0.0)), gusts=(Gust(0.01, 0.02, (0, 0, 2)),)))
    seen = []
    for _ in range(10):
        core.sensor_step()
        seen.append(core.plant.air_velocity_w)
        np.testing.assert_array_equal(core.wind_w, seen[-1])
        core.apply(np.zeros(4), False)
        core.advance()
    np.testing.assert_allclose(seen[0], [0.0, 5.0, 0.0])  # north = +y of W
    np.testing.assert_allclose(seen[5], [0.0, 5.0, -2.0])  # t = 0.02 s: the gust's peak, 2 m/s down = -z
    assert core.airspeed == pytest.approx(np.linalg.norm(core.plant.qd[:3] - core.wind_w))


def test_turbulence_draws_nothing_from_the_sensors_streams():
    """Same seed, with and without turbulence, at rest: the first tick's gyro, baro and mag
    samples (what the air's drag does not change) are equal, so the sensors drew the same numbers
    (the specific force differs: the drag acts on the vehicle at rest)."""
    windy_cfg = WindConfig(turbulence=Turbulence("severe"))
    calm, windy = SimulatorCore(AF, seed=7), SimulatorCore(AF, seed=7, wind=windy_cfg)
    (imu_a, _, *rest_a), (imu_b, _, *rest_b) = calm.sensor_step()[0], windy.sensor_step()[0]
    np.testing.assert_array_equal(imu_a.gyro_frd, imu_b.gyro_frd)
    assert repr(rest_a) == repr(rest_b)
    assert np.abs(windy.wind_w).max() > 0.0


def test_still_air_core_never_sets_the_air_velocity():
    core = SimulatorCore(AF, seed=0)
    core.sensor_step()
    assert core.wind is None and np.array_equal(core.plant.air_velocity_w, np.zeros(3))


def test_truth_log_records_the_wind_and_airspeed(tmp_path):
    core = SimulatorCore(AF, seed=2, wind=WindConfig(SteadyWind((1.0, 2.0, 0.5)), turbulence=Turbulence("light")))
    want = []
    with TruthLog(tmp_path / TRUTH_FILE) as log:
        for _ in range(20):
            core.sensor_step()
            log.record(core)
            want.append([*core.wind_w, core.airspeed])
            core.apply(np.zeros(4), False)
            core.advance()
    got = read_truth(tmp_path / TRUTH_FILE)
    np.testing.assert_array_equal(np.column_stack([got.wind, got.airspeed]), want)


def test_wind_argv_round_trips_through_the_flags():
    import argparse

    from sitl.cli import add_wind_flags, wind_flags
    cfg = WindConfig(SteadyWind((-5.0, 0.1, 0.0)), turbulence=Turbulence("moderate"),
                     gusts=(Gust(1.5, 2.0, (0.0, -4.0, 0.3)), Gust(8.0, 1.0, (1.0, 0.0, 0.0))))
    p = argparse.ArgumentParser()
    add_wind_flags(p)
    assert wind_flags(p.parse_args(wind_argv(cfg))) == cfg
    assert wind_flags(p.parse_args([])) is None and wind_argv(None) == []


@pytest.mark.parametrize(("argv", "says"), [
    (["--wind", "5,0"], "--wind '5,0': expected N,E,D"),
    (["--wind=5,x,0"], "--wind '5,x,0': expected N,E,D"),
    (["--wind=99,0,0"], "within +-40"),
    (["--gust", "1,2,3"], "--gust '1,2,3': expected T,DUR,N,E,D"),
    (["--gust", "1,0,0,3,0"], "gust duration 0.0 s"),
    (["--gust=-1,2,0,3,0"], "gust start -1.0 s"),
])
def test_bad_wind_flags_are_one_line_and_exit_2(argv, says, capsys):
    assert sitl_main(["serve", "--instance", "97", *argv]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and says in err, err
    from coax_sim.cli import main as sim_main
    assert sim_main(["fly", "hover", *argv]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and says in err, err


@pytest.mark.parametrize(("argv", "says"), [
    (["--wind-dir", "90"], "--wind-dir needs --wind-speed"),
    (["--wind=1,0,0", "--wind-speed", "3"], "--wind and --wind-speed both set the steady wind"),
    (["--wind-speed=-1"], "--wind-speed -1.0: must be finite and >= 0"),
    (["--wind-speed", "nan"], "--wind-speed nan: must be finite"),
    (["--wind-speed", "3", "--wind-dir", "inf"], "--wind-dir inf: must be finite"),
    (["--wind-speed", "50"], "within +-40"),
])
def test_bad_wind_speed_and_direction_are_one_line_and_exit_2(argv, says, capsys):
    """coax-sitl serve, coax-sim fly and coax-sim run (before any process starts)."""
    from coax_sim.cli import main as sim_main
    for run in (lambda: sitl_main(["serve", "--instance", "97", *argv]), lambda: sim_main(["fly", "hover", *argv]),
                lambda: sim_main(["run", "--instance", "97", *argv])):
        assert run() == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and says in err, err


@pytest.mark.parametrize(("speed", "direction", "ned"), [
    ("5", None, (-5.0, 0.0, 0.0)),  # from the north (the default): air moving south
    ("5", "90", (0.0, -5.0, 0.0)),  # from the east: moving west
    ("4", "225", (2.0 * 2**0.5, 2.0 * 2**0.5, 0.0)),  # from the south-west: moving north-east
    ("0", "30", (0.0, 0.0, 0.0)),
])
def test_wind_speed_and_direction_are_ardupilots_sim_wind_spd_and_dir(speed, direction, ned):
    """DIR is where the wind comes FROM, clockwise from north: the air's NED velocity is
    (-S cos DIR, -S sin DIR, 0). The serve core flies it, and wind_argv hands it on as --wind
    (split mode, coax-sim run)."""
    import argparse

    from sitl.cli import add_wind_flags, build_core, build_parser, wind_flags
    argv = ["--wind-speed", speed, *(["--wind-dir", direction] if direction else [])]
    p = argparse.ArgumentParser()
    add_wind_flags(p)
    cfg = wind_flags(p.parse_args(argv))
    assert cfg is not None
    np.testing.assert_allclose(cfg.steady.ned_mps, ned, atol=1e-12)
    assert wind_flags(p.parse_args(wind_argv(cfg))) == cfg
    core = build_core(AF, build_parser().parse_args(["serve", *argv]), [])
    assert core.wind == cfg


def test_parsers_read_ned():
    assert parse_wind("5,0,0").ned_mps == (5.0, 0.0, 0.0)
    assert parse_gust("10,2,0,4,0") == Gust(10.0, 2.0, (0.0, 4.0, 0.0))


def test_a_windy_flight_logs_coax_wind_and_draws_it(tmp_path):
    """In process, 5 m/s north wind: each step's wind in the data, the settings in the metrics,
    the ULog's coax_wind read back in W, and the wind figure."""
    from autopilot.logger.flight_ulog import read_flight, write_flight
    from coax_sim import plots
    from coax_sim.runner import fly
    cfg = WindConfig(SteadyWind((5.0, 0.0, 0.0)))
    result = fly("hover", plant_airframe=AF, wind=cfg, max_time_s=0.5)
    assert result.metrics["wind"] == {"ned_mps": [5.0, 0.0, 0.0]}
    np.testing.assert_array_equal(result.data.wind, np.tile([0.0, 5.0, 0.0], (len(result.data.t), 1)))
    write_flight(result.data, tmp_path / "flight.ulg", {}, {"scenario": "hover"}, airframe=AF)
    back = read_flight(tmp_path / "flight.ulg")
    np.testing.assert_allclose(back.wind, result.data.wind)
    np.testing.assert_allclose(back.airspeed, result.data.airspeed)
    assert "wind" in plots.figures(back, plots.Limits(back.tau_max, back.w_max))
    calm = fly("hover", plant_airframe=AF, max_time_s=0.5)
    assert "wind" not in calm.metrics and calm.data.wind.shape == (0, 3)
