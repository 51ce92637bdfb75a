"""Simulated sensors: frames, noise statistics, read-out, schedule, delay, presets, seeds."""
import dataclasses
import math

import numpy as np
import pytest

from coax_model.airframe import NoiseModel, load_airframe
from coax_model.environment import isa_altitude_m, isa_pressure_pa
from coax_model.frames import Home, enu_to_ned, geodetic_to_ned
from coax_model.kinematics import euler_rate_matrix, rotation_zyx
from coax_model.samples import BaroSample, GpsSample, ImuSample, MagSample, ServoSample, TruthSample
from sitl.plant import Plant, PlantOptions
from sitl.sensors import PresetError, SchedulingError, SensorSuite, sensor_config, truth_from_plant
from sitl.sensors.noise import GaussMarkov
from tests.airframe_checks import BASE, assert_names_key_and_file

AF = load_airframe()
G = AF.environment.g
PAPER = sensor_config(AF, "paper")
HOME = Home()
RATE = 250


def truth(t, pos=(0.0, 0.0, 0.0), vel=(0.0, 0.0, 0.0), acc=(0.0, 0.0, 0.0), R=None,
          omega=(0.0, 0.0, 0.0), servo=(0.0, 0.0)):
    return TruthSample(t, np.array(pos, float), np.array(vel, float), np.array(acc, float),
                       np.eye(3) if R is None else R, np.array(omega, float), np.array(servo, float))


def run(suite, n_ticks, make=lambda t: truth(t)):
    """All samples of ticks 0 .. n_ticks - 1, grouped by type."""
    out = {}
    for k in range(n_ticks):
        for s in suite.update(make(k / RATE)):
            out.setdefault(type(s), []).append(s)
    return out


def _still(m: NoiseModel, white=0.0) -> NoiseModel:
    return dataclasses.replace(m, noise_density=white, random_walk=0.0, turn_on_sigma=0.0)


def noiseless(cfg, **white):
    """cfg with every error off but the white noise given as imu_accel/imu_gyro/mag (densities), baro (Pa)."""
    r = dataclasses.replace
    imu = r(cfg.imu, accel=_still(cfg.imu.accel, white.get("imu_accel", 0.0)),
            gyro=_still(cfg.imu.gyro, white.get("imu_gyro", 0.0)))
    gps = r(cfg.gps, pos_noise_h_m=0.0, pos_noise_v_m=0.0, vel_noise_mps=0.0,
            correlated_sigma_h_m=0.0, correlated_sigma_v_m=0.0)
    return r(cfg, imu=imu, baro=r(cfg.baro, noise_pa=white.get("baro", 0.0)),
             mag=r(cfg.mag, noise=_still(cfg.mag.noise, white.get("mag", 0.0))), gps=gps,
             servo=r(cfg.servo, noise_rad=0.0))


# ---------------------------------------------------------------- IMU

def test_at_rest_level_reads_minus_g_down_and_no_rate():
    suite = SensorSuite(PAPER, seed=1)
    acc, gyr, acc_bias, gyr_bias = [], [], [], []
    for k in range(5000):
        imu = suite.update(truth(k / RATE))[0]
        acc.append(imu.accel_frd)
        gyr.append(imu.gyro_frd)
        acc_bias.append(suite.imu.accel_bias_frd)
        gyr_bias.append(suite.imu.gyro_bias_frd)
    n = len(acc)
    sig_a = PAPER.imu.accel.noise_density * math.sqrt(RATE)
    sig_g = PAPER.imu.gyro.noise_density * math.sqrt(RATE)
    # readings minus the true bias average to the truth within 5 sigma of the mean
    np.testing.assert_allclose(np.mean(acc, 0) - np.mean(acc_bias, 0), [0, 0, -G],
                               atol=5 * sig_a / math.sqrt(n))
    np.testing.assert_allclose(np.mean(gyr, 0) - np.mean(gyr_bias, 0), 0.0, atol=5 * sig_g / math.sqrt(n))
    # and the bias itself is the Gazebo-sized one (turn-on 0.196 m/s^2, 0.0087 rad/s per axis)
    assert np.all(np.abs(np.mean(acc, 0) - [0, 0, -G]) < 5 * PAPER.imu.accel.turn_on_sigma)
    assert np.all(np.abs(np.mean(gyr, 0)) < 5 * PAPER.imu.gyro.turn_on_sigma)


