"""The controller's state (paper frames) from the estimators: the EKF (NED/FRD) for the body,
a small Kalman filter per hinge for the servo encoders.

q = [x, y, z, phi, theta, psi, theta_p, theta_r] in W (z-up ENU) with ZYX Euler angles, qd
their rates (Euler rates, not body rates), as ``coax_model.derive`` defines them.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from scipy.linalg import solve_discrete_are

from autopilot.flight.control.design import discretize
from autopilot.flight.estimator import Ekf, EkfConfig, SensorHealth
from autopilot.flight.estimator.kernels import GYRO_BIAS, POS, QUAT, VEL
from autopilot.parameters import param
from coax_model import frames
from coax_model.airframe import Airframe
from coax_model.jit import jit
from coax_model.kinematics import euler_rate_matrix
from coax_model.samples import BaroSample, GpsSample, MagSample, ServoSample

if TYPE_CHECKING:  # the link's decoded message type; the flight core does not import the link
    from coax_link.wire import GroundTruth

HINGE_ACCEL_STD = 30.0  # rad/s^2: white angular acceleration the hinge observer allows
SENSOR_NAMES = ("gyro", "accel", "mag", "baro", "gps")  # EkfStateSource.sensor_health's keys
PARAM_GROUP = "Coax Estimator"
EKF2 = "EKF2"  # QGroundControl's group of PX4's estimator parameters


@dataclass(frozen=True)
class AidingConfig:
    """Which aiding sensors the EKF fuses, and how long it dead-reckons without position aiding
    (``EkfStateSource.set_fusion``)."""
    gps: bool = param("COAX_EKF_GPS", True, 0, 1, "", "EKF fuses the GPS (1) or ignores it (0)", group=PARAM_GROUP)
    baro: bool = param("COAX_EKF_BARO", True, 0, 1, "", "EKF fuses the barometer (1) or ignores it (0)",
                       group=PARAM_GROUP)
    mag: bool = param("COAX_EKF_MAG", True, 0, 1, "", "EKF fuses the magnetometer (1) or ignores it (0); it takes "
                      "its initial heading from it, so keep it on until aligned", group=PARAM_GROUP)
    no_aid_timeout_us: int = param("EKF2_NOAID_TOUT", 5_000_000, 500_000, 10_000_000, "us",
                                   "maximum inertial dead-reckoning time: the horizontal position needs a GPS "
                                   "sample fused at most this long ago", group=EKF2)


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
        for ai, bi in zip(a, b, strict=True):
            Ad, Bd = discretize(np.array([[0.0, 1.0], [ai, 0.0]]), np.array([[0.0], [bi]]), dt)
            W = np.array([[0.5 * dt * dt], [dt]])
            P = solve_discrete_are(Ad.T, H.T, accel_std**2 * (W @ W.T), np.array([[angle_std**2]]))
            self.F.append(Ad)
            self.G.append(Bd.ravel())
            self.gain.append((P @ H.T / (H @ P @ H.T + angle_std**2)).ravel())
        self._F = [tuple(map(tuple, F.tolist())) for F in self.F]  # as Python floats, for update()
        self._G = [tuple(G.tolist()) for G in self.G]
        self._K = [tuple(k.tolist()) for k in self.gain]
        self.x = np.zeros((2, 2))  # rows: theta_p, theta_r; columns: angle, rate
        self.t: float | None = None

    @classmethod
    def for_airframe(cls, airframe: Airframe, A: np.ndarray, B: np.ndarray) -> HingeObserver:
        """The observer for the airframe's hinge encoders; (A, B): the hover linearization (16
        states, 4 inputs)."""
        s = airframe.sensors.servo
        step = 2 * math.pi / 2**s.resolution_bits
        return cls(1.0 / s.rate_hz, np.array([A[14, 6], A[15, 7]]), np.array([B[14, 0], B[15, 1]]),
                   math.hypot(s.noise_rad, step / math.sqrt(12)), HINGE_ACCEL_STD)

    def update(self, s: ServoSample, torques: np.ndarray) -> None:
        """Fuse encoder angles; ``torques`` = [tau_p, tau_r] that acted since the last sample."""
        x = self.x
        if self.t is None:
            x[0, 0], x[1, 0] = s.angles
            x[:, 1] = 0.0
        else:  # x <- F x + G tau, then x += gain (angle - x_angle); scalar: it runs every step
            for i, ((f00, f01), (f10, f11)), (g0, g1), (k0, k1) in zip((0, 1), self._F, self._G, self._K, strict=True):
                a, r, tau = x[i, 0], x[i, 1], float(torques[i])
                a, r = f00 * a + f01 * r + g0 * tau, f10 * a + f11 * r + g1 * tau
                e = float(s.angles[i]) - a
                x[i, 0], x[i, 1] = a + k0 * e, r + k1 * e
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
        self.hinges = HingeObserver.for_airframe(airframe, A, B)
        self.torques = np.zeros(2)  # servo torques acting now (set by the flight stack), N m
        self.fuse: dict[type, bool] = {}
        self.aiding = AidingConfig()
        self.set_fusion(self.aiding)

    def set_fusion(self, aiding: AidingConfig) -> None:
        """Which aiding sensors the EKF fuses (a switched-off one is ignored and leaves the
        preflight check) and the dead-reckoning limit of ``horizontal_aiding``."""
        self.aiding = aiding
        self.fuse = {GpsSample: aiding.gps, BaroSample: aiding.baro, MagSample: aiding.mag}

    def reset(self) -> None:
        """A new filter, aligning again from the next samples (the vehicle must rest); the hinge
        observer and the fusion switches stay."""
        self.ekf = Ekf(self.ekf.config, self.ekf.home)

    def handle(self, sample) -> None:
        if isinstance(sample, ServoSample):
            self.hinges.update(sample, self.torques)
        elif self.fuse.get(type(sample), True):
            self.ekf.handle(sample)

    @property
    def ready(self) -> bool:
        """Aligned and every fused sensor healthy (the preflight check)."""
        if not (self.ekf.aligned and self.hinges.t is not None):
            return False
        h = self.ekf.health
        fused = ((self.fuse[GpsSample], h.gps), (self.fuse[BaroSample], h.baro), (self.fuse[MagSample], h.mag))
        return all(status.health is SensorHealth.OK for on, status in fused if on)

    @property
    def fault(self) -> str | None:
        """Why the estimate cannot be trusted (``Ekf.fault``), None while it is healthy."""
        return self.ekf.fault()

    def sensor_health(self) -> dict[str, SensorHealth]:
        """Each sensor (SENSOR_NAMES) as the EKF sees it: gyro and accel OK or TIMED_OUT
        (``EkfHealth.imu_lost``), mag, baro and gps their ``SensorHealth``."""
        h = self.ekf.health
        return {"gyro": SensorHealth.TIMED_OUT if "gyro" in h.imu_lost else SensorHealth.OK,
                "accel": SensorHealth.TIMED_OUT if "accel" in h.imu_lost else SensorHealth.OK,
                "mag": h.mag.health, "baro": h.baro.health, "gps": h.gps.health}

    @property
    def sensor_failures(self) -> tuple[str, ...]:
        """The sensors the EKF has dropped though it is set to fuse them, in SENSOR_NAMES order:
        a gyro or accel lost (held past imu_timeout_s: also ``fault``), a mag, baro or gps FAILED
        by its innovation gate or TIMED_OUT (not a fault: the filter flies on without it; no
        baro: height from GPS). A sensor switched off (``switched_off``) is none of them."""
        off = self.switched_off
        return tuple(name for name, health in self.sensor_health().items()
                     if health in (SensorHealth.FAILED, SensorHealth.TIMED_OUT) and name not in off)

    @property
    def switched_off(self) -> tuple[str, ...]:
        """The aiding sensors not fused because COAX_EKF_GPS / _BARO / _MAG is 0."""
        return tuple(name for name, on in (("mag", self.aiding.mag), ("baro", self.aiding.baro),
                                           ("gps", self.aiding.gps)) if not on)

    @property
    def horizontal_aiding(self) -> bool:
        """A GPS sample was fused at most EKF2_NOAID_TOUT ago (PX4: beyond it the EKF has
        dead-reckoned too long and its horizontal position is no longer valid)."""
        return self.ekf.since_fused("gps") <= self.aiding.no_aid_timeout_us * 1e-6

    def state(self) -> tuple[np.ndarray, np.ndarray]:
        """(q, qd) in the paper's frames (new arrays)."""
        q, qd = np.empty(8), np.empty(8)
        x, gyro = self.ekf.output_state()
        paper_state_into(x, gyro, self.hinges.x, q, qd)
        return q, qd


