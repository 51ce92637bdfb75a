"""Pushes (``sitl.disturbance``): their checks, and SimulatorCore applying the force at exactly
the ticks inside the push without touching the sensors' random draws."""
import numpy as np
import pytest

from coax_model.airframe import load_airframe
from coax_model.dynamics import hover_input
from sitl.core import SimulatorCore
from sitl.disturbance import Push, parse_push

AF = load_airframe()


def _generator_states(obj, seen=None) -> list:
    """The states of every numpy Generator reachable from obj's attributes, in a fixed order."""
    seen = set() if seen is None else seen
    if id(obj) in seen:
        return []
    seen.add(id(obj))
    if isinstance(obj, np.random.Generator):
        return [obj.bit_generator.state]
    out = []
    for value in getattr(obj, "__dict__", {}).values():
        for item in value if isinstance(value, list) else [value]:
            out += _generator_states(item, seen)
    return out


def _fly_core(push: Push | None, n: int) -> tuple[SimulatorCore, list[np.ndarray], list]:
    """Hover command from the ground, n ticks; the force the plant held at each tick and the
    samples."""
    core = SimulatorCore(AF, seed=3)
    core.schedule_push(push)
    forces, samples = [], []
    for _ in range(n):
        s, _ = core.sensor_step()
        samples.append(s)
        forces.append(core.plant.external_force_w)
        core.apply(hover_input(AF) * np.array([1, 1, 1.05, 1.05]), True)
        core.advance()
    return core, forces, samples


def test_the_core_pushes_at_the_ticks_inside_the_push_only_and_draws_the_same_noise():
    push = Push(force_n=-0.4, duration_s=0.2, start_s=0.5)  # ticks 125..174 (4 ms)
    pushed, forces, samples = _fly_core(push, 250)
    free, free_forces, free_samples = _fly_core(None, 250)
    on = [k for k, f in enumerate(forces) if f[0] != 0.0]
    assert on == list(range(125, 175))
    assert all(np.array_equal(f, [-0.4, 0.0, 0.0]) for f in forces[125:175])
    assert all(not f.any() for f in free_forces)
    # bit-identical before the push, a different flight after it, the same random draws
    assert not np.array_equal(pushed.state, free.state)
    assert repr(samples[:125]) == repr(free_samples[:125])
    assert repr(samples[125]) != repr(free_samples[125])  # the IMU feels the push at once
    assert _generator_states(pushed.sensors) == _generator_states(free.sensors)
    assert len(_generator_states(free.sensors)) == 5  # imu, baro, mag, gps, servo


def test_the_imu_feels_the_push_from_the_first_tick_inside_it():
    push = Push(force_n=2.0, duration_s=0.1, start_s=0.4)
    _, _, samples = _fly_core(push, 101)
    _, _, free_samples = _fly_core(None, 101)
    imu, free_imu = samples[100][0], free_samples[100][0]
    # at tick 100 the vehicle has not moved apart yet: the accelerometers differ by the push's
    # specific force on the body alone, along the body's forward axis (yaw 0: x east; FRD x
    # forward): more than F / total mass (2.7 m/s^2), since the arms and rotors lag behind
    assert imu.accel_frd[0] - free_imu.accel_frd[0] > 2.0 / AF.total_mass
    assert abs(imu.accel_frd[1] - free_imu.accel_frd[1]) < 1e-6


@pytest.mark.parametrize("spec, start, want", [
    ("0.3,5", 16.0, Push(0.3, 5.0, 16.0)),
    ("-2,0.5", 0.0, Push(-2.0, 0.5, 0.0)),
    ("0,1", 3.0, Push(0.0, 1.0, 3.0)),
])
def test_a_push_spec_is_newtons_east_and_seconds(spec, start, want):
    assert parse_push(spec, start) == want


@pytest.mark.parametrize("spec, why", [
    ("0.3", "expected F,T"),
    ("a,b", "F and T must be numbers"),
    ("nan,5", "push force nan N: must be finite and within +-100 N"),
    ("101,5", "push force 101.0 N: must be finite and within +-100 N"),
    ("0.3,0", "push duration 0.0 s: must be finite and > 0"),
    ("0.3,-1", "push duration -1.0 s: must be finite and > 0"),
    ("0.3,inf", "push duration inf s: must be finite and > 0"),
])
def test_a_bad_push_spec_says_what_is_wrong(spec, why):
    with pytest.raises(ValueError) as e:
        parse_push(spec, 16.0)
    assert why in str(e.value) and str(e.value).startswith(f"--push {spec!r}: ") and "\n" not in str(e.value)
