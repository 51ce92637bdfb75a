"""Actuator models, hinge stops and ground contact of the truth plant."""
import dataclasses

import numpy as np
import pytest

from coax_model.airframe import load_airframe
from coax_model.dynamics import hover_input
from sitl.plant import Plant, PlantOptions

AF = load_airframe()


def test_rotor_lag_time_constants_and_limits():
    X0 = np.zeros(18)
    X0[2] = 100.0
    plant = Plant(AF, PlantOptions(ground=False), X0)
    plant.step([0, 0, 60.0, 60.0], 12)  # first-order lag: 1 - exp(-t / tau_up) of the step
    assert plant.rotor_speeds[0] == pytest.approx(60.0 * (1 - np.exp(-0.012 / AF.rotor.tau_up)), rel=1e-6)
    plant.step([0, 0, 60.0, 60.0], 500)
    plant.step([0, 0, 0.0, 0.0], 25)
    assert plant.rotor_speeds[1] == pytest.approx(60.0 * np.exp(-0.025 / AF.rotor.tau_down), rel=1e-6)
    plant.step([0, 0, 1e4, -50.0], 1000)
    assert plant.rotor_speeds[0] == pytest.approx(AF.rotor.w_max, rel=1e-9)
    assert plant.rotor_speeds[1] == pytest.approx(0.0, abs=1e-9)
    u = plant.applied_inputs([5.0, -5.0, 0, 0])
    assert u[0] == AF.servo.tau_max and u[1] == -AF.servo.tau_max


def test_ideal_actuators_apply_commands_exactly():
    plant = Plant(AF, PlantOptions(ideal_actuators=True, ground=False), np.zeros(18))
    plant.step([5.0, 0, 120.0, 10.0], 1)
    np.testing.assert_allclose(plant.rotor_speeds, [120.0, 10.0])
    np.testing.assert_allclose(plant.applied_inputs(), [5.0, 0, 120.0, 10.0])


def test_hinge_stop_holds_the_pendulum():
    """A servo torque pushing past the stop settles at the stop deflection tau / k."""
    X0 = np.zeros(18)
    plant = Plant(AF.replace(body=dataclasses.replace(AF.body, mass=1e9, inertia=(1e9,) * 3)),
                  PlantOptions(ground=False), X0)
    tau = 0.3
    plant.step([tau, 0, 0, 0], 3000)
    # No gravity acts on the relative motion in free fall: the stop balances the servo alone.
    assert plant.q[6] == pytest.approx(AF.servo.limit_pitch + tau / AF.servo.stop_stiffness, rel=1e-4)
    assert abs(plant.qd[6]) < 1e-6


def test_starts_at_rest_on_the_ground_without_drift_or_jitter():
    plant = Plant(AF)
    assert plant.q[2] == pytest.approx(AF.rest_height)
    X0 = plant.state.copy()
    plant.step(np.zeros(4), 10_000)
    assert np.max(np.abs(plant.state[:16] - X0[:16])) < 1e-9


def test_drop_from_half_a_metre_settles_and_rests():
    plant = Plant(AF)
    X = plant.state.copy()
    X[2] += 0.5
    X[3] = 0.05  # lands on one side first
    X[6] = 0.02  # the inverted pendulum falls to its stop
    plant.set_state(X)
    plant.step(np.zeros(4), 5000)
    X5 = plant.state.copy()
    zs = []
    for _ in range(100):
        plant.step(np.zeros(4), 100)
        zs.append(plant.q[:3].copy())
    zs = np.array(zs)
    assert np.max(np.linalg.norm(zs - X5[:3], axis=1)) < 1e-3  # no drift over 10 s
    assert np.max(np.abs(plant.qd)) < 1e-3  # at rest
    assert abs(plant.q[3]) < 0.1 and abs(plant.q[4]) < 0.1  # upright on its legs
    assert plant.q[6] == pytest.approx(AF.servo.limit_pitch, abs=0.05)  # arm on its stop


def test_takes_off_and_lands():
    plant = Plant(AF)
    w0 = hover_input(AF)[2]
    plant.step([0, 0, 1.2 * w0, 1.2 * w0], 600)
    assert plant.q[2] > AF.rest_height + 0.1 and plant.qd[2] > 1.0  # airborne, climbing
    plant.step([0, 0, 0.0, 0.0], 4000)  # rotors off: it falls back and comes to rest
    assert plant.q[2] == pytest.approx(AF.rest_height, abs=2e-3)
    assert np.max(np.abs(plant.qd)) < 1e-2
