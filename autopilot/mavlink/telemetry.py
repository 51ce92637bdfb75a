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

from autopilot.commander.failsafe import FailsafeFlags
from autopilot.flight.estimator import SensorHealth
from autopilot.flight.state_estimate import EkfStateSource
from autopilot.mavlink.messages import (
    CAPABILITIES,
    FLIGHT_SW_VERSION,
    MAV_AUTOPILOT_PX4,
    MAV_TYPE_COAXIAL,
    MSG_ID_PROTOCOL_VERSION,
    protocol_version,
    sw_version,
)
from coax_link.wire import INT16_MAX, UINT8_MAX, UINT16_MAX, battery_fields, fitted, known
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
                | S.MAV_SYS_STATUS_AHRS | S.MAV_SYS_STATUS_SENSOR_BATTERY | S.MAV_SYS_STATUS_GEOFENCE)
PREARM_CHECK = S.MAV_SYS_STATUS_PREARM_CHECK  # 2^28: MAVSDK's is_armable
EXTENSION_USED = S.MAV_SYS_STATUS_EXTENSION_USED  # 2^31, as PX4 sets it
MAVLINK_VERSION = 3  # HEARTBEAT.mavlink_version, as pymavlink's heartbeat_encode sets it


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
    sensors_disabled: tuple[str, ...] = ()  # keys of SENSOR_BITS present but not in use (SYS_STATUS enabled bit clear)
    system_status: int = S.MAV_STATE_STANDBY  # HEARTBEAT's MAV_STATE (Commander.system_status)
    failsafe: FailsafeFlags = FailsafeFlags()  # what the commander's failsafes see (SYS_STATUS health bits)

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


def _cdeg(angle_rad: float) -> float:
    """A heading or course as MAVLink's centidegrees in [0, 36000); NaN if not finite."""
    return round(math.degrees(angle_rad) % 360.0 * 100) % 36000 if math.isfinite(angle_rad) else math.nan


def heartbeat(s: Snapshot, mav: mavlink.MAVLink) -> mavlink.MAVLink_message:
    return fitted(S.MAVLink_heartbeat_message, MAV_TYPE_COAXIAL, MAV_AUTOPILOT_PX4, s.base_mode, s.custom_mode,
                  s.system_status, MAVLINK_VERSION)


def attitude(s: Snapshot, mav: mavlink.MAVLink) -> mavlink.MAVLink_message:
    return fitted(S.MAVLink_attitude_message, s.ms, *s.euler, *s.omega_frd)


def attitude_quaternion(s: Snapshot, mav: mavlink.MAVLink) -> mavlink.MAVLink_message:
    return fitted(S.MAVLink_attitude_quaternion_message, s.ms, *s.quat, *s.omega_frd, (0.0, 0.0, 0.0, 0.0))


def local_position_ned(s: Snapshot, mav: mavlink.MAVLink) -> mavlink.MAVLink_message:
    return fitted(S.MAVLink_local_position_ned_message, s.ms, *s.pos_ned, *s.vel_ned)


def global_position_int(s: Snapshot, mav: mavlink.MAVLink) -> mavlink.MAVLink_message:
    """Position degE7 / mm, velocity cm/s NED (int16), heading cdeg (UINT16_MAX: unknown)."""
    v = s.vel_ned
    return fitted(S.MAVLink_global_position_int_message, s.ms, s.lat_deg * 1e7, s.lon_deg * 1e7,
                  s.alt_amsl_m * 1000, -s.pos_ned[2] * 1000, v[0] * 100, v[1] * 100, v[2] * 100,
                  _cdeg(s.euler[2]), unknown={"hdg": UINT16_MAX})


_GPS_UNKNOWN = {"eph": UINT16_MAX, "epv": UINT16_MAX, "vel": UINT16_MAX, "cog": UINT16_MAX,
                "satellites_visible": UINT8_MAX}


def gps_raw_int(s: Snapshot, mav: mavlink.MAVLink) -> mavlink.MAVLink_message:
    g, cls, nan = s.gps, S.MAVLink_gps_raw_int_message, math.nan
    if g is None:
        return fitted(cls, s.us, mavlink.GPS_FIX_TYPE_NO_GPS, 0, 0, 0, nan, nan, nan, nan, 0, unknown=_GPS_UNKNOWN)
    vh = math.hypot(g.vel_ned[0], g.vel_ned[1])
    cog = _cdeg(math.atan2(g.vel_ned[1], g.vel_ned[0]))
    return fitted(cls, g.t * 1e6, g.fix_type, g.lat_deg * 1e7, g.lon_deg * 1e7, g.alt_m * 1000, g.eph_m * 100,
                  g.epv_m * 100, vh * 100, cog, g.satellites, g.alt_m * 1000, g.eph_m * 1000, g.epv_m * 1000,
                  unknown=_GPS_UNKNOWN)


