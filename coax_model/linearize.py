"""Linear models of the rigid four-body system (python-control style: plain functions on arrays).

State X = [q, qd] (16), input u = [tau_p, tau_r, w1, w2]; frames as in ``coax_model.derive``.
"""
from __future__ import annotations

import numpy as np

from coax_model.dynamics import hover_u, input_jacobian_u, mass_matrix_at, rest_jacobian_q, rigid_qdd

N_X, N_U = 16, 4


def linearize(params: np.ndarray, q0: np.ndarray | None = None, u0: np.ndarray | None = None
              ) -> tuple[np.ndarray, np.ndarray]:
    """(A, B) of dX/dt = f(X, u) at a rest equilibrium (qd = 0), from the symbolic Jacobians.

    At rest M qdd = Q - G vanishes, so dqdd/dq = M^-1 d(Q - G)/dq, dqdd/du = M^-1 dQ/du and
    dqdd/dqd = 0 (velocity terms are quadratic). Defaults: q0 = 0, u0 = hover (eq. 22).
    """
    q0 = np.zeros(8) if q0 is None else np.asarray(q0, float)
    u0 = hover_u(params) if u0 is None else np.asarray(u0, float)
    M = mass_matrix_at(q0, params)
    dFq = np.empty((8, 8))
    dQu = np.empty((8, 4))
    rest_jacobian_q(q0, u0, params, dFq)
    input_jacobian_u(q0, u0, params, dQu)
    A = np.zeros((N_X, N_X))
    A[:8, 8:] = np.eye(8)
    A[8:, :8] = np.linalg.solve(M, dFq)
    B = np.zeros((N_X, N_U))
    B[8:, :] = np.linalg.solve(M, dQu)
    return A, B


def linearize_numeric(params: np.ndarray, X0: np.ndarray, u0: np.ndarray, eps: float = 1e-6
                      ) -> tuple[np.ndarray, np.ndarray]:
    """(A, B) by central differences of the full nonlinear rigid-body f(X, u), at any (X0, u0)."""
    def f(X, u):
        return np.concatenate([X[8:], rigid_qdd(X[:8], X[8:], u, params)])
    X0, u0 = np.asarray(X0, float), np.asarray(u0, float)
    A = np.empty((N_X, N_X))
    B = np.empty((N_X, N_U))
    for j in range(N_X):
        d = np.zeros(N_X)
        d[j] = eps
        A[:, j] = (f(X0 + d, u0) - f(X0 - d, u0)) / (2 * eps)
    for j in range(N_U):
        d = np.zeros(N_U)
        d[j] = eps * max(1.0, abs(u0[j]))
        B[:, j] = (f(X0, u0 + d) - f(X0, u0 - d)) / (2 * d[j])
    return A, B


def pbh_margins(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """PBH controllability test: for each eigenvalue lambda of A, the smallest singular value of
    [A - lambda I, B] relative to the largest. All margins well above round-off (1e-12)
    means controllable; a zero margin names an uncontrollable mode.

    Numerically sound where the rank of [B AB ... A^15 B] is not: that matrix spans ~20
    orders of magnitude for this vehicle.
    """
    n = A.shape[0]
    out = []
    for lam in np.linalg.eigvals(A):
        s = np.linalg.svd(np.hstack([A - lam * np.eye(n), B]), compute_uv=False)
        out.append(s[-1] / s[0])
    return np.array(out)
