"""The plant's quaternion attitude: the Euler derivation's accelerations away from the
singularity, flips through 360 deg with energy conserved, the Euler view and set_state."""
import csv
import dataclasses

import numpy as np
import pytest

from coax_model.airframe import Aero, Environment, load_airframe
from coax_model.dynamics import energy, rigid_qdd
from coax_model.kinematics import momentum, rot_x, rot_y
from sitl.cli import main
from sitl.open_loop import OUTPUT_COLUMNS
from sitl.plant import Plant, PlantOptions
from sitl.sensors import truth_from_plant
from tests.airframe_checks import NO_AERO

AF = load_airframe().replace(aero=Aero())  # the paper's rigid model: no aerodynamic force
FREE = PlantOptions(ideal_actuators=True, ground=False)
NO_GRAVITY = AF.replace(environment=Environment(g=0.0),
                        servo=dataclasses.replace(AF.servo, limit_pitch=3.0, limit_roll=3.0))


def test_plant_accelerations_equal_the_euler_derivation_away_from_the_singularity():
    """derivative() (quaternion and body rates inside, mapped to Euler rates) equals the Euler
    form's [qd, M^-1 (Q - h)] at random states, hinges inside their stops (1e-9)."""
    rng = np.random.default_rng(21)
    p = AF.dynamics_params()
    for _ in range(30):
        X = np.zeros(18)
        X[:8] = rng.uniform(-1, 1, 8) * np.array([5, 5, 5, 3.0, 1.3, 3.0, 0.5, 0.5])
        X[8:16] = rng.uniform(-2, 2, 8)
        u = np.array([*rng.uniform(-0.3, 0.3, 2), *rng.uniform(0, 90, 2)])
        dX = Plant(AF, FREE, X).derivative(u)
        ref = rigid_qdd(X[:8], X[8:16], u, p)
        np.testing.assert_array_equal(dX[:8], X[8:16])
        np.testing.assert_allclose(dX[8:16], ref, rtol=0, atol=1e-9 * max(1.0, np.abs(ref).max()))


@pytest.mark.parametrize("axis", ["pitch", "roll"])
def test_flip_through_360_deg_conserves_energy_and_turns_as_a_rigid_body(axis):
    """A body rate of 2.5 rad/s about y (x), hinges centred: by symmetry the vehicle turns as
    one rigid body about a principal axis, R_WB = Ry(2.5 t) (Rx), through theta = +-90 deg
    (the old Euler plant's singularity) and upside down; energy drifts < 1e-9 over 3 s."""
    X0 = np.zeros(18)
    X0[11 if axis == "roll" else 12] = 2.5  # at zero attitude the Euler rates are body rates
    plant = Plant(NO_GRAVITY, FREE, X0)
    E0 = plant.energy()
    thetas, ups = [], []
    for _ in range(300):
        plant.step(np.zeros(4), 10)
        thetas.append(plant.q[4])
        ups.append(plant.R_wb[2, 2])
    assert abs(plant.energy() - E0) / E0 < 1e-9
    rot = rot_y if axis == "pitch" else rot_x
    np.testing.assert_allclose(plant.R_wb, rot(2.5 * plant.t), atol=1e-9)
    assert min(ups) < -0.999  # upside down on the way
    if axis == "pitch":
        assert max(thetas) > 1.55 and min(thetas) < -1.55  # both sides of the singularity
    assert np.all(np.isfinite(plant.state))


def test_tumble_through_the_singularity_conserves_energy_and_momentum():
    """The conservation test of test_plant_physics, started near theta = 90 deg so that the
    tumble crosses it: energy, linear and angular momentum drift < 1e-9 over 3 s."""
    X0 = np.zeros(18)
    X0[:8] = [0.3, -0.2, 1.0, 0.2, 1.4, 0.5, 0.15, -0.1]
    X0[8:16] = [0.2, -0.1, 0.3, 0.8, 1.6, 0.5, 1.5, -2.0]
    plant = Plant(NO_GRAVITY, FREE, X0)
    E0 = plant.energy()
    P0, L0 = momentum(plant.q, plant.qd, NO_GRAVITY)
    crossed = False
    for _ in range(300):
        plant.step(np.zeros(4), 10)
        crossed |= abs(plant.q[4]) > 1.5
    assert crossed and abs(np.cos(plant.q[4])) > 0.2  # crossed, and ends away from it
    P1, L1 = momentum(plant.q, plant.qd, NO_GRAVITY)
    assert abs(plant.energy() - E0) / E0 < 1e-9
    assert np.linalg.norm(P1 - P0) / np.linalg.norm(P0) < 1e-9
    assert np.linalg.norm(L1 - L0) / np.linalg.norm(L0) < 1e-9