def sys_status(s: Snapshot, mav: mavlink.MAVLink) -> mavlink.MAVLink_message:
    """Every sensor present; enabled unless ``sensors_disabled`` (dropped by the EKF or switched
    off), healthy as ``sensors_healthy`` (PX4's onboard_control_sensors_present / _enabled /
    _health)."""
    present = EXTENSION_USED | CONTROL_BITS | PREARM_CHECK
    for bit in SENSOR_BITS.values():
        present |= bit
    enabled = present
    for name in s.sensors_disabled:
        enabled &= ~SENSOR_BITS[name]
    health = EXTENSION_USED | (CONTROL_BITS & ~failsafe_unhealthy(s.failsafe)) | (PREARM_CHECK if s.armable else 0)
    for name, ok in s.sensors_healthy.items():
        health |= SENSOR_BITS[name] if ok and not s.failsafe.simulator_link_lost else 0
    return fitted(S.MAVLink_sys_status_message, present, enabled, health, 0,
                  known(s.battery_v, 1000, UINT16_MAX - 1, UINT16_MAX), known(s.battery_a, 100, INT16_MAX),
                  known(s.battery_remaining, 100, 100), 0, 0, 0, 0, 0, 0)


def failsafe_unhealthy(f: FailsafeFlags) -> int:
    """The SYS_STATUS control bits the failsafes see unhealthy: the battery at a critical level or
    without telemetry; motor outputs with a detected motor or servo failure; XY position control
    without a valid global position; the AHRS with an unhealthy estimator or the stack's blind
    fallback; the geofence when breached. (The sensors all read unhealthy while the simulator
    link is lost: ``sys_status``.)"""
    bits = 0
    if f.battery_warning >= 2 or f.battery_unhealthy:
        bits |= S.MAV_SYS_STATUS_SENSOR_BATTERY
    if f.fd_motor_failure or f.fd_servo_failure:
        bits |= S.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
    if f.global_position_invalid:
        bits |= S.MAV_SYS_STATUS_SENSOR_XY_POSITION_CONTROL
    if f.estimator_fault or f.flight_stack_fallback:
        bits |= S.MAV_SYS_STATUS_AHRS
    if f.geofence_breached:
        bits |= S.MAV_SYS_STATUS_GEOFENCE
    return bits


def ekf_sensors(est: EkfStateSource) -> tuple[dict[str, bool], tuple[str, ...]]:
    """(healthy, disabled) of the SYS_STATUS sensors from the EKF: a sensor is healthy when OK
    (``EkfStateSource.sensor_health``: a gyro or accel lost, a mag, baro or gps rejected, FAILED
    or TIMED_OUT is not) and disabled when the EKF dropped it (``sensor_failures``) or it is
    switched off (``switched_off``)."""
    healthy = {name: health is SensorHealth.OK for name, health in est.sensor_health().items()}
    return healthy, est.sensor_failures + est.switched_off


def ekf_flags(est: EkfStateSource, solution: int) -> int:
    """ESTIMATOR_STATUS flags of the EKF given ``solution``, the flags of a healthy aided filter
    (PX4's EKF solution status): none before alignment; the solution flags only without a fault
    (``Ekf.fault``; PX4: filter_fault_status 0), the vertical ones only with a height source
    (``Ekf.height_source``); ESTIMATOR_GPS_GLITCH while fused GPS samples fail their gate
    (REJECTED or FAILED), ESTIMATOR_ACCEL_ERROR while the accel is lost."""
    ekf = est.ekf
    if not ekf.aligned:
        return 0
    flags = solution if ekf.fault() is None else 0
    if ekf.height_source is None:
        flags &= ~(S.ESTIMATOR_VELOCITY_VERT | S.ESTIMATOR_POS_VERT_ABS)
    health = est.sensor_health()
    if health["gps"] in (SensorHealth.REJECTED, SensorHealth.FAILED) and "gps" not in est.switched_off:
        flags |= S.ESTIMATOR_GPS_GLITCH
    if health["accel"] is not SensorHealth.OK:
        flags |= S.ESTIMATOR_ACCEL_ERROR
    return flags