class TruthStateSource:
    """The true state over the simulator link (a split ``--estimator truth`` flight): the last
    HIL_STATE_QUATERNION (``ground_truth``, a decoded ``wire.GroundTruth``: NED/FRD, WGS84) for
    the body, the hinge observer over the encoders for the hinges; (q, qd) in the paper's frames
    via coax_model.frames. Quantised as the message is (1e-7 deg, 1 mm, 1 cm/s, float32)."""

    def __init__(self, airframe: Airframe, A: np.ndarray, B: np.ndarray, home: frames.Home = frames.Home()):
        self.home = home
        self.hinges = HingeObserver.for_airframe(airframe, A, B)
        self.ground_truth: GroundTruth | None = None  # set by the link
        self.torques = np.zeros(2)  # servo torques acting now (set by the link), N m

    def handle(self, sample: ServoSample) -> None:
        self.hinges.update(sample, self.torques)

    @property
    def ready(self) -> bool:
        return self.ground_truth is not None and self.hinges.t is not None

    def state(self) -> tuple[np.ndarray, np.ndarray]:
        """(q, qd) in the paper's frames (new arrays); call once ``ready``."""
        gt = self.ground_truth
        if gt is None:
            raise RuntimeError("no ground truth received yet (state() before ready)")
        q, qd = np.empty(8), np.empty(8)
        q[:3] = frames.ned_to_enu(frames.geodetic_to_ned(gt.lat_deg, gt.lon_deg, gt.alt_m, self.home))
        qd[:3] = frames.ned_to_enu(gt.vel_ned)
        q[3:6] = frames.euler_zyx_from_R(frames.R_wb_from_R_ned_frd(frames.R_from_quat(gt.quat_ned_frd)))
        qd[3:6] = np.linalg.solve(euler_rate_matrix(q[3], q[4]), frames.frd_to_flu(gt.rates_frd))
        q[6:], qd[6:] = self.hinges.angles, self.hinges.rates
        return q, qd