def test_open_loop_pitch_flip_in_free_fall_through_the_csv(tmp_path):
    """`coax-sitl open-loop` through a 360 deg pitch flip in free fall: every row finite, the
    energy column constant (relative to the kinetic energy, 1e-9), theta past +-90 deg."""
    f = tmp_path / "zero.csv"
    f.write_text("t,tau_p,tau_r,w1,w2\n0,0,0,0,0\n3,0,0,0,0\n")
    out, rigid = tmp_path / "out.csv", tmp_path / "rigid.toml"
    rigid.write_text(NO_AERO)
    assert main(["open-loop", "--inputs", str(f), "--out", str(out), "--no-ground", "--airframe", str(rigid),
                 "--x0", "z=100,theta_dot=2.5"]) == 0
    rows = list(csv.reader(out.open()))
    arr = np.array(rows[1:], float)
    assert np.all(np.isfinite(arr))
    i = OUTPUT_COLUMNS.index
    T0 = energy(arr[0, 1:9], arr[0, 9:17], AF.dynamics_params())[0]
    assert np.max(np.abs(arr[:, i("energy")] - arr[0, i("energy")])) / T0 < 1e-9
    assert arr[:, i("theta")].max() > 1.55 and arr[:, i("theta")].min() < -1.55


def test_psi_stays_continuous_across_pi():
    X0 = np.zeros(18)
    X0[5], X0[13] = 3.0, 3.0  # psi, psi_dot
    plant = Plant(NO_GRAVITY, FREE, X0)
    psis = []
    for _ in range(100):
        plant.step(np.zeros(4), 10)
        psis.append(plant.q[5])
    assert np.all(np.diff(psis) > 0)
    assert psis[-1] == pytest.approx(3.0 + 3.0 * plant.t, abs=1e-9)


def test_state_is_read_only_and_set_state_round_trips():
    plant = Plant(AF, FREE)
    with pytest.raises(ValueError):
        plant.state[2] = 1.0
    X = np.zeros(18)
    X[:8] = [1.0, -2.0, 3.0, 0.4, -0.3, 2.5, 0.1, -0.2]
    X[8:18] = [0.1, 0.2, -0.3, 0.5, -0.4, 0.3, 0.2, -0.1, 40.0, 41.0]
    plant.set_state(X)
    np.testing.assert_array_equal(plant.state, X)
    plant.step(np.zeros(4), 0)  # no step: the Euler view recomputed from the quaternion state
    np.testing.assert_allclose(plant.state, X, rtol=0, atol=1e-12)
    with pytest.raises(ValueError, match="finite"):
        plant.set_state(np.full(18, np.nan))


def test_truth_is_finite_at_90_deg_pitch():
    """The sensors' truth comes from the quaternion and body rates, not the Euler view."""
    X = np.zeros(18)
    X[2], X[4] = 5.0, np.pi / 2
    X[11:14] = [0.0, 0.3, 0.0]  # theta_dot only: body rate omega_y = 0.3 rad/s
    truth = truth_from_plant(Plant(AF, FREE, X))
    np.testing.assert_allclose(truth.R_wb, rot_y(np.pi / 2), atol=1e-15)
    np.testing.assert_allclose(truth.omega_b, [0.0, 0.3, 0.0], atol=1e-15)
    assert abs(truth.acc_w[2] + AF.environment.g) < 0.5  # falling, rotors off (the pendulum pulls a little)
    assert all(np.all(np.isfinite(a)) for a in (truth.acc_w, truth.vel_w, truth.pos_w))
