"""Telemetry messages from one snapshot of the vehicle (PX4's mavlink streams).

``Snapshot`` holds the vehicle's state in MAVLink's frames and units (NED about home, FRD body,
WGS84, SI); ``BUILDERS`` maps a message id to the function that encodes it from a snapshot. The
vehicle's paper-frame state is converted here, once per snapshot, with coax_model.frames.
"""
from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

from autopilot.mavlink.messages import (
    CAPABILITIES,
    FLIGHT_SW_VERSION,
    MAV_AUTOPILOT_PX4,
    MAV_TYPE_COAXIAL,
    MSG_ID_PROTOCOL_VERSION,
    protocol_version,
    sw_version,
)
from coax_link.wire import INT16_MAX, UINT16_MAX, battery_fields, known
from coax_model import frames
from coax_model.kinematics import euler_rate_matrix, rotation_zyx
from coax_model.samples import BatterySample, GpsSample

# SYS_STATUS sensor bits (MAV_SYS_STATUS_SENSOR)
S = mavlink
SENSOR_BITS = {"gyro": S.MAV_SYS_STATUS_SENSOR_3D_GYRO, "accel": S.MAV_SYS_STATUS_SENSOR_3D_ACCEL,
               "mag": S.MAV_SYS_STATUS_SENSOR_3D_MAG, "baro": S.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE,
               "gps": S.MAV_SYS_STATUS_SENSOR_GPS}
CONTROL_BITS = (S.MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL | S.MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION
                | S.MAV_SYS_STATUS_SENSOR_YAW_POSITION | S.MAV_SYS_STATUS_SENSOR_Z_ALTITUDE_CONTROL
                | S.MAV_SYS_STATUS_SENSOR_XY_POSITION_CONTROL | S.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
                | S.MAV_SYS_STATUS_AHRS | S.MAV_SYS_STATUS_SENSOR_BATTERY)
PREARM_CHECK = S.MAV_SYS_STATUS_PREARM_CHECK  # 2^28: MAVSDK's is_armable
EXTENSION_USED = S.MAV_SYS_STATUS_EXTENSION_USED  # 2^31, as PX4 sets it


@dataclass(frozen=True)
class Snapshot:
    t: float  # sim time, s
    pos_ned: np.ndarray  # m about home
    vel_ned: np.ndarray  # m/s
    quat: np.ndarray  # [w, x, y, z], FRD -> NED
    euler: tuple[float, float, float]  # roll, pitch, yaw (NED ZYX), rad
    omega_frd: np.ndarray  # body rates, rad/s
    lat_deg: float
    lon_deg: float
    alt_amsl_m: float
    home: frames.Home  # HOME_POSITION (reset at arming)
    origin: frames.Home  # the local NED frame's origin (GPS_GLOBAL_ORIGIN), fixed
    armed: bool
    base_mode: int
    custom_mode: int
    landed_state: int  # MAV_LANDED_STATE
    sensors_healthy: dict[str, bool]  # keys of SENSOR_BITS
    armable: bool
    gps: GpsSample | None
    actuators: np.ndarray  # [tau_p N m, tau_r N m, w1 rad/s, w2 rad/s] as commanded
    actuator_limits: np.ndarray  # magnitude limits of the same (N m, N m, rad/s, rad/s)
    battery_v: float  # the battery estimate (autopilot.flight.battery); NaN: unknown (no battery data)
    battery_a: float
    battery_remaining: float  # 0..1
    battery_used_mah: float
    mission_seq: int
    mission_total: int  # items, 0 if none
    mission_state: int  # MISSION_STATE
    mission_mode: int  # 1 while in Mission mode
    est_ratios: tuple[float, float, float, float]  # vel, pos horiz, pos vert, mag test ratios
    est_accuracy: tuple[float, float]  # pos horiz, pos vert 1-sigma, m
    est_flags: int  # ESTIMATOR_STATUS_FLAGS

    @property
    def ms(self) -> int:
        return int(round(self.t * 1000.0)) & 0xFFFFFFFF

    @property
    def us(self) -> int:
        return int(round(self.t * 1e6))


def paper_to_ned(q: np.ndarray, qd: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, tuple[float, float, float], np.ndarray]:
    """(pos_ned, vel_ned, quat FRD->NED, (roll, pitch, yaw), omega_frd) from the paper's (q, qd)."""
    R_ned_frd = frames.R_ned_frd_from_R_wb(rotation_zyx(q[3], q[4], q[5]))
    omega_flu = euler_rate_matrix(q[3], q[4]) @ qd[3:6]
    return (frames.enu_to_ned(q[:3]), frames.enu_to_ned(qd[:3]), frames.quat_from_R(R_ned_frd),
            frames.euler_zyx_from_R(R_ned_frd), frames.flu_to_frd(omega_flu))