def test_specific_force_and_rate_in_frd():
    suite = SensorSuite(noiseless(PAPER), seed=0)
    facing_north = rotation_zyx(0.0, 0.0, math.pi / 2)  # paper psi = pi/2 - MAVLink yaw
    cases = [  # (truth kwargs, accel_frd, gyro_frd)
        (dict(acc=(0, 0, -G)), [0, 0, 0], [0, 0, 0]),  # free fall reads nothing
        (dict(acc=(0, 1.0, 0), R=facing_north), [1.0, 0, -G], [0, 0, 0]),  # speeding up northwards
        (dict(R=rotation_zyx(0.3, 0.0, math.pi / 2)), [0, -G * math.sin(0.3), -G * math.cos(0.3)], [0, 0, 0]),
        (dict(omega=(0.1, 0.2, 0.3)), [0, 0, -G], [0.1, -0.2, -0.3]),  # FLU rates -> FRD
    ]
    acc_step, gyr_step = 9.80665 / 2048, math.radians(2000) / 32768
    for k, (kw, a, w) in enumerate(cases):
        imu = suite.update(truth(k / RATE, **kw))[0]
        np.testing.assert_allclose(imu.accel_frd, a, atol=acc_step / 2 + 1e-12)
        np.testing.assert_allclose(imu.gyro_frd, w, atol=gyr_step / 2 + 1e-12)


def test_white_noise_std_is_density_over_sqrt_dt():
    cfg = noiseless(PAPER, imu_accel=PAPER.imu.accel.noise_density, imu_gyro=PAPER.imu.gyro.noise_density,
                    mag=PAPER.mag.noise.noise_density, baro=1.0)
    got = run(SensorSuite(cfg, seed=3), 20000)
    acc = np.array([s.accel_frd for s in got[ImuSample]])
    gyr = np.array([s.gyro_frd for s in got[ImuSample]])
    mag = np.array([s.field_frd_gauss for s in got[MagSample]])
    baro = np.array([s.pressure_pa for s in got[BaroSample]])
    np.testing.assert_allclose(acc.std(0), PAPER.imu.accel.noise_density * math.sqrt(250), rtol=0.03)
    np.testing.assert_allclose(gyr.std(0), PAPER.imu.gyro.noise_density * math.sqrt(250), rtol=0.03)
    np.testing.assert_allclose(mag.std(0), PAPER.mag.noise.noise_density * math.sqrt(100), rtol=0.03)
    assert baro.std() == pytest.approx(1.0, rel=0.04)


def test_bias_random_walk_grows_like_sqrt_t():
    rw, tau, dt = 6e-3, 300.0, 1 / 250
    b = GaussMarkov.from_random_walk(rw, tau, (4000,), np.random.default_rng(5))
    std = {}
    for k in range(1, 2501):
        b.step(dt)
        if k in (625, 2500):
            std[k * dt] = b.x.std()
    for t, s in std.items():
        assert s == pytest.approx(rw * math.sqrt(tau / 2 * (1 - math.exp(-2 * t / tau))), rel=0.05)
        assert s == pytest.approx(rw * math.sqrt(t), rel=0.05)  # t << tau: a random walk
    assert std[10.0] / std[2.5] == pytest.approx(2.0, rel=0.06)


