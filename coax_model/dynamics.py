"""Compiled rigid-body dynamics of the four-body model, in two forms of one Lagrangian:

- Euler coordinates (linearization, cross-checks): M(q) qdd + h(q, qd) = Q(q, u), q with ZYX
  Euler angles (singular at theta = +-pi/2);
- quasi-velocities (the plant integrates these): Mt(s) nu_dot + ht(s, nu) = Qt(zup, s, u), nu =
  [v_B, omega_B, theta_p_dot, theta_r_dot], s = [theta_p, theta_r], zup = [z, R_WB' e_z]
  (gravity is in Qt); no singularity.

The terms come from the symbolic derivation (``_generated.py``) and are compiled with numba
(``coax_model.jit``; ``COAX_NO_JIT=1`` runs them as plain Python).
Coordinates, inputs and frames: see ``coax_model.derive``.
"""
from __future__ import annotations

import numpy as np

from coax_model import _generated as gen
from coax_model.jit import jit

N_Q = 8
N_U = 4
mass_matrix = jit(gen.mass_matrix)
bias_forces = jit(gen.bias_forces)
input_forces = jit(gen.input_forces)
energy_terms = jit(gen.energy)
rest_jacobian_q = jit(gen.rest_jacobian_q)
input_jacobian_u = jit(gen.input_jacobian_u)
qv_mass_matrix = jit(gen.qv_mass_matrix)
qv_bias_forces = jit(gen.qv_bias_forces)
qv_applied_forces = jit(gen.qv_applied_forces)
qv_energy = jit(gen.qv_energy)


@jit
def solve_spd(A, b, out):
    """Solve A x = b for symmetric positive definite A (n x n) by Cholesky; A is overwritten."""
    n = b.shape[0]
    for j in range(n):
        s = A[j, j]
        for k in range(j):
            s -= A[j, k] * A[j, k]
        A[j, j] = np.sqrt(s)
        for i in range(j + 1, n):
            s = A[i, j]
            for k in range(j):
                s -= A[i, k] * A[j, k]
            A[i, j] = s / A[j, j]
    for i in range(n):
        s = b[i]
        for k in range(i):
            s -= A[i, k] * out[k]
        out[i] = s / A[i, i]
    for i in range(n - 1, -1, -1):
        s = out[i]
        for k in range(i + 1, n):
            s -= A[k, i] * out[k]
        out[i] = s / A[i, i]


@jit
def accelerations_into(q, qd, Q, p, M, h, out):
    """qdd = M(q)^-1 (Q - h(q, qd)) into out, using caller-owned scratch M (8x8) and h (8,)."""
    mass_matrix(q, p, M)
    bias_forces(q, qd, p, h)
    for i in range(N_Q):
        h[i] = Q[i] - h[i]
    solve_spd(M, h, out)


@jit
def qv_accelerations_into(s, nu, Q, p, M, h, out):
    """nu_dot = Mt(s)^-1 (Q - ht(s, nu)) into out, using caller-owned scratch M (8x8) and h (8,);
    Q holds every generalized force in the quasi-velocities (gravity included)."""
    qv_mass_matrix(s, p, M)
    qv_bias_forces(s, nu, p, h)
    for i in range(N_Q):
        h[i] = Q[i] - h[i]
    solve_spd(M, h, out)


@jit
def accelerations(q, qd, Q, p, out):
    """qdd = M(q)^-1 (Q - h(q, qd)) for a total generalized force Q (8,)."""
    accelerations_into(q, qd, Q, p, np.empty((N_Q, N_Q)), np.empty(N_Q), out)


def rigid_qdd(q, qd, u, p) -> np.ndarray:
    """Generalized accelerations of the free rigid system under inputs u (no contact, no stops)."""
    Q = np.empty(N_Q)
    input_forces(np.asarray(q, float), np.asarray(u, float), p, Q)
    out = np.empty(N_Q)
    accelerations(np.asarray(q, float), np.asarray(qd, float), Q, p, out)
    return out


def mass_matrix_at(q, p) -> np.ndarray:
    """M(q), 8 x 8."""
    M = np.empty((N_Q, N_Q))
    mass_matrix(np.asarray(q, float), p, M)
    return M


def energy(q, qd, p) -> tuple[float, float]:
    """(kinetic, gravitational potential) energy, J; potential is zero at z = 0 for every body."""
    out = np.empty(2)
    energy_terms(np.asarray(q, float), np.asarray(qd, float), p, out)
    return float(out[0]), float(out[1])


def hover_u(params: np.ndarray) -> np.ndarray:
    """The paper's eq. (22): u0 = [0, 0, w0, w0], w0 = sqrt(m_tot g / (2 kf)) rad/s."""
    g, m_tot, kf = params[0], params[1:5].sum(), params[20]
    w0 = np.sqrt(m_tot * g / (2.0 * kf))
    return np.array([0.0, 0.0, w0, w0])


def hover_input(airframe) -> np.ndarray:
    """Hover input of an airframe (eq. 22), [tau_p, tau_r, w1, w2]."""
    return hover_u(airframe.dynamics_params())
