"""Physics of the truth plant: conservation laws, equilibria, the mass matrix, virtual work."""
import dataclasses

import numpy as np
import pytest

from coax_model.airframe import Aero, Environment, RigidBody, load_airframe
from coax_model.dynamics import bias_forces, energy, hover_input, input_forces, mass_matrix_at
from coax_model.kinematics import body_chain, momentum
from sitl.plant import Plant, PlantOptions

AF = load_airframe().replace(aero=Aero())  # the paper's rigid model: no aerodynamic force
FREE = PlantOptions(ideal_actuators=True, ground=False)


def random_state(rng, scale=1.0):
    q = rng.uniform(-1, 1, 8) * np.array([5, 5, 5, 0.8, 0.8, 3.0, 0.5, 0.5])
    qd = rng.uniform(-1, 1, 8) * scale
    return q, qd


def test_energy_and_momentum_conserved_without_gravity():
    # No gravity and hinge stops out of reach: a conservative, force-free system.
    af = AF.replace(environment=Environment(g=0.0),
                    servo=dataclasses.replace(AF.servo, limit_pitch=3.0, limit_roll=3.0))
    X0 = np.zeros(18)
    X0[:8] = [0.3, -0.2, 1.0, 0.2, -0.1, 0.5, 0.15, -0.1]
    X0[8:16] = [0.2, -0.1, 0.3, 0.8, -0.6, 0.5, 1.5, -2.0]  # body and joint rates, rad/s
    plant = Plant(af, FREE, X0)
    p = plant.params
    E0 = plant.energy()
    P0, L0 = momentum(plant.q, plant.qd, af)
    plant.step(np.zeros(4), 3000)  # 3 s at 1 kHz
    E1 = plant.energy()
    P1, L1 = momentum(plant.q, plant.qd, af)
    assert abs(E1 - E0) / E0 < 1e-9
    assert np.linalg.norm(P1 - P0) / np.linalg.norm(P0) < 1e-9
    assert np.linalg.norm(L1 - L0) / np.linalg.norm(L0) < 1e-9
    # The motion was not trivial: the hinges and the body really moved.
    assert abs(plant.q[6] - X0[6]) > 0.5 and abs(plant.q[3] - X0[3]) > 0.1
    # The generated energy agrees with the independently written kinematics.
    T = sum(0.5 * b.mass * b.vel_w @ b.vel_w + 0.5 * (b.R_w.T @ b.omega_w) @ (b.inertia * (b.R_w.T @ b.omega_w))
            for b in body_chain(plant.q, plant.qd, af))
    assert energy(plant.q, plant.qd, p)[0] == pytest.approx(T, rel=1e-12)


@pytest.mark.parametrize("pos, yaw", [((0, 0, 0), 0.0), ((12.0, -7.0, 30.0), 1.2), ((-3.0, 4.0, 2.0), -2.8)])
def test_hover_equilibrium_holds_for_10_s(pos, yaw):
    X0 = np.zeros(18)
    X0[:3] = pos
    X0[5] = yaw
    plant = Plant(AF, FREE, X0)
    plant.step(hover_input(AF), 10_000)
    assert np.max(np.abs(plant.q[:3] - np.asarray(pos))) < 1e-9
    assert np.max(np.abs(plant.q[3:] - X0[3:8])) < 1e-9
    assert hover_input(AF)[2] == pytest.approx(np.sqrt(0.75 * 9.81 / (2 * 1.3e-3)))


def _jacobians(q, af):
    """Per-body J_v (3x8) and J_w (3x8, W frame) from the directly written kinematics (linear in qd)."""
    cols = [body_chain(q, e, af) for e in np.eye(8)]
    return [(np.column_stack([c[i].vel_w for c in cols]), np.column_stack([c[i].omega_w for c in cols]),
             cols[0][i]) for i in range(4)]