def test_quantisation_step_and_range_clamp():
    suite = SensorSuite(noiseless(PAPER), seed=0)
    a_step, w_step = 9.80665 / 2048, math.radians(2000) / 32768
    cases = [dict(acc=(0.3 * a_step, 0, 0), omega=(0.7 * w_step, 0, 0)),
             dict(acc=(300.0, 0, 0), omega=(50.0, 50.0, 0)),  # beyond +-16 g, +-2000 deg/s
             dict(acc=(-300.0, 0, 0), omega=(1.3 * w_step, 0, 0))]
    imus = [suite.update(truth(k / RATE, **kw))[0] for k, kw in enumerate(cases)]
    for imu in imus:
        assert np.all(np.abs(imu.accel_frd / a_step - np.rint(imu.accel_frd / a_step)) < 1e-9)
        assert np.all(np.abs(imu.gyro_frd / w_step - np.rint(imu.gyro_frd / w_step)) < 1e-9)
    assert imus[0].accel_frd[0] == 0.0 and imus[0].gyro_frd[0] == pytest.approx(w_step)
    assert imus[1].accel_frd[0] == pytest.approx(32767 * a_step)  # int16 top, 16 g - 1 LSB
    assert imus[1].gyro_frd[0] == pytest.approx(32767 * w_step)
    assert imus[1].gyro_frd[1] == pytest.approx(-32768 * w_step)  # FLU +50 -> FRD -50 rad/s, clamped
    assert imus[2].accel_frd[0] == pytest.approx(-16 * 9.80665)
    assert imus[2].gyro_frd[0] == pytest.approx(w_step)


# ---------------------------------------------------------------- barometer

def test_baro_at_home_altitude_with_noise_and_drift():
    got = run(SensorSuite(PAPER, seed=2), 10000, lambda t: truth(t, pos=(0, 0, 2.0)))[BaroSample]
    p = np.array([s.pressure_pa for s in got])
    assert p.mean() == pytest.approx(isa_pressure_pa(490.0), abs=5 / math.sqrt(len(p)))
    assert p.std() == pytest.approx(1.0, rel=0.1)
    for s in got:
        assert s.pressure_alt_m == pytest.approx(isa_altitude_m(s.pressure_pa), abs=1e-9)
        assert s.temperature_c == pytest.approx(15.0 - 0.0065 * 490.0)
    assert np.mean([s.pressure_alt_m for s in got]) == pytest.approx(490.0, abs=0.01)

    drift = dataclasses.replace(PAPER.baro, noise_pa=0.0, drift_pa_per_s=0.5)
    drifting = dataclasses.replace(PAPER, baro=drift)
    last = run(SensorSuite(drifting, seed=2), 2501)[BaroSample][-1]
    assert last.t == 10.0 and last.pressure_pa == pytest.approx(isa_pressure_pa(488.0) + 5.0)


# ---------------------------------------------------------------- magnetometer

def _field(cfg, R):
    return SensorSuite(cfg, seed=0).update(truth(0.0, R=R))[3].field_frd_gauss


def test_mag_field_strength_and_inclination():
    b = _field(noiseless(PAPER), np.eye(3))
    assert np.linalg.norm(b) == pytest.approx(PAPER.mag.strength_gauss)
    assert math.degrees(math.atan2(b[2], math.hypot(b[0], b[1]))) == pytest.approx(63.14)
    tilted = _field(noiseless(PAPER), rotation_zyx(0.4, -0.2, 1.0))
    assert np.linalg.norm(tilted) == pytest.approx(PAPER.mag.strength_gauss)


@pytest.mark.parametrize("yaw_deg", [0.0, 90.0, 180.0, -90.0, 37.0])
def test_yawing_rotates_the_horizontal_field_in_frd(yaw_deg):
    cfg = noiseless(PAPER)
    decl, inc, F = (math.radians(cfg.mag.declination_deg), math.radians(cfg.mag.inclination_deg),
                    cfg.mag.strength_gauss)
    H = F * math.cos(inc)
    b = _field(cfg, rotation_zyx(0.0, 0.0, math.pi / 2 - math.radians(yaw_deg)))
    yaw = math.radians(yaw_deg)
    np.testing.assert_allclose(b, [H * math.cos(decl - yaw), H * math.sin(decl - yaw), F * math.sin(inc)],
                               atol=1e-12)
    heading = math.degrees(math.atan2(-b[1], b[0]) + decl)
    assert (heading - yaw_deg + 180) % 360 - 180 == pytest.approx(0.0, abs=1e-9)
    if yaw_deg == 90.0:  # facing east: forward sees the east component, right sees minus north
        assert b[0] == pytest.approx(H * math.sin(decl)) and b[1] == pytest.approx(-H * math.cos(decl))