def _i(x: float, lo: int = -(2**31), hi: int = 2**31 - 1) -> int:
    """A MAVLink integer field from a float: rounded, clamped, 0 if not finite (a diverged
    estimate must never stop the telemetry)."""
    return int(min(max(round(x), lo), hi)) if math.isfinite(x) else 0


def _u16(x: float) -> int:
    return _i(x, 0, UINT16_MAX)


def _degE7(x: float) -> int:
    return _i(x * 1e7)


def heartbeat(s: Snapshot, mav: mavlink.MAVLink) -> mavlink.MAVLink_message:
    status = mavlink.MAV_STATE_ACTIVE if s.armed else mavlink.MAV_STATE_STANDBY
    return mav.heartbeat_encode(MAV_TYPE_COAXIAL, MAV_AUTOPILOT_PX4, s.base_mode, s.custom_mode, status)


def attitude(s: Snapshot, mav: mavlink.MAVLink) -> mavlink.MAVLink_message:
    w = s.omega_frd
    return mav.attitude_encode(s.ms, *s.euler, w[0], w[1], w[2])


def attitude_quaternion(s: Snapshot, mav: mavlink.MAVLink) -> mavlink.MAVLink_message:
    w = s.omega_frd
    return mav.attitude_quaternion_encode(s.ms, *s.quat, w[0], w[1], w[2], (0.0, 0.0, 0.0, 0.0))


def local_position_ned(s: Snapshot, mav: mavlink.MAVLink) -> mavlink.MAVLink_message:
    return mav.local_position_ned_encode(s.ms, *s.pos_ned, *s.vel_ned)


def global_position_int(s: Snapshot, mav: mavlink.MAVLink) -> mavlink.MAVLink_message:
    v = s.vel_ned
    hdg = _i(math.degrees(s.euler[2]) % 360.0 * 100) % 36000
    return mav.global_position_int_encode(s.ms, _degE7(s.lat_deg), _degE7(s.lon_deg), _i(s.alt_amsl_m * 1000),
                                          _i(-s.pos_ned[2] * 1000), *(_i(c * 100) for c in v), hdg)


def gps_raw_int(s: Snapshot, mav: mavlink.MAVLink) -> mavlink.MAVLink_message:
    g = s.gps
    if g is None:
        u = UINT16_MAX
        return mav.gps_raw_int_encode(s.us, mavlink.GPS_FIX_TYPE_NO_GPS, 0, 0, 0, u, u, u, u, 0)
    vh = math.hypot(g.vel_ned[0], g.vel_ned[1])
    cog = _i(math.degrees(math.atan2(g.vel_ned[1], g.vel_ned[0])) % 360.0 * 100) % 36000
    return mav.gps_raw_int_encode(_i(g.t * 1e6), g.fix_type, _degE7(g.lat_deg), _degE7(g.lon_deg),
                                  _i(g.alt_m * 1000), _u16(g.eph_m * 100),
                                  _u16(g.epv_m * 100), _u16(vh * 100), cog, g.satellites,
                                  _i(g.alt_m * 1000), _i(g.eph_m * 1000), _i(g.epv_m * 1000))


def sys_status(s: Snapshot, mav: mavlink.MAVLink) -> mavlink.MAVLink_message:
    present = EXTENSION_USED | CONTROL_BITS | PREARM_CHECK
    for bit in SENSOR_BITS.values():
        present |= bit
    health = EXTENSION_USED | CONTROL_BITS | (PREARM_CHECK if s.armable else 0)
    for name, ok in s.sensors_healthy.items():
        health |= SENSOR_BITS[name] if ok else 0
    return mav.sys_status_encode(present, present, health, 0, known(s.battery_v, 1000, UINT16_MAX - 1, UINT16_MAX),
                                 known(s.battery_a, 100, INT16_MAX), known(s.battery_remaining, 100, 100),
                                 0, 0, 0, 0, 0, 0)


def extended_sys_state(s: Snapshot, mav: mavlink.MAVLink) -> mavlink.MAVLink_message:
    return mav.extended_sys_state_encode(mavlink.MAV_VTOL_STATE_UNDEFINED, s.landed_state)


def home_position(s: Snapshot, mav: mavlink.MAVLink) -> mavlink.MAVLink_message:
    h = s.home
    x, y, z = frames.geodetic_to_ned(h.lat_deg, h.lon_deg, h.alt_m, s.origin)
    return mav.home_position_encode(_degE7(h.lat_deg), _degE7(h.lon_deg), _i(h.alt_m * 1000),
                                    float(x), float(y), float(z), (1.0, 0.0, 0.0, 0.0), 0.0, 0.0, 0.0, s.us)


def gps_global_origin(s: Snapshot, mav: mavlink.MAVLink) -> mavlink.MAVLink_message:
    h = s.origin
    return mav.gps_global_origin_encode(_degE7(h.lat_deg), _degE7(h.lon_deg), _i(h.alt_m * 1000), s.us)