def test_mass_matrix_equals_assembly_from_body_jacobians():
    rng = np.random.default_rng(1)
    p = AF.dynamics_params()
    for _ in range(20):
        q, _ = random_state(rng)
        M = mass_matrix_at(q, p)
        M_ref = np.zeros((8, 8))
        for Jv, Jw, b in _jacobians(q, AF):
            I_w = b.R_w @ np.diag(b.inertia) @ b.R_w.T
            M_ref += b.mass * Jv.T @ Jv + Jw.T @ I_w @ Jw
        np.testing.assert_allclose(M, M_ref, rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(M, M.T, atol=1e-15)
        assert np.linalg.eigvalsh(M).min() > 0


def test_generalized_forces_equal_power_over_rate():
    """Q_j = P_j / qd_j: each input's power when only coordinate j moves at unit rate."""
    rng = np.random.default_rng(2)
    p = AF.dynamics_params()
    kf, kt = AF.rotor.kf, AF.rotor.kt
    for _ in range(10):
        q, _ = random_state(rng)
        w1, w2 = rng.uniform(30, 80, 2)
        tau_p, tau_r = rng.uniform(-0.3, 0.3, 2)
        Q = np.empty(8)
        input_forces(q, np.array([tau_p, tau_r, w1, w2]), p, Q)
        for j, e in enumerate(np.eye(8)):
            bodies = body_chain(q, e, AF)
            motor, s1 = bodies[3], bodies[2]
            z_m = motor.R_w[:, 2]
            power = kf * (w1**2 + w2**2) * z_m @ motor.vel_w  # thrust at the motor CoM
            power += kt * (w1**2 - w2**2) * z_m @ motor.omega_w  # reaction torque on the motor
            power += tau_p * (s1.omega_w - bodies[0].omega_w) @ s1.R_w[:, 1]  # hinge pair, pitch
            power += tau_r * (motor.omega_w - s1.omega_w) @ motor.R_w[:, 0]  # hinge pair, roll
            assert Q[j] == pytest.approx(power, rel=1e-11, abs=1e-12), j


def test_servo_torque_step_on_fixed_base():
    """With a (practically) immovable body, tau_p swings the arm + motor about the pitch hinge."""
    heavy = RigidBody(1e9, (1e9, 1e9, 1e9))
    af = AF.replace(body=heavy, environment=Environment(g=0.0))
    g = AF.geometry
    I_pitch = (AF.arm_s1.inertia[1] + AF.arm_s1.mass * g.d2**2
               + AF.motor.inertia[1] + AF.motor.mass * (g.d2 + g.d1) ** 2)
    I_roll = AF.motor.inertia[0] + AF.motor.mass * g.d1**2
    plant = Plant(af, FREE, np.zeros(18))
    tau = 0.05
    plant.step([tau, 0, 0, 0], 100)  # 0.1 s
    assert plant.q[6] == pytest.approx(0.5 * tau / I_pitch * 0.1**2, rel=1e-6)
    plant = Plant(af, FREE, np.zeros(18))
    plant.step([0, tau / 5, 0, 0], 100)  # stays clear of the roll stop
    assert plant.q[7] == pytest.approx(0.5 * tau / 5 / I_roll * 0.1**2, rel=1e-6)
    # With gravity and the body clamped (only the hinge row of M qdd + h = Q remains), the
    # pendulum is inverted: the gravity torque adds to the servo torque.
    p = AF.dynamics_params()
    for th in (0.2, -0.35):
        q = np.zeros(8)
        q[6] = th
        h = np.empty(8)
        bias_forces(q, np.zeros(8), p, h)
        qdd_p = (tau - h[6]) / mass_matrix_at(q, p)[6, 6]
        mgl = (AF.arm_s1.mass * g.d2 + AF.motor.mass * (g.d2 + g.d1)) * AF.environment.g
        assert qdd_p == pytest.approx((tau + mgl * np.sin(th)) / I_pitch, rel=1e-12)


def test_hover_thrust_is_along_motor_axis_and_hinge_torques_are_internal():
    """Servo torques alone create no net force and no net angular momentum change."""
    p = AF.dynamics_params()
    rng = np.random.default_rng(3)
    q, _ = random_state(rng)
    Q = np.empty(8)
    input_forces(q, np.array([0.2, -0.1, 0.0, 0.0]), p, Q)
    np.testing.assert_allclose(Q[:6], 0.0, atol=1e-15)
    np.testing.assert_allclose(Q[6:], [0.2, -0.1])
