"""The truth plant's external force (``Plant.external_force_w``: N, W, at the body CoM): the
momentum it adds, the work it does, and that zero takes the plant's exact old path."""
import dataclasses

import numpy as np
import pytest

from coax_model.airframe import Aero, Environment, load_airframe
from coax_model.dynamics import hover_input
from coax_model.kinematics import momentum
from sitl.plant import Plant, PlantOptions

AF = load_airframe().replace(aero=Aero())  # the paper's rigid model: no aerodynamic force
FREE = PlantOptions(ideal_actuators=True, ground=False)
NO_STOPS = dataclasses.replace(AF.servo, limit_pitch=1e3, limit_roll=1e3)  # out of reach: the hinges swing freely
F = np.array([0.3, -0.2, 0.5])  # N, W


def _tumbling() -> np.ndarray:
    X0 = np.zeros(18)
    X0[:8] = [0.3, -0.2, 1.0, 0.2, -0.1, 0.5, 0.15, -0.1]
    X0[8:16] = [0.2, -0.1, 0.3, 0.8, -0.6, 0.5, 1.5, -2.0]
    return X0


def test_the_force_changes_the_momentum_of_a_free_tumbling_system_at_exactly_f():
    # no gravity, no thrust, no ground, no stops: the force is the only external force
    af = AF.replace(environment=Environment(g=0.0), servo=NO_STOPS)
    plant = Plant(af, FREE, _tumbling())
    plant.external_force_w = F
    P0, _ = momentum(plant.q, plant.qd, af)
    plant.step(np.zeros(4), 2000)  # 2 s
    P1, _ = momentum(plant.q, plant.qd, af)
    np.testing.assert_allclose(P1 - P0, F * 2.0, rtol=0.0, atol=1e-7)  # RK4's error: 5e-9
    assert abs(plant.q[7] + 0.1) > 1.0  # the hinges swung: the body CoM is not the system's


def test_in_hover_the_system_accelerates_horizontally_at_f_over_the_total_mass():
    X0 = np.zeros(18)
    X0[2] = 2.0
    plant = Plant(AF, FREE, X0)
    plant.external_force_w = [0.3, 0.0, 0.0]
    plant.step(hover_input(AF), 5)  # the first 5 ms: the thrust is still (almost) vertical
    P, _ = momentum(plant.q, plant.qd, AF)
    t = 0.005
    assert P[0] / (AF.total_mass * t) == pytest.approx(0.3 / AF.total_mass, rel=1e-4)
    assert abs(P[1]) < 1e-6 * abs(P[0])
    # the body CoM alone accelerates faster than the system: the arms and rotors lag behind
    assert plant.qd[0] > P[0] / AF.total_mass


def test_the_work_of_the_force_is_the_change_of_mechanical_energy():
    # gravity on, no thrust, no ground, no stops: E(t) - E(0) = F . (r_B(t) - r_B(0))
    af = AF.replace(servo=NO_STOPS)
    plant = Plant(af, FREE, _tumbling())
    plant.external_force_w = F
    E0, r0 = plant.energy(), plant.q[:3].copy()
    plant.step(np.zeros(4), 1000)  # 1 s
    work = float(F @ (plant.q[:3] - r0))
    assert abs(work) > 0.1
    assert plant.energy() - E0 == pytest.approx(work, abs=1e-6)  # RK4's error: 4e-8 J


def test_a_zero_force_takes_the_exact_old_path():
    X0 = _tumbling()
    plain, zeroed = Plant(AF, PlantOptions(), X0), Plant(AF, PlantOptions(), X0)
    zeroed.external_force_w = F
    zeroed.external_force_w = [0.0, 0.0, 0.0]
    cmd = hover_input(AF) * np.array([1, 1, 1.02, 0.98])
    for plant in (plain, zeroed):
        plant.step(cmd, 500)
    assert np.array_equal(plain.state, zeroed.state)
    np.testing.assert_array_equal(zeroed.external_force_w, np.zeros(3))


@pytest.mark.parametrize("force", [[0.3, 0.0], [np.nan, 0.0, 0.0], [0.0, np.inf, 0.0]])
def test_a_force_is_three_finite_newtons(force):
    with pytest.raises(ValueError, match="3 finite numbers"):
        Plant(AF).external_force_w = force
