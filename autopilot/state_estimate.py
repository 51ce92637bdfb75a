"""The controller's state (paper frames) from the estimators: the EKF (NED/FRD) for the body,
a small Kalman filter per hinge for the servo encoders.

q = [x, y, z, phi, theta, psi, theta_p, theta_r] in W (z-up ENU) with ZYX Euler angles, qd
their rates (Euler rates, not body rates), as ``coax_model.derive`` defines them.
"""
from __future__ import annotations

import numpy as np
from scipy.linalg import solve_discrete_are

from coax_model import frames
from coax_model.kinematics import euler_rate_matrix
from coax_model.samples import ServoSample

from .estimator import Estimate


class HingeObserver:
    """Steady-state Kalman filter on [angle, rate] of both hinges (constant-rate model).

    ``angle_std`` is the encoder noise (rad), ``accel_std`` the white angular acceleration the
    model allows (rad/s^2); the gain is computed once.
    """

    def __init__(self, dt: float, angle_std: float, accel_std: float):
        F = np.array([[1.0, dt], [0.0, 1.0]])
        G = np.array([[0.5 * dt * dt], [dt]])
        H = np.array([[1.0, 0.0]])
        P = solve_discrete_are(F.T, H.T, accel_std**2 * (G @ G.T), np.array([[angle_std**2]]))
        self.gain = (P @ H.T / (H @ P @ H.T + angle_std**2)).ravel()  # (2,)
        self.F = F
        self.x = np.zeros((2, 2))  # rows: theta_p, theta_r; columns: angle, rate
        self.t: float | None = None

    def update(self, s: ServoSample) -> None:
        if self.t is None:
            self.x[:, 0] = s.angles
        else:
            self.x = self.x @ self.F.T
            self.x += np.outer(s.angles - self.x[:, 0], self.gain)
        self.t = s.t

    @property
    def angles(self) -> np.ndarray:
        return self.x[:, 0]

    @property
    def rates(self) -> np.ndarray:
        return self.x[:, 1]


def paper_state(est: Estimate, hinge_angles: np.ndarray, hinge_rates: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray]:
    """(q, qd) in the paper's frames from an EKF estimate (NED/FRD) and hinge states."""
    q = np.empty(8)
    qd = np.empty(8)
    q[:3] = frames.ned_to_enu(est.pos_ned)
    qd[:3] = frames.ned_to_enu(est.vel_ned)
    R_wb = frames.R_wb_from_R_ned_frd(frames.R_from_quat(est.quat_ned_frd))
    q[3:6] = frames.euler_zyx_from_R(R_wb)
    omega_flu = frames.frd_to_flu(est.omega_frd)
    qd[3:6] = np.linalg.solve(euler_rate_matrix(q[3], q[4]), omega_flu)
    q[6:] = hinge_angles
    qd[6:] = hinge_rates
    return q, qd