# ---------------------------------------------------------------- GPS

def _moving(t):
    return truth(t, pos=(math.sin(t), 0.5 * t * t, 1.0 + 0.2 * t), vel=(math.cos(t), t, 0.2))


def test_gps_fix_is_truth_one_delay_earlier():
    got = run(SensorSuite(noiseless(PAPER), seed=0), 3 * RATE, _moving)[GpsSample]
    assert got[0].t == pytest.approx(0.2)  # ticks 0 and 0.1 s come before the first 120 ms of history
    for s in got:
        then = _moving(s.t - 0.12)
        ned = geodetic_to_ned(s.lat_deg, s.lon_deg, s.alt_m, HOME)
        np.testing.assert_allclose(ned, enu_to_ned(then.pos_w), atol=1e-6)
        np.testing.assert_allclose(s.vel_ned, enu_to_ned(then.vel_w), atol=1e-12)
        assert (s.fix_type, s.satellites, s.eph_m, s.epv_m) == (3, 10, 0.0, 0.0)
    paper = run(SensorSuite(PAPER, seed=0), 60)[GpsSample][0]
    assert (paper.eph_m, paper.epv_m) == (0.3, 0.5)


def test_gps_lat_lon_scale_is_wgs84():
    a, f = 6378137.0, 1 / 298.257223563
    e2 = f * (2 - f)
    phi = math.radians(HOME.lat_deg)
    h = HOME.alt_m + 10.0  # the arcs are at this height above the ellipsoid
    M = a * (1 - e2) / (1 - e2 * math.sin(phi) ** 2) ** 1.5 + h  # meridian radius
    N = a / math.sqrt(1 - e2 * math.sin(phi) ** 2) + h  # prime-vertical radius

    def fix_at(pos_w):
        return run(SensorSuite(noiseless(PAPER), seed=0), 60, lambda t: truth(t, pos=pos_w))[GpsSample][-1]
    north, east = fix_at((0.0, 200.0, 10.0)), fix_at((100.0, 0.0, 10.0))
    assert north.lat_deg - HOME.lat_deg == pytest.approx(math.degrees(200.0 / M), rel=1e-5)
    assert north.lon_deg == pytest.approx(HOME.lon_deg, abs=1e-12)
    assert east.lon_deg - HOME.lon_deg == pytest.approx(math.degrees(100.0 / (N * math.cos(phi))), rel=1e-5)
    assert east.lat_deg == pytest.approx(HOME.lat_deg, abs=1e-6)  # (the parallel curves away by ~1e-8 deg)
    assert north.alt_m == pytest.approx(HOME.alt_m + 10.0, abs=1e-2)


def test_gauss_markov_correlation_time():
    tau, dt = 5.0, 0.1
    gm = GaussMarkov(1.0, tau, (400,), np.random.default_rng(11), stationary=True)
    x = np.array([gm.step(dt).copy() for _ in range(1000)])
    assert x.std() == pytest.approx(1.0, rel=0.03)
    for lag_s in (tau, 2 * tau):
        L = round(lag_s / dt)
        r = np.mean(x[:-L] * x[L:]) / np.mean(x * x)
        assert r == pytest.approx(math.exp(-lag_s / tau), abs=0.04)


# ---------------------------------------------------------------- presets