def extended_sys_state(s: Snapshot, mav: mavlink.MAVLink) -> mavlink.MAVLink_message:
    return fitted(S.MAVLink_extended_sys_state_message, mavlink.MAV_VTOL_STATE_UNDEFINED, s.landed_state)


def home_position(s: Snapshot, mav: mavlink.MAVLink) -> mavlink.MAVLink_message:
    h = s.home
    x, y, z = frames.geodetic_to_ned(h.lat_deg, h.lon_deg, h.alt_m, s.origin)
    return fitted(S.MAVLink_home_position_message, h.lat_deg * 1e7, h.lon_deg * 1e7, h.alt_m * 1000,
                  x, y, z, (1.0, 0.0, 0.0, 0.0), 0.0, 0.0, 0.0, s.us)


def gps_global_origin(s: Snapshot, mav: mavlink.MAVLink) -> mavlink.MAVLink_message:
    h = s.origin
    return fitted(S.MAVLink_gps_global_origin_message, h.lat_deg * 1e7, h.lon_deg * 1e7, h.alt_m * 1000, s.us)


def vfr_hud(s: Snapshot, mav: mavlink.MAVLink) -> mavlink.MAVLink_message:
    v, yaw = s.vel_ned, s.euler[2]
    heading = round(math.degrees(yaw)) % 360 if math.isfinite(yaw) else 0  # deg, no "unknown" defined
    throttle = 100 * np.mean(s.actuators[2:]) / s.actuator_limits[2]
    return fitted(S.MAVLink_vfr_hud_message, 0.0, math.hypot(v[0], v[1]), heading, throttle, s.alt_amsl_m, -v[2])


def altitude(s: Snapshot, mav: mavlink.MAVLink) -> mavlink.MAVLink_message:
    rel = -s.pos_ned[2]
    return fitted(S.MAVLink_altitude_message, s.us, s.alt_amsl_m, s.alt_amsl_m, rel, rel, math.nan, rel)


def battery_status(s: Snapshot, mav: mavlink.MAVLink) -> mavlink.MAVLink_message:
    """The estimate, encoded as the simulator link encodes the pack (``coax_link.wire.battery_fields``)."""
    est = BatterySample(s.t, s.battery_v, s.battery_a, s.battery_used_mah, s.battery_remaining)
    return fitted(S.MAVLink_battery_status_message, *battery_fields(est))


def servo_output_raw(s: Snapshot, mav: mavlink.MAVLink) -> mavlink.MAVLink_message:
    """Actuators as PWM: 1500 +- 500 us over the symmetric servo-torque range, 1000-2000 over the rotor range."""
    a, lim = s.actuators, s.actuator_limits
    return fitted(S.MAVLink_servo_output_raw_message, s.us & 0xFFFFFFFF, 0, 1500 + 500 * a[0] / lim[0],
                  1500 + 500 * a[1] / lim[1], 1000 + 1000 * a[2] / lim[2], 1000 + 1000 * a[3] / lim[3], 0, 0, 0, 0)


def actuator_output_status(s: Snapshot, mav: mavlink.MAVLink) -> mavlink.MAVLink_message:
    """The actuators in SI: [tau_p N m, tau_r N m, w1 rad/s, w2 rad/s]."""
    return fitted(S.MAVLink_actuator_output_status_message, s.us, 4, [*s.actuators, *[0.0] * 28])


def estimator_status(s: Snapshot, mav: mavlink.MAVLink) -> mavlink.MAVLink_message:
    return fitted(S.MAVLink_estimator_status_message, s.us, s.est_flags, *s.est_ratios, 0.0, 0.0, *s.est_accuracy)


def mission_current(s: Snapshot, mav: mavlink.MAVLink) -> mavlink.MAVLink_message:
    total = s.mission_total if s.mission_total else UINT16_MAX
    return fitted(S.MAVLink_mission_current_message, s.mission_seq, total, s.mission_state, s.mission_mode)


def autopilot_version(s: Snapshot, mav: mavlink.MAVLink) -> mavlink.MAVLink_message:
    return fitted(S.MAVLink_autopilot_version_message, CAPABILITIES, sw_version(*FLIGHT_SW_VERSION), 0, 0, 0,
                  bytes(8), bytes(8), bytes(8), 0, 0, 0x434F4158_0000 + mav.srcSystem)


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
