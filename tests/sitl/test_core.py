"""SimulatorCore: the per-sensor-period contract and the disarmed behaviour of the servos."""
import dataclasses

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mavlink

from coax_model.airframe import AirframeError, load_airframe, parse_airframe
from sitl.core import SimEvent, SimulatorCore

AF = load_airframe()


def run(core, n, cmd=np.zeros(4), armed=False):
    for _ in range(n):
        core.sensor_step()
        core.apply(cmd, armed)
        core.advance()


def with_servo(**kw):
    return AF.replace(servo=dataclasses.replace(AF.servo, **kw))


def test_periods_and_clock():
    core = SimulatorCore(AF, seed=1)
    assert (core.rate_hz, core.period_us, core.substeps) == (250, 4000, 4)
    samples, truth = core.sensor_step()
    assert truth.t == 0.0 and [type(s).__name__ for s in samples] == ["ImuSample", "ServoSample", "BaroSample",
                                                                       "MagSample", "BatterySample"]
    core.apply(np.zeros(4), False)
    core.advance()
    assert core.tick == 1 and core.time_usec == 4000 and core.plant.t == pytest.approx(0.004)


def test_call_order_is_enforced():
    core = SimulatorCore(AF)
    with pytest.raises(RuntimeError, match="without sensor_step"):
        core.advance()
    core.sensor_step()
    with pytest.raises(RuntimeError, match="twice"):
        core.sensor_step()


def test_disarmed_hold_centres_the_hinges_and_stops_the_rotors():
    core = SimulatorCore(AF, seed=1)
    run(core, 250, np.array([0.0, 0.0, 45.0, 45.0]), armed=True)  # spin up, below hover speed
    assert core.state[16] > 40 and core.state[2] < AF.rest_height + 0.01
    X = core.state.copy()
    X[6:8] = [0.2, -0.15]  # knock the hinges
    core.plant.set_state(X)
    run(core, 500, np.array([0.3, 0.3, 60.0, 60.0]), armed=False)  # disarmed: cmd ignored
    assert np.all(np.abs(core.state[6:8]) < 1e-3) and np.all(np.abs(core.state[14:16]) < 1e-2)
    assert np.all(core.state[16:18] < 0.1)  # rotors spun down
    assert abs(core.state[2] - AF.rest_height) < 0.01 and np.all(np.abs(core.state[3:5]) < 1e-3)  # upright


def test_disarmed_free_lets_the_pendulum_fall():
    core = SimulatorCore(with_servo(disarmed="free"), seed=1)
    X = core.state.copy()
    X[6] = 0.05
    core.plant.set_state(X)
    run(core, 500)
    assert core.state[6] > AF.servo.limit_pitch * 0.95  # on its stop


def test_armed_command_is_held():
    core = SimulatorCore(AF, seed=1)
    core.sensor_step()
    core.apply(np.array([0.1, -0.1, 50.0, 40.0]), True)
    assert core.applied_inputs()[:2].tolist() == [0.1, -0.1]
    core.advance()
    assert core.command.tolist() == [0.1, -0.1, 50.0, 40.0] and core.armed
    core.sensor_step()
    core.apply(np.array([0.1, -0.1, 50.0, 40.0]), False)
    assert not core.command.any()


def test_servo_disarmed_setting_is_validated_and_optional():
    import tomllib

    from coax_model.airframe import DEFAULT_AIRFRAME
    data = tomllib.loads(DEFAULT_AIRFRAME.read_text())
    for k in ("disarmed", "disarmed_kp", "disarmed_kd"):
        data["servo"].pop(k)
    af = parse_airframe(data)
    assert (af.servo.disarmed, af.servo.disarmed_kp, af.servo.disarmed_kd) == ("hold", 2.0, 0.1)
    data["servo"]["disarmed"] = "limp"
    with pytest.raises(AirframeError, match="servo.disarmed"):
        parse_airframe(data)
    data["servo"]["disarmed"] = "free"
    data["servo"]["disarmed_kp"] = -1.0
    with pytest.raises(AirframeError, match="servo.disarmed_kp"):
        parse_airframe(data)


def test_a_crash_is_told_once_and_the_physics_goes_on():
    core = SimulatorCore(AF, seed=1)
    x0 = core.state.copy()
    x0[2], x0[3] = 1.0, 3.0  # 1 m up, nearly upside down
    core.plant.set_state(x0)
    events = []
    for _ in range(500):
        run(core, 1)
        events += core.take_events()
    crash = core.plant.crash
    assert crash is not None and crash.part == "rotor"
    assert events == [SimEvent(crash.t, mavlink.MAV_SEVERITY_CRITICAL,
                               f"crash at t = {crash.t:.3f} s, impact {crash.impact_speed_mps:.1f} m/s (rotor)")]
    assert core.fault is None and core.plant.t == pytest.approx(core.t)  # still integrating


def test_a_fault_stops_the_physics_while_the_clock_and_the_sensors_go_on_at_rest():
    core = SimulatorCore(AF, seed=1)
    x0 = core.state.copy()
    x0[2], x0[11], x0[8] = 5.0, 1.0, 2.0  # in the air, rolling and moving east
    core.plant.set_state(x0)
    run(core, 10)
    core.sensor_step()
    core.apply(np.array([0.0, np.nan, 40.0, 40.0]), True)
    core.advance()
    (event,) = core.take_events()
    assert event.severity == mavlink.MAV_SEVERITY_EMERGENCY and event.t == pytest.approx(0.04)
    assert event.text == f"physics stopped: {core.fault}" and "non-finite command [0, nan, 40, 40]" in event.text
    frozen = core.state.copy()
    imu = []
    for _ in range(250):
        samples, truth = core.sensor_step()
        assert truth.t == core.t and not truth.vel_w.any() and not truth.omega_b.any() and not truth.acc_w.any()
        imu.append(np.r_[samples[0].accel_frd, samples[0].gyro_frd])
        core.apply(np.array([0.1, 0.1, 60.0, 60.0]), True)
        core.advance()
        assert core.take_events() == []
    assert core.tick == 261 and np.array_equal(core.state, frozen) and np.all(np.isfinite(frozen))
    assert np.linalg.norm(np.mean(imu, axis=0)[:3]) == pytest.approx(AF.environment.g, abs=0.2)  # not free fall
    assert np.abs(np.mean(imu, axis=0)[3:]).max() < 0.05
