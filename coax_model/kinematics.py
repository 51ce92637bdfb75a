"""Rotations, the Euler-angle kinematics and the forward kinematics of the four-body chain,
written directly (not generated).

Used by the plant (its Euler view of the quaternion state), the sensors and the tests: the tests
assemble M(q) from the body Jacobians given here and compare it with the symbolic derivation.
Frames: W z-up inertial, B body (x forward, y left, z up); R_WB = Rz(psi) Ry(theta) Rx(phi).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from coax_model.jit import jit


@jit
def rotation_zyx_into(phi, theta, psi, R):
    """R_WB = Rz(psi) Ry(theta) Rx(phi) into R (3x3); maps body-frame vectors to W."""
    cf, sf = np.cos(phi), np.sin(phi)
    ct, st = np.cos(theta), np.sin(theta)
    cp, sp = np.cos(psi), np.sin(psi)
    R[0, 0], R[0, 1], R[0, 2] = cp * ct, cp * st * sf - sp * cf, cp * st * cf + sp * sf
    R[1, 0], R[1, 1], R[1, 2] = sp * ct, sp * st * sf + cp * cf, sp * st * cf - cp * sf
    R[2, 0], R[2, 1], R[2, 2] = -st, ct * sf, ct * cf


@jit
def euler_rate_matrix_into(phi, theta, E):
    """E(phi, theta) into E (3x3), with omega_B = E [phi_dot, theta_dot, psi_dot] (rad/s)."""
    cf, sf = np.cos(phi), np.sin(phi)
    ct, st = np.cos(theta), np.sin(theta)
    E[0, 0], E[0, 1], E[0, 2] = 1.0, 0.0, -st
    E[1, 0], E[1, 1], E[1, 2] = 0.0, cf, sf * ct
    E[2, 0], E[2, 1], E[2, 2] = 0.0, -sf, cf * ct


@jit
def quat_rotation_into(q, R):
    """R_WB of a unit quaternion q = [w, x, y, z] into R (3x3), in place (the plant's kernels;
    frames.R_from_unit_quat wraps it in a new array)."""
    w, x, y, z = q[0], q[1], q[2], q[3]
    R[0, 0], R[0, 1], R[0, 2] = 1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)
    R[1, 0], R[1, 1], R[1, 2] = 2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)
    R[2, 0], R[2, 1], R[2, 2] = 2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)


# E(phi, theta) is singular at theta = +-pi/2; the inverse floors |cos theta| here, so Euler
# rates there are huge but finite (the plant integrates body rates and never needs them).
MIN_COS_THETA = 1e-9


@jit
def euler_rates_into(phi, theta, omega, out):
    """[phi_dot, theta_dot, psi_dot] = E(phi, theta)^-1 omega into out (3,), rad/s, for body
    rates omega (B, rad/s); |cos theta| floored at MIN_COS_THETA."""
    cf, sf = np.cos(phi), np.sin(phi)
    ct, st = np.cos(theta), np.sin(theta)
    if abs(ct) < MIN_COS_THETA:
        ct = MIN_COS_THETA if ct >= 0.0 else -MIN_COS_THETA
    psi_dot = (sf * omega[1] + cf * omega[2]) / ct
    out[0] = omega[0] + st * psi_dot
    out[1] = cf * omega[1] - sf * omega[2]
    out[2] = psi_dot


def euler_accelerations(phi: float, theta: float, eta: np.ndarray, omega_dot: np.ndarray) -> np.ndarray:
    """d/dt [phi_dot, theta_dot, psi_dot] (rad/s^2) = E^-1 (omega_dot - dE/dt eta) for Euler
    rates eta and the body angular acceleration omega_dot (B, rad/s^2)."""
    cf, sf = np.cos(phi), np.sin(phi)
    ct, st = np.cos(theta), np.sin(theta)
    phd, thd, psd = eta
    Ed_eta = np.array([-ct * thd * psd,
                       -sf * phd * thd + (cf * ct * phd - sf * st * thd) * psd,
                       -cf * phd * thd - (sf * ct * phd + cf * st * thd) * psd])
    out = np.empty(3)
    euler_rates_into(phi, theta, np.asarray(omega_dot, float) - Ed_eta, out)
    return out


def rotation_zyx(phi: float, theta: float, psi: float) -> np.ndarray:
    """R_WB = Rz(psi) Ry(theta) Rx(phi) (3x3)."""
    R = np.empty((3, 3))
    rotation_zyx_into(phi, theta, psi, R)
    return R


def euler_rate_matrix(phi: float, theta: float) -> np.ndarray:
    """E(phi, theta) (3x3) with omega_B = E [phi_dot, theta_dot, psi_dot]."""
    E = np.empty((3, 3))
    euler_rate_matrix_into(phi, theta, E)
    return E


def rot_x(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def rot_y(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


@dataclass(frozen=True)
class BodyState:
    """One rigid body of the chain: CoM position/velocity in W, orientation, angular velocity."""
    mass: float  # kg
    inertia: np.ndarray  # (3,) principal moments in the body's own frame, kg m^2
    pos_w: np.ndarray  # CoM, m
    vel_w: np.ndarray  # CoM velocity, m/s
    R_w: np.ndarray  # own frame -> W
    omega_w: np.ndarray  # angular velocity in W, rad/s


def body_chain(q: np.ndarray, qd: np.ndarray, airframe) -> list[BodyState]:
    """Body, s2, s1 and motor assembly for generalized coordinates q and rates qd."""
    x, y, z, phi, theta, psi, thp, thr = q
    g = airframe.geometry
    a1, a2, a3 = (np.array([0.0, 0.0, d]) for d in (g.d1, g.d2, g.d3))
    R_b = rotation_zyx(phi, theta, psi)
    R_1 = R_b @ rot_y(thp)
    R_m = R_1 @ rot_x(thr)
    w_b = R_b @ (euler_rate_matrix(phi, theta) @ qd[3:6])
    w_1 = w_b + R_b @ np.array([0.0, qd[6], 0.0])
    w_m = w_1 + R_1 @ np.array([qd[7], 0.0, 0.0])
    r_b, v_b = np.array([x, y, z]), np.asarray(qd[:3], float)
    r_2 = r_b + R_b @ a3
    v_2 = v_b + np.cross(w_b, R_b @ a3)
    r_1 = r_2 + R_1 @ a2
    v_1 = v_2 + np.cross(w_1, R_1 @ a2)
    r_m = r_1 + R_m @ a1
    v_m = v_1 + np.cross(w_m, R_m @ a1)
    spec = [(airframe.body, r_b, v_b, R_b, w_b), (airframe.arm_s2, r_2, v_2, R_b, w_b),
            (airframe.arm_s1, r_1, v_1, R_1, w_1), (airframe.motor, r_m, v_m, R_m, w_m)]
    return [BodyState(rb.mass, np.array(rb.inertia), r, v, R, w) for rb, r, v, R, w in spec]


def momentum(q: np.ndarray, qd: np.ndarray, airframe) -> tuple[np.ndarray, np.ndarray]:
    """Total linear momentum (kg m/s) and angular momentum about the W origin (kg m^2/s), in W."""
    P = np.zeros(3)
    L = np.zeros(3)
    for b in body_chain(q, qd, airframe):
        P += b.mass * b.vel_w
        L += b.mass * np.cross(b.pos_w, b.vel_w) + b.R_w @ (b.inertia * (b.R_w.T @ b.omega_w))
    return P, L