def vfr_hud(s: Snapshot, mav: mavlink.MAVLink) -> mavlink.MAVLink_message:
    v = s.vel_ned
    throttle = _u16(100 * np.mean(s.actuators[2:]) / s.actuator_limits[2])
    return mav.vfr_hud_encode(0.0, float(math.hypot(v[0], v[1])), _i(math.degrees(s.euler[2])) % 360,
                              throttle, s.alt_amsl_m, float(-v[2]))


def altitude(s: Snapshot, mav: mavlink.MAVLink) -> mavlink.MAVLink_message:
    rel = float(-s.pos_ned[2])
    return mav.altitude_encode(s.us, s.alt_amsl_m, s.alt_amsl_m, rel, rel, float("nan"), rel)


def battery_status(s: Snapshot, mav: mavlink.MAVLink) -> mavlink.MAVLink_message:
    """The estimate, encoded as the simulator link encodes the pack (``coax_link.wire.battery_fields``)."""
    est = BatterySample(s.t, s.battery_v, s.battery_a, s.battery_used_mah, s.battery_remaining)
    return mav.battery_status_encode(*battery_fields(est))


def servo_output_raw(s: Snapshot, mav: mavlink.MAVLink) -> mavlink.MAVLink_message:
    """Actuators as PWM: 1500 +- 500 us over the symmetric servo-torque range, 1000-2000 over the rotor range."""
    a, lim = s.actuators, s.actuator_limits
    pwm = [_u16(1500 + 500 * a[0] / lim[0]), _u16(1500 + 500 * a[1] / lim[1]),
           _u16(1000 + 1000 * a[2] / lim[2]), _u16(1000 + 1000 * a[3] / lim[3])]
    return mav.servo_output_raw_encode(s.us & 0xFFFFFFFF, 0, *pwm, 0, 0, 0, 0)


def actuator_output_status(s: Snapshot, mav: mavlink.MAVLink) -> mavlink.MAVLink_message:
    """The actuators in SI: [tau_p N m, tau_r N m, w1 rad/s, w2 rad/s]."""
    return mav.actuator_output_status_encode(s.us, 4, [float(x) for x in s.actuators] + [0.0] * 28)


def estimator_status(s: Snapshot, mav: mavlink.MAVLink) -> mavlink.MAVLink_message:
    return mav.estimator_status_encode(s.us, s.est_flags, *s.est_ratios, 0.0, 0.0, *s.est_accuracy)


def mission_current(s: Snapshot, mav: mavlink.MAVLink) -> mavlink.MAVLink_message:
    total = s.mission_total if s.mission_total else UINT16_MAX
    return mav.mission_current_encode(s.mission_seq, total, s.mission_state, s.mission_mode)


def autopilot_version(s: Snapshot, mav: mavlink.MAVLink) -> mavlink.MAVLink_message:
    sysid = mav.srcSystem
    return mav.autopilot_version_encode(CAPABILITIES, sw_version(*FLIGHT_SW_VERSION), 0, 0, 0, bytes(8), bytes(8),
                                        bytes(8), 0, 0, 0x434F4158_0000 + sysid)


def _protocol_version(s: Snapshot, mav: mavlink.MAVLink) -> mavlink.MAVLink_message:
    return protocol_version()


Builder = Callable[[Snapshot, mavlink.MAVLink], mavlink.MAVLink_message]  # a message from a snapshot, built by mav
BUILDERS: dict[int, Builder] = {
    mavlink.MAVLINK_MSG_ID_HEARTBEAT: heartbeat,
    mavlink.MAVLINK_MSG_ID_ATTITUDE: attitude,
    mavlink.MAVLINK_MSG_ID_ATTITUDE_QUATERNION: attitude_quaternion,
    mavlink.MAVLINK_MSG_ID_LOCAL_POSITION_NED: local_position_ned,
    mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: global_position_int,
    mavlink.MAVLINK_MSG_ID_GPS_RAW_INT: gps_raw_int,
    mavlink.MAVLINK_MSG_ID_SYS_STATUS: sys_status,
    mavlink.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: extended_sys_state,
    mavlink.MAVLINK_MSG_ID_HOME_POSITION: home_position,
    mavlink.MAVLINK_MSG_ID_GPS_GLOBAL_ORIGIN: gps_global_origin,
    mavlink.MAVLINK_MSG_ID_VFR_HUD: vfr_hud,
    mavlink.MAVLINK_MSG_ID_ALTITUDE: altitude,
    mavlink.MAVLINK_MSG_ID_BATTERY_STATUS: battery_status,
    mavlink.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW: servo_output_raw,
    mavlink.MAVLINK_MSG_ID_ACTUATOR_OUTPUT_STATUS: actuator_output_status,
    mavlink.MAVLINK_MSG_ID_ESTIMATOR_STATUS: estimator_status,
    mavlink.MAVLINK_MSG_ID_MISSION_CURRENT: mission_current,
    mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION: autopilot_version,
    MSG_ID_PROTOCOL_VERSION: _protocol_version,
}
