"""Data that crosses between simulator and flight stack (in process or as MAVLink), in
MAVLink-ready frames and units: body FRD, local NED, WGS84. Times are simulation seconds.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class TruthSample:
    """Ground truth the simulator's sensors sample (paper frames: W z-up ENU, body FLU)."""
    t: float  # s
    pos_w: np.ndarray  # body CoM, m
    vel_w: np.ndarray  # m/s
    acc_w: np.ndarray  # body CoM acceleration, m/s^2 (gravity not included)
    R_wb: np.ndarray  # body FLU -> W
    omega_b: np.ndarray  # body rates, FLU, rad/s
    servo: np.ndarray  # [theta_p, theta_r], rad


@dataclass(frozen=True)
class ImuSample:
    t: float
    accel_frd: np.ndarray  # specific force, m/s^2 (at rest, level: [0, 0, -9.81])
    gyro_frd: np.ndarray  # rad/s


@dataclass(frozen=True)
class BaroSample:
    t: float
    pressure_pa: float  # absolute static pressure, Pa
    temperature_c: float  # deg C
    pressure_alt_m: float  # ISA altitude of pressure_pa, m AMSL


@dataclass(frozen=True)
class MagSample:
    t: float
    field_frd_gauss: np.ndarray  # Earth field in the body frame, gauss


@dataclass(frozen=True)
class GpsSample:
    t: float  # time of delivery; the fix is valid at t - delay (the receiver's latency)
    lat_deg: float
    lon_deg: float
    alt_m: float  # AMSL
    vel_ned: np.ndarray  # m/s
    fix_type: int  # 0-1 none, 2 2D, 3 3D
    eph_m: float  # horizontal accuracy, m
    epv_m: float  # vertical accuracy, m
    satellites: int


@dataclass(frozen=True)
class ServoSample:
    """Servo encoder angles of the two pendulum hinges."""
    t: float
    angles: np.ndarray  # [theta_p, theta_r], rad


@dataclass(frozen=True)
class BatterySample:
    """The battery monitor (BATTERY_STATUS): what a power module measures on the pack, and
    the simulator's own charge count. Unknown values are NaN (MAVLink's -1 / UINT16_MAX)."""
    t: float
    voltage_v: float  # pack voltage under load, V
    current_a: float  # drawn from the pack, A
    used_mah: float  # charge drawn since start, mAh
    remaining: float  # state of charge, 0..1
