"""SimulatorCore: the per-sensor-period contract and the disarmed behaviour of the servos."""
import dataclasses

import numpy as np
import pytest

from coax_model.airframe import AirframeError, load_airframe, parse_airframe
from sitl.core import SimulatorCore, TruthLog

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
    core.plant.state[6:8] = [0.2, -0.15]  # knock the hinges
    run(core, 500, np.array([0.3, 0.3, 60.0, 60.0]), armed=False)  # disarmed: cmd ignored
    assert np.all(np.abs(core.state[6:8]) < 1e-3) and np.all(np.abs(core.state[14:16]) < 1e-2)
    assert np.all(core.state[16:18] < 0.1)  # rotors spun down
    assert abs(core.state[2] - AF.rest_height) < 0.01 and np.all(np.abs(core.state[3:5]) < 1e-3)  # upright


def test_disarmed_free_lets_the_pendulum_fall():
    core = SimulatorCore(with_servo(disarmed="free"), seed=1)
    core.plant.state[6] = 0.05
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


def test_truth_log_rows():
    core = SimulatorCore(AF, seed=1)
    rec = TruthLog()
    for k in range(5000):
        core.sensor_step()
        core.apply(np.array([0, 0, 10.0, 10.0]), k >= 10)
        rec.record(core)
        core.advance()
    a = rec.arrays()
    assert a["t"].shape == (5000,) and a["state"].shape == (5000, 18) and a["applied"].shape == (5000, 4)
    assert a["t"][-1] == pytest.approx(4999 * 0.004) and not a["armed"][9] and a["armed"][10]
    assert a["command"][10, 2] == 10.0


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
