"""The quasi-velocity form the plant integrates is the Euler-coordinate Lagrangian in other
coordinates: same kinetic energy, same accelerations, generalized forces equal to their power."""
import numpy as np
import pytest

from coax_model.airframe import load_airframe
from coax_model.dynamics import (
    bias_forces,
    energy,
    input_forces,
    mass_matrix_at,
    qv_accelerations_into,
    qv_applied_forces,
    qv_energy,
    qv_mass_matrix,
    rigid_qdd,
)
from coax_model.frames import R_from_unit_quat, quat_from_R
from coax_model.kinematics import (
    MIN_COS_THETA,
    body_chain,
    euler_accelerations,
    euler_rate_matrix,
    euler_rates_into,
    quat_rotation_into,
    rotation_zyx,
)

AF = load_airframe()
P = AF.dynamics_params()


def random_state(rng):
    """Euler (q, qd) away from theta = +-pi/2, rates up to 2 rad/s."""
    q = rng.uniform(-1, 1, 8) * np.array([5, 5, 5, 3.0, 1.3, 3.0, 0.5, 0.5])
    qd = rng.uniform(-2, 2, 8)
    return q, qd


def to_quasi(q, qd):
    """(s, nu, zup, R) of an Euler state: nu = [R' xyz_dot, E eta, hinge rates]."""
    R = rotation_zyx(*q[3:6])
    nu = np.concatenate([R.T @ qd[:3], euler_rate_matrix(q[3], q[4]) @ qd[3:6], qd[6:]])
    return q[6:].copy(), nu, np.array([q[2], *R[2]]), R


def velocity_map(q):
    """S(q) with nu = S qd: blockdiag(R', E, I2)."""
    S = np.zeros((8, 8))
    S[:3, :3] = rotation_zyx(*q[3:6]).T
    S[3:6, 3:6] = euler_rate_matrix(q[3], q[4])
    S[6:, 6:] = np.eye(2)
    return S


def test_mass_matrix_and_energy_are_the_euler_ones_in_quasi_velocities():
    rng = np.random.default_rng(11)
    for _ in range(20):
        q, qd = random_state(rng)
        s, nu, zup, _ = to_quasi(q, qd)
        Mt = np.empty((8, 8))
        qv_mass_matrix(s, P, Mt)
        S = velocity_map(q)
        np.testing.assert_allclose(S.T @ Mt @ S, mass_matrix_at(q, P), rtol=1e-12, atol=1e-14)
        out = np.empty(2)
        qv_energy(zup, s, nu, P, out)
        np.testing.assert_allclose(out, energy(q, qd, P), rtol=1e-12, atol=1e-14)


def test_accelerations_equal_the_euler_derivation_away_from_the_singularity():
    """nu_dot mapped to Euler accelerations equals M^-1 (Q - h) of the Euler form (1e-9)."""
    rng = np.random.default_rng(12)
    for _ in range(50):
        q, qd = random_state(rng)
        u = np.array([*rng.uniform(-0.3, 0.3, 2), *rng.uniform(0, 90, 2)])
        s, nu, zup, R = to_quasi(q, qd)
        Q = np.empty(8)
        qv_applied_forces(zup, s, u, P, Q)
        nu_dot = np.empty(8)
        qv_accelerations_into(s, nu, Q, P, np.empty((8, 8)), np.empty(8), nu_dot)
        v, w = nu[:3], nu[3:6]
        mapped = np.concatenate([R @ (nu_dot[:3] + np.cross(w, v)),
                                 euler_accelerations(q[3], q[4], qd[3:6], nu_dot[3:6]), nu_dot[6:]])
        ref = rigid_qdd(q, qd, u, P)
        np.testing.assert_allclose(mapped, ref, rtol=0, atol=1e-9 * max(1.0, np.abs(ref).max()))


def test_generalized_forces_equal_power_over_quasi_velocity():
    """Qt_j = power of thrust, reaction torque, servo torques and gravity when only nu_j = 1,
    from the independently written kinematics (Euler rates qd = S^-1 e_j)."""
    rng = np.random.default_rng(13)
    kf, kt, g = AF.rotor.kf, AF.rotor.kt, AF.environment.g
    for _ in range(10):
        q, _ = random_state(rng)
        w1, w2 = rng.uniform(30, 80, 2)
        tau_p, tau_r = rng.uniform(-0.3, 0.3, 2)
        s, _, zup, _ = to_quasi(q, np.zeros(8))
        Q = np.empty(8)
        qv_applied_forces(zup, s, np.array([tau_p, tau_r, w1, w2]), P, Q)
        S_inv = np.linalg.inv(velocity_map(q))
        for j in range(8):
            bodies = body_chain(q, S_inv[:, j], AF)
            body, s1, motor = bodies[0], bodies[2], bodies[3]
            z_m = motor.R_w[:, 2]
            power = kf * (w1**2 + w2**2) * z_m @ motor.vel_w + kt * (w1**2 - w2**2) * z_m @ motor.omega_w
            power += tau_p * (s1.omega_w - body.omega_w) @ s1.R_w[:, 1]
            power += tau_r * (motor.omega_w - s1.omega_w) @ motor.R_w[:, 0]
            power -= g * sum(b.mass * b.vel_w[2] for b in bodies)
            assert Q[j] == pytest.approx(power, rel=1e-11, abs=1e-12), j


def test_gravity_of_the_quasi_form_is_the_euler_forms():
    """At rest, the quasi form's gravity (in Qt) mapped back is the Euler form's G = h(q, 0)."""
    rng = np.random.default_rng(14)
    for _ in range(10):
        q, _ = random_state(rng)
        s, _, zup, _ = to_quasi(q, np.zeros(8))
        Qt = np.empty(8)
        qv_applied_forces(zup, s, np.zeros(4), P, Qt)
        G = np.empty(8)
        bias_forces(q, np.zeros(8), P, G)
        Q = np.empty(8)
        input_forces(q, np.zeros(4), P, Q)
        np.testing.assert_allclose(velocity_map(q).T @ Qt, Q - G, atol=1e-12)


def test_euler_rates_invert_the_rate_matrix_and_stay_finite_at_the_singularity():
    rng = np.random.default_rng(15)
    out = np.empty(3)
    for _ in range(20):
        phi, theta = rng.uniform(-3, 3), rng.uniform(-1.4, 1.4)
        eta = rng.uniform(-2, 2, 3)
        euler_rates_into(phi, theta, euler_rate_matrix(phi, theta) @ eta, out)
        np.testing.assert_allclose(out, eta, atol=1e-12)
    for theta in (np.pi / 2, -np.pi / 2, 1.5707963):
        euler_rates_into(0.3, theta, np.array([0.1, 0.2, -0.3]), out)
        assert np.all(np.isfinite(out)) and np.abs(out).max() <= 1.0 / MIN_COS_THETA


def test_quaternion_rotation_in_place_is_the_frames_one_and_the_zyx_one():
    rng = np.random.default_rng(16)
    R = np.empty((3, 3))
    for _ in range(10):
        phi, theta, psi = rng.uniform(-3, 3), rng.uniform(-1.5, 1.5), rng.uniform(-3, 3)
        q = quat_from_R(rotation_zyx(phi, theta, psi))
        quat_rotation_into(q, R)
        np.testing.assert_array_equal(R, R_from_unit_quat(q))
        np.testing.assert_allclose(R, rotation_zyx(phi, theta, psi), atol=1e-15)
