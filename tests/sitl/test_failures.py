"""Failure injection on the simulator side (sitl.failures, sitl.fault_schedule, SimulatorCore)."""
import numpy as np
import pytest

from coax_model.airframe import load_airframe
from coax_model.dynamics import hover_input
from coax_model.samples import BaroSample, BatterySample, GpsSample, ImuSample, MagSample
from sitl import failures as F
from sitl.core import SimulatorCore
from sitl.fault_schedule import Fault, parse_fault, parse_faults

AF = load_airframe()
HOVER = np.asarray(hover_input(AF), float)


def fly(core, seconds, cmd=HOVER, armed=True):
    """All samples of `seconds` of flight at cmd."""
    out = []
    for _ in range(round(seconds * core.rate_hz)):
        samples, _ = core.sensor_step(want_truth=False)
        out += samples
        core.apply(cmd, armed)
        core.advance()
    return out


def of(samples, cls, after=-1.0):
    return [s for s in samples if isinstance(s, cls) and s.t >= after]


def test_no_failure_is_bit_identical_and_ok_clears():
    a, b = SimulatorCore(AF, seed=3), SimulatorCore(AF, seed=3)
    b.schedule([Fault(0.1, F.GPS, F.OFF, 1), Fault(0.1, F.GPS, F.OK, 1)])  # on and off in one tick
    sa, sb = fly(a, 1.0), fly(b, 1.0)
    assert len(sa) == len(sb)
    for x, y in zip(sa, sb, strict=True):
        assert type(x) is type(y) and repr(x) == repr(y)
    assert np.array_equal(a.state, b.state) and b.failures.active() == []


def test_gps_off_then_ok():
    core = SimulatorCore(AF, seed=1)
    core.schedule(parse_faults(["t=2:gps:ok", "t=1:gps:off"]))
    s = fly(core, 3.0)
    assert of(s, GpsSample) and not [g for g in of(s, GpsSample, 1.0) if g.t < 2.0]
    assert of(s, GpsSample, 2.0)


def test_stuck_gyro_repeats_the_last_sample():
    core = SimulatorCore(AF, seed=1)
    fly(core, 0.5)
    assert core.inject(F.GYRO, F.STUCK, 0) is None
    imu = of(fly(core, 0.5), ImuSample)
    assert len({tuple(s.gyro_frd) for s in imu}) == 1 and len({tuple(s.accel_frd) for s in imu}) > 1


@pytest.mark.parametrize("unit", [F.GYRO, F.ACCEL, F.MAG, F.BARO])
def test_garbage_within_range(unit):
    core = SimulatorCore(AF, seed=1)
    core.inject(unit, F.GARBAGE, 1)
    s = fly(core, 0.5)
    imu = core.sensor_config.imu
    if unit == F.GYRO:
        v, r = np.array([x.gyro_frd for x in of(s, ImuSample)]), np.radians(imu.gyro_range_dps)
    elif unit == F.ACCEL:
        v, r = np.array([x.accel_frd for x in of(s, ImuSample)]), imu.accel_range_g * 9.80665
    elif unit == F.MAG:
        v, r = np.array([x.field_frd_gauss for x in of(s, MagSample)]), F.MAG_RANGE_GAUSS
    else:
        p = np.array([x.pressure_pa for x in of(s, BaroSample)])
        assert np.all((p >= F.BARO_RANGE_PA[0]) & (p <= F.BARO_RANGE_PA[1])) and p.std() > 1e4
        return
    assert np.all(np.abs(v) <= r) and v.std() > r / 4  # uniform over +-r: std r / sqrt(3)


def test_intermittent_drops_about_half_seeded():
    counts = []
    for _ in range(2):
        core = SimulatorCore(AF, seed=5)
        core.inject(F.BARO, F.INTERMITTENT, 1)
        counts.append(len(of(fly(core, 4.0), BaroSample)))
    rate = int(core.sensor_config.baro.rate_hz)
    assert counts[0] == counts[1]  # seeded: the exact count repeats
    assert abs(counts[0] - 2 * rate) < 4 * np.sqrt(rate)  # 4 rate samples, p = 0.5
    n_gyro = sum(np.isnan(x.gyro_frd[0]) for x in of(fly(core, 0.0), ImuSample))
    assert n_gyro == 0


def test_slow_delayed_wrong():
    ref = SimulatorCore(AF, seed=2)
    slow, late, wrong = (SimulatorCore(AF, seed=2) for _ in range(3))
    slow.inject(F.MAG, F.SLOW, 1)
    late.inject(F.BARO, F.DELAYED, 1)
    wrong.inject(F.BARO, F.WRONG, 1)
    r, s, d, w = (fly(c, 2.0) for c in (ref, slow, late, wrong))
    assert len(of(s, MagSample)) == int(np.ceil(len(of(r, MagSample)) / F.SLOW_FACTOR))
    rb, db = of(r, BaroSample), of(d, BaroSample)
    assert db[0].t == pytest.approx(F.DELAY_S, abs=1 / ref.rate_hz) and db[0].pressure_pa == rb[0].pressure_pa
    assert [b.pressure_pa - a.pressure_pa for a, b in zip(rb, of(w, BaroSample), strict=True)] == pytest.approx(
        [F.BARO_WRONG_OFFSET_PA] * len(rb))