def test_presets_differ_only_by_the_correlated_gps_error():
    gz = sensor_config(AF, "px4-gazebo")
    assert (PAPER.preset, gz.preset) == ("paper", "px4-gazebo")
    assert (PAPER.gps.correlated_sigma_h_m, PAPER.gps.correlated_sigma_v_m) == (0.0, 0.0)
    g = gz.gps
    assert (g.correlated_sigma_h_m, g.correlated_sigma_v_m, g.correlated_tau_s) == (0.7, 1.0, 5.0)
    assert (PAPER.imu, PAPER.baro, PAPER.mag, PAPER.servo) == (gz.imu, gz.baro, gz.mag, gz.servo)
    assert PAPER.g == gz.g == G
    with pytest.raises(PresetError, match="unknown sensor preset 'gazebo'.*paper, px4-gazebo"):
        sensor_config(AF, "gazebo")

    a, b = SensorSuite(PAPER, seed=4), SensorSuite(gz, seed=4)
    err_a, diff, correlated = [], [], []
    for k in range(40 * RATE):
        sa, sb = a.update(truth(k / RATE)), b.update(truth(k / RATE))
        assert np.array_equal(sa[0].accel_frd, sb[0].accel_frd)  # same IMU stream
        if isinstance(sa[-1], GpsSample):
            na = geodetic_to_ned(sa[-1].lat_deg, sa[-1].lon_deg, sa[-1].alt_m, HOME)
            nb = geodetic_to_ned(sb[-1].lat_deg, sb[-1].lon_deg, sb[-1].alt_m, HOME)
            err_a.append(na)
            diff.append(nb - na)
            correlated.append(b.gps.correlated_error_ned.copy())
            assert (sa[-1].eph_m, sb[-1].eph_m) == (0.3, pytest.approx(math.hypot(0.3, 0.7)))
    err_a, diff = np.array(err_a), np.array(diff)
    np.testing.assert_allclose(err_a.std(0), [0.3, 0.3, 0.5], rtol=0.15)
    np.testing.assert_allclose(diff, correlated, atol=1e-6)  # the white part is the same draw
    assert np.all(np.abs(diff).max(0) > 0.2)
    lag1 = np.mean(diff[:-1] * diff[1:]) / np.mean(diff * diff)
    assert lag1 == pytest.approx(math.exp(-0.1 / 5.0), abs=0.03)


# ---------------------------------------------------------------- seeds, schedule

def test_same_seed_is_bit_identical_and_seeds_differ():
    def stream(seed):
        suite = SensorSuite(sensor_config(AF, "px4-gazebo"), seed)
        samples = [x for k in range(300) for x in suite.update(_moving(k / RATE))]
        return [(type(x), np.hstack([np.asarray(v, float) for v in dataclasses.astuple(x)]))
                for x in samples]
    a, b, c = stream(9), stream(9), stream(10)
    assert [k for k, _ in a] == [k for k, _ in b] == [k for k, _ in c]
    assert all(np.array_equal(x, y) for (_, x), (_, y) in zip(a, b, strict=False))
    for kind in (ImuSample, BaroSample, MagSample, GpsSample):  # (encoder steps may hide the noise)
        assert not any(np.array_equal(x, y) for (k, x), (_, y) in zip(a, c, strict=False) if k is kind)


def test_rates_per_second_and_tick_schedule():
    suite = SensorSuite(PAPER, seed=0)
    counts = [{}, {}, {}]
    mag_ticks = []
    for i in range(3 * 1000):  # called at a 1 kHz physics rate: between ticks nothing is due
        t = i / 1000
        for s in suite.update(truth(t)):
            counts[int(t)][type(s)] = counts[int(t)].get(type(s), 0) + 1
            if isinstance(s, MagSample):
                mag_ticks.append(round(s.t * RATE))
    want = {ImuSample: 250, ServoSample: 250, BaroSample: 50, MagSample: 100, GpsSample: 10}
    assert counts[1] == want and counts[2] == want
    assert counts[0] == {**want, GpsSample: 8}  # 0.2 .. 0.9 s: the first 120 ms have no fix
    assert set(np.diff(mag_ticks)) == {2, 3}  # 100 Hz on 250 Hz ticks

    five = dataclasses.replace(PAPER, gps=dataclasses.replace(PAPER.gps, rate_hz=5.0))
    got = run(SensorSuite(five, seed=0), 2 * RATE)[GpsSample]
    assert [s.t for s in got] == [0.2, 0.4, 0.6, 0.8, 1.0, 1.2, 1.4, 1.6, 1.8]