@jit
def paper_state_into(x: np.ndarray, gyro_frd: np.ndarray, hinges: np.ndarray, q: np.ndarray,
                     qd: np.ndarray) -> None:
    """(q, qd) in the paper's frames into q, qd (8,) from the EKF's nominal state x (N_NOMINAL,:
    its POS, VEL, QUAT and GYRO_BIAS; layout in estimator.kernels), the gyro reading (FRD,
    rad/s) and the hinge states (2, 2: rows theta_p, theta_r; columns angle, rate). The maps of
    coax_model.frames (NED -> ENU, R_wb_from_R_ned_frd, euler_zyx_from_R, FRD -> FLU) and the
    inverse of kinematics.euler_rate_matrix, written out on scalars because this runs every step
    (tests/autopilot/flight/test_ekf.py checks them against those functions)."""
    p, v, quat, bias = x[POS], x[VEL], x[QUAT], x[GYRO_BIAS]
    q[0], q[1], q[2] = p[1], p[0], -p[2]
    qd[0], qd[1], qd[2] = v[1], v[0], -v[2]
    w, a, b, c = quat[0], quat[1], quat[2], quat[3]
    n = math.sqrt(w * w + a * a + b * b + c * c)
    w, a, b, c = w / n, a / n, b / n, c / n
    # R_wb = ENU_TO_NED R_ned_frd FLU_TO_FRD:
    # R_wb[0,0] = R[1,0], R_wb[1,0] = R[0,0], R_wb[2,:] = (-R[2,0], R[2,1], R[2,2])
    r00, r10 = 1.0 - 2.0 * (b * b + c * c), 2.0 * (a * b + w * c)
    r20, r21, r22 = 2.0 * (a * c - w * b), 2.0 * (b * c + w * a), 1.0 - 2.0 * (a * a + b * b)
    phi = math.atan2(r21, r22)
    theta = math.asin(min(max(r20, -1.0), 1.0))
    q[3], q[4], q[5] = phi, theta, math.atan2(r00, r10)
    w0, w1, w2 = gyro_frd[0] - bias[0], -(gyro_frd[1] - bias[1]), -(gyro_frd[2] - bias[2])  # FLU body rates
    cf, sf, ct, st = math.cos(phi), math.sin(phi), math.cos(theta), math.sin(theta)
    psi_dot = (sf * w1 + cf * w2) / ct  # omega_B = E(phi, theta) [phi_dot, theta_dot, psi_dot]
    qd[3], qd[4], qd[5] = w0 + st * psi_dot, cf * w1 - sf * w2, psi_dot
    q[6], q[7] = hinges[0, 0], hinges[1, 0]
    qd[6], qd[7] = hinges[0, 1], hinges[1, 1]