def test_gyro_off_keeps_the_imu_sample_with_nan_gyro():
    core = SimulatorCore(AF, seed=1)
    core.inject(F.GYRO, F.OFF, 1)
    imu = of(fly(core, 0.1), ImuSample)
    assert len(imu) == round(0.1 * core.rate_hz)
    assert all(np.isnan(x.gyro_frd).all() and np.isfinite(x.accel_frd).all() for x in imu)


def test_motor_off_spins_down_with_the_lag():
    core = SimulatorCore(AF, seed=1, sensors=False)
    fly(core, 1.0)
    w0 = float(core.state[17])
    core.inject(F.MOTOR, F.OFF, 2)
    t0 = core.t
    fly(core, AF.rotor.tau_down)
    assert float(core.state[17]) == pytest.approx(w0 * np.exp(-(core.t - t0) / AF.rotor.tau_down), rel=1e-3)
    assert float(core.state[16]) == pytest.approx(HOVER[2], rel=1e-3)  # the other rotor runs on


def test_motor_stuck_holds_its_speed():
    core = SimulatorCore(AF, seed=1, sensors=False)
    fly(core, 1.0)
    w0 = float(core.state[16])
    core.inject(F.MOTOR, F.STUCK, 1)
    fly(core, 0.5, cmd=HOVER * [1, 1, 1.3, 1.0])
    assert float(core.state[16]) == pytest.approx(w0, rel=1e-6)


def test_servo_stuck_locks_the_hinge():
    free, stuck = SimulatorCore(AF, seed=1, sensors=False), SimulatorCore(AF, seed=1, sensors=False)
    push = HOVER + [0.05, -0.05, 0, 0]  # torque that swings both hinges
    for c in (free, stuck):
        fly(c, 0.2, cmd=push)
    a0 = stuck.state[6:8].copy()
    assert stuck.inject(F.SERVO, F.STUCK, 0) is None
    for c in (free, stuck):
        fly(c, 0.5, cmd=push)
    assert np.all(np.abs(stuck.state[6:8] - a0) < 1e-3)
    assert np.max(np.abs(free.state[6:8] - a0)) > 1e-2  # the same command moves a free hinge
    assert stuck.inject(F.SERVO, F.OK, 0) is None and stuck.plant.hinge_locks == (False, False)


def test_servo_off_gives_no_torque():
    core = SimulatorCore(AF, seed=1, sensors=False)
    core.inject(F.SERVO, F.OFF, 1)
    core.apply(HOVER + [0.3, 0.3, 0, 0], True)
    u = core.applied_inputs()
    assert u[0] == 0.0 and u[1] == pytest.approx(0.3)


def test_battery_off_and_wrong():
    core = SimulatorCore(AF, seed=1, sensors=False)
    core.inject(F.BATTERY, F.WRONG, 0)
    assert {b.remaining for b in of(fly(core, 0.5), BatterySample)} == {F.BATTERY_WRONG_REMAINING}
    core.inject(F.BATTERY, F.OFF, 0)
    assert of(fly(core, 0.5), BatterySample) == []


@pytest.mark.parametrize("unit, type_, says", [
    (F.U.FAILURE_UNIT_SENSOR_OPTICAL_FLOW, F.OFF, "no optical flow"),
    (F.U.FAILURE_UNIT_SYSTEM_RC_SIGNAL, F.OFF, "autopilot's side"),
    (F.MOTOR, F.GARBAGE, "only OK, OFF, STUCK"),
    (F.SERVO, F.OFF, None),
])
def test_unsupported_says_why(unit, type_, says):
    why = F.Failures(np.random.default_rng(0), 1.0, 1.0).inject(unit, type_, 3 if unit == F.SERVO else 1)
    assert (says or "no instance 3") in why


def test_schedule_specs():
    assert parse_faults(["t=35:servo1:stuck", "t=20:gps:off", "t=40:motor2:off"]) == [
        Fault(20.0, F.GPS, F.OFF, 1), Fault(35.0, F.SERVO, F.STUCK, 1), Fault(40.0, F.MOTOR, F.OFF, 2)]
    assert parse_fault("t=50:baro:garbage") == Fault(50.0, F.BARO, F.GARBAGE, 1)
    assert parse_fault("t=60:gps:ok").type_ == F.OK


@pytest.mark.parametrize("spec, says", [
    ("20:gps:off", "expected t=SECONDS:UNIT:TYPE"), ("t=x:gps:off", "not a number"),
    ("t=1:lidar:off", "unknown unit 'lidar'"), ("t=1:gps:broken", "unknown type 'broken'"),
    ("t=1:motor3:off", "no instance 3"), ("t=1:gps2:off", "no instance number"),
    ("t=1:motor1:wrong", "not simulated"), ("t=-1:gps:off", ">= 0"),
])
def test_bad_spec_is_one_clear_line(spec, says):
    with pytest.raises(ValueError) as e:
        parse_fault(spec)
    assert says in str(e.value) and repr(spec) in str(e.value) and "\n" not in str(e.value)
