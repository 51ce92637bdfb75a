"""Every frame and unit conversion of the project, in one place.

Frames:
- W: the paper's inertial frame, z up. We fix its horizontal axes as ENU (x east, y north).
- B: the paper's body frame, x forward, y left, z up (FLU). R_WB = Rz(psi) Ry(theta) Rx(phi).
- NED: MAVLink's local frame (x north, y east, z down), origin at home.
- FRD: MAVLink's body frame (x forward, y right, z down).
- WGS84 geodetic (lat, lon in deg, alt in m above the ellipsoid, used as AMSL here), through
  pymap3d about the home position.

Quaternions are [w, x, y, z] (MAVLink order), rotating body vectors into the local frame.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pymap3d
from numpy.typing import ArrayLike

from coax_model.jit import jit
from coax_model.kinematics import quat_rotation_into

# Constant axis permutations (each is its own inverse).
ENU_TO_NED = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
FLU_TO_FRD = np.diag([1.0, -1.0, -1.0])


_SWAP_XY = np.array([1, 0, 2])
_FLIP_Z = np.array([1.0, 1.0, -1.0])
_FLIP_YZ = np.array([1.0, -1.0, -1.0])


def enu_to_ned(v_enu: np.ndarray) -> np.ndarray:
    """Vector(s) from W (ENU, z up) to NED; works on (3,) or (n, 3)."""
    return np.asarray(v_enu, float)[..., _SWAP_XY] * _FLIP_Z


ned_to_enu = enu_to_ned  # the permutation is an involution


def flu_to_frd(v_flu: np.ndarray) -> np.ndarray:
    """Body vector(s) from FLU (the paper's body frame) to FRD."""
    return np.asarray(v_flu, float) * _FLIP_YZ


frd_to_flu = flu_to_frd


def R_ned_frd_from_R_wb(R_wb: np.ndarray) -> np.ndarray:
    """Attitude in MAVLink frames (FRD body -> NED) from the paper's R_WB (FLU body -> ENU)."""
    return ENU_TO_NED @ R_wb @ FLU_TO_FRD


R_wb_from_R_ned_frd = R_ned_frd_from_R_wb  # both maps are conjugations by involutions


def euler_zyx_from_R(R: np.ndarray) -> tuple[float, float, float]:
    """(roll, pitch, yaw), rad, with R = Rz(yaw) Ry(pitch) Rx(roll); valid for |pitch| < 90 deg."""
    pitch = float(np.arcsin(np.clip(-R[2, 0], -1.0, 1.0)))
    roll = float(np.arctan2(R[2, 1], R[2, 2]))
    yaw = float(np.arctan2(R[1, 0], R[0, 0]))
    return roll, pitch, yaw


def euler_ned_from_paper(phi: float, theta: float, psi: float) -> tuple[float, float, float]:
    """MAVLink (roll, pitch, yaw) in FRD/NED from the paper's (phi, theta, psi) in FLU/ENU.

    roll = phi, pitch = -theta (the paper's positive theta tilts the nose down), yaw = pi/2 - psi
    (heading from north, clockwise), wrapped to (-pi, pi].
    """
    return phi, -theta, wrap_pi(np.pi / 2 - psi)


def euler_paper_from_ned(roll: float, pitch: float, yaw: float) -> tuple[float, float, float]:
    """Inverse of :func:`euler_ned_from_paper`."""
    return roll, -pitch, wrap_pi(np.pi / 2 - yaw)


def wrap_pi(a: float) -> float:
    """Angle wrapped to [-pi, pi), rad."""
    return float((a + np.pi) % (2 * np.pi) - np.pi)


def quat_from_R(R: np.ndarray) -> np.ndarray:
    """Unit quaternion [w, x, y, z] (w >= 0) of a rotation matrix."""
    tr = np.trace(R)
    if tr > 0:
        s = 2.0 * np.sqrt(1.0 + tr)
        wxyz = [0.25 * s, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s]
    else:
        i = int(np.argmax(np.diag(R)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * np.sqrt(1.0 + R[i, i] - R[j, j] - R[k, k])
        wxyz = [0.0] * 4
        wxyz[0] = (R[k, j] - R[j, k]) / s
        wxyz[1 + i] = 0.25 * s
        wxyz[1 + j] = (R[j, i] + R[i, j]) / s
        wxyz[1 + k] = (R[k, i] + R[i, k]) / s
    q = np.array(wxyz)
    return q if q[0] >= 0 else -q


@jit
def R_from_unit_quat(q: np.ndarray) -> np.ndarray:
    """Rotation matrix of a unit quaternion [w, x, y, z] (compiled; the EKF's kernels use it)."""
    R = np.empty((3, 3))
    quat_rotation_into(q, R)
    return R


def R_from_quat(q: np.ndarray) -> np.ndarray:
    """Rotation matrix of a quaternion [w, x, y, z] (normalised here)."""
    q = np.asarray(q, float)
    return R_from_unit_quat(q / np.linalg.norm(q))


@dataclass(frozen=True)
class Home:
    """Geodetic origin of the local frames: lat, lon (deg), alt (m AMSL)."""
    lat_deg: float = 47.397742
    lon_deg: float = 8.545594
    alt_m: float = 488.0


def ned_to_geodetic(ned: np.ndarray, home: Home) -> tuple[float, float, float]:
    """(lat deg, lon deg, alt m) of a NED position (m) about home (WGS84, pymap3d)."""
    lat, lon, alt = pymap3d.ned2geodetic(ned[0], ned[1], ned[2], home.lat_deg, home.lon_deg, home.alt_m)
    return float(lat), float(lon), float(alt)


def geodetic_to_ned(lat_deg: ArrayLike, lon_deg: ArrayLike, alt_m: ArrayLike, home: Home) -> np.ndarray:
    """NED position (m) about home of a geodetic point (WGS84, pymap3d); arrays of points give
    (3, n)."""
    return np.array(pymap3d.geodetic2ned(lat_deg, lon_deg, alt_m, home.lat_deg, home.lon_deg, home.alt_m))


class GeodeticMap:
    """NED (m, about home) -> WGS84 (lat, lon deg, height m): the same map as
    ned_to_geodetic (pymap3d), in closed form with scalar math (Heikkinen), ~25x faster;
    agrees to < 1e-9 deg and < 1e-6 m within tens of km (tests/coax_link/test_wire.py).
    For per-step use (ground truth, telemetry); ``geodetic_map(home)`` caches one per home."""

    A = 6378137.0
    F = 1 / 298.257223563

    def __init__(self, home: Home):
        a, f = self.A, self.F
        self.b = a * (1 - f)
        self.e2 = f * (2 - f)
        self.ep2 = (a * a - self.b * self.b) / (self.b * self.b)
        lat, lon = math.radians(home.lat_deg), math.radians(home.lon_deg)
        sl, cl, so, co = math.sin(lat), math.cos(lat), math.sin(lon), math.cos(lon)
        n = a / math.sqrt(1 - self.e2 * sl * sl)
        self.x0 = (n + home.alt_m) * cl * co
        self.y0 = (n + home.alt_m) * cl * so
        self.z0 = (n * (1 - self.e2) + home.alt_m) * sl
        self.sl, self.cl, self.so, self.co = sl, cl, so, co

    def __call__(self, n: float, e: float, d: float) -> tuple[float, float, float]:
        sl, cl, so, co = self.sl, self.cl, self.so, self.co
        u = -d
        x = self.x0 - so * e - sl * co * n + cl * co * u
        y = self.y0 + co * e - sl * so * n + cl * so * u
        z = self.z0 + cl * n + sl * u
        a, b, e2 = self.A, self.b, self.e2
        p2 = x * x + y * y
        p = math.sqrt(p2)
        z2 = z * z
        F = 54.0 * b * b * z2
        G = p2 + (1 - e2) * z2 - e2 * (a * a - b * b)
        c = e2 * e2 * F * p2 / (G * G * G)
        s = (1 + c + math.sqrt(c * c + 2 * c)) ** (1.0 / 3.0)
        k = s + 1 + 1 / s
        P = F / (3 * k * k * G * G)
        Q = math.sqrt(1 + 2 * e2 * e2 * P)
        r0 = -P * e2 * p / (1 + Q) + math.sqrt(max(0.5 * a * a * (1 + 1 / Q) - P * (1 - e2) * z2 / (Q * (1 + Q))
                                                   - 0.5 * P * p2, 0.0))
        t = p - e2 * r0
        U = math.sqrt(t * t + z2)
        V = math.sqrt(t * t + (1 - e2) * z2)
        zz = b * b * z / (a * V)
        h = U * (1 - b * b / (a * V))
        lat = math.atan2(z + self.ep2 * zz, p)
        lon = math.atan2(y, x)
        return math.degrees(lat), math.degrees(lon), h


_GEODETIC_CACHE: dict[Home, GeodeticMap] = {}


def geodetic_map(home: Home) -> GeodeticMap:
    g = _GEODETIC_CACHE.get(home)
    if g is None:
        g = _GEODETIC_CACHE[home] = GeodeticMap(home)
    return g