def test_skipped_tick_or_time_going_back_raises():
    suite = SensorSuite(PAPER, seed=0)
    suite.update(truth(0.0))
    suite.update(truth(1 / RATE))
    assert suite.update(truth(1 / RATE)) == []  # the same tick again: nothing new
    with pytest.raises(SchedulingError, match="tick 2"):
        suite.update(truth(3 / RATE))
    with pytest.raises(SchedulingError, match="skipped"):
        suite.update(truth(2.5 / RATE))
    with pytest.raises(SchedulingError):
        suite.update(truth(0.0))


# ---------------------------------------------------------------- truth from the plant

def test_truth_from_plant_and_free_fall_reads_zero():
    x0 = np.zeros(18)
    x0[:8] = [1.0, 2.0, 3.0, 0.1, 0.2, 0.3, 0.05, -0.04]
    x0[8:16] = [0.5, -0.2, 0.1, 0.3, -0.1, 0.2, 0.0, 0.0]
    plant = Plant(AF, PlantOptions(ground=False), x0=x0)
    tr = truth_from_plant(plant)
    qdd = plant.derivative()[8:16]
    np.testing.assert_array_equal(tr.pos_w, x0[:3])
    np.testing.assert_array_equal(tr.vel_w, x0[8:11])
    np.testing.assert_array_equal(tr.acc_w, qdd[:3])
    np.testing.assert_allclose(tr.R_wb, rotation_zyx(0.1, 0.2, 0.3))
    np.testing.assert_allclose(tr.omega_b, euler_rate_matrix(0.1, 0.2) @ x0[11:14])
    np.testing.assert_array_equal(tr.servo, [0.05, -0.04])
    plant.step([0, 0, 0, 0])
    assert tr.pos_w[0] == 1.0  # a copy, not a view of the plant's state

    at_rest = Plant(AF, PlantOptions(ground=False))  # rotors off, no ground: free fall
    imu = SensorSuite(noiseless(PAPER), seed=0).update(truth_from_plant(at_rest))[0]
    np.testing.assert_allclose(imu.accel_frd, 0.0, atol=1e-9)


# ---------------------------------------------------------------- airframe [sensors]



@pytest.mark.parametrize("edit, key", [
    (lambda s: s.replace("noise_density = 1.86e-3", "noise_density = -1.8e-3"),
     "sensors.imu.accel.noise_density"),
    (lambda s: s.replace("rate_hz = 50.0", "rate_hz = 300.0"), "sensors.baro.rate_hz"),
    (lambda s: s.replace("rate_hz = 10.0", "rate_hz = 7.5"), "sensors.gps.rate_hz"),
    (lambda s: s.replace("delay_s = 0.12", "delay_s = 0.121"), "sensors.gps.delay_s"),
    (lambda s: s.replace("adc_bits = 16", "adc_bits = 16.0"), "sensors.imu.adc_bits"),
    (lambda s: s.replace("inclination_deg = 63.14", "inclination_deg = 93.0"), "sensors.mag.inclination_deg"),
    (lambda s: s.replace("bias_tau = 600.0", "bias_tau = 0.0"), "sensors.mag.noise.bias_tau"),
    (lambda s: s.replace("satellites = 10", "sats = 10"), "sensors.gps.sats"),
    (lambda s: s.split("[sensors.servo]")[0], "sensors.servo"),
])
def test_broken_sensors_section_names_key_and_file(tmp_path, edit, key):
    assert_names_key_and_file(tmp_path, edit(BASE), key + "'")
