"""The controller's state (paper frames) from the estimators: the EKF (NED/FRD) for the body,
a small Kalman filter per hinge for the servo encoders.

q = [x, y, z, phi, theta, psi, theta_p, theta_r] in W (z-up ENU) with ZYX Euler angles, qd
their rates (Euler rates, not body rates), as ``coax_model.derive`` defines them.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np
from scipy.linalg import solve_discrete_are

from coax_model import frames
from coax_model.airframe import Airframe
from coax_model.kinematics import euler_rate_matrix
from coax_model.samples import ServoSample

from .control.design import discretize
from .estimator import Ekf, EkfConfig, Estimate

HINGE_ACCEL_STD = 30.0  # rad/s^2: white angular acceleration the hinge observer allows


def ekf_config(airframe: Airframe, base: EkfConfig = EkfConfig()) -> EkfConfig:
    """The EKF's tuning with what it must know of the vehicle and the site from the airframe
    file: gravity, the magnetic field's declination and inclination, the GPS delay, and the
    CoM height while it aligns on its landing gear."""
    s = airframe.sensors
    return dataclasses.replace(
        base, gravity_mps2=airframe.environment.g,
        mag_declination_rad=math.radians(s.mag.declination_deg),
        mag_inclination_rad=math.radians(s.mag.inclination_deg),
        gps_delay_s=s.gps.delay_s, align_height_m=airframe.rest_height)


class HingeObserver:
    """Steady-state Kalman filter on [angle, rate] of both hinges, driven by the servo torques.

    Model (hover linearization, per hinge): angle_dd = a angle + b tau, discretized with a
    zero-order hold on the torque that acted during the last period. ``angle_std`` is the
    encoder noise (rad), ``accel_std`` the white angular acceleration the model misses
    (coupling, nonlinearity; rad/s^2). Gains are computed once.
    """

    def __init__(self, dt: float, a: np.ndarray, b: np.ndarray, angle_std: float, accel_std: float):
        H = np.array([[1.0, 0.0]])
        self.F, self.G, self.gain = [], [], []
        for ai, bi in zip(a, b):
            Ad, Bd = discretize(np.array([[0.0, 1.0], [ai, 0.0]]), np.array([[0.0], [bi]]), dt)
            W = np.array([[0.5 * dt * dt], [dt]])
            P = solve_discrete_are(Ad.T, H.T, accel_std**2 * (W @ W.T), np.array([[angle_std**2]]))
            self.F.append(Ad)
            self.G.append(Bd.ravel())
            self.gain.append((P @ H.T / (H @ P @ H.T + angle_std**2)).ravel())
        self.x = np.zeros((2, 2))  # rows: theta_p, theta_r; columns: angle, rate
        self.t: float | None = None

    def update(self, s: ServoSample, torques: np.ndarray) -> None:
        """Fuse encoder angles; ``torques`` = [tau_p, tau_r] that acted since the last sample."""
        for i in range(2):
            if self.t is None:
                self.x[i] = (s.angles[i], 0.0)
                continue
            x = self.F[i] @ self.x[i] + self.G[i] * torques[i]
            self.x[i] = x + self.gain[i] * (s.angles[i] - x[0])
        self.t = s.t

    @property
    def angles(self) -> np.ndarray:
        return self.x[:, 0]

    @property
    def rates(self) -> np.ndarray:
        return self.x[:, 1]


class EkfStateSource:
    """Sensor samples in, the controller's (q, qd) out: the EKF plus the hinge observer."""

    def __init__(self, airframe: Airframe, A: np.ndarray, B: np.ndarray, home: frames.Home = frames.Home(),
                 config: EkfConfig | None = None):
        """(A, B): the hover linearization (16 states, 4 inputs) the hinge observer uses."""
        self.ekf = Ekf(config or ekf_config(airframe), home)
        s = airframe.sensors.servo
        step = 2 * math.pi / 2**s.resolution_bits
        self.hinges = HingeObserver(1.0 / s.rate_hz, np.array([A[14, 6], A[15, 7]]), np.array([B[14, 0], B[15, 1]]),
                                    math.hypot(s.noise_rad, step / math.sqrt(12)), HINGE_ACCEL_STD)
        self.torques = np.zeros(2)  # servo torques acting now (set by the flight stack), N m

    def handle(self, sample) -> None:
        if isinstance(sample, ServoSample):
            self.hinges.update(sample, self.torques)
        else:
            self.ekf.handle(sample)

    @property
    def ready(self) -> bool:
        """Aligned and every fused sensor healthy (the preflight check)."""
        return self.ekf.aligned and self.hinges.t is not None and self.ekf.health.ok

    def state(self) -> tuple[np.ndarray, np.ndarray]:
        return paper_state(self.ekf.estimate, self.hinges.angles, self.hinges.rates)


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
