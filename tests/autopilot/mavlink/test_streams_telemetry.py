"""Streams (rates in sim time, SET_MESSAGE_INTERVAL semantics) and telemetry encoding (units,
frames), through real packing and parsing."""
import math

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mavlink

from autopilot.commander.modes import Mode
from autopilot.mavlink import telemetry
from autopilot.mavlink.commands import command_params
from autopilot.mavlink.messages import CAPABILITIES, protocol_version
from autopilot.mavlink.streams import API_RATES_HZ, GCS_RATES_HZ, Streams
from coax_link import wire
from coax_model import frames
from coax_model.samples import GpsSample

M = mavlink


def roundtrip(msg, sysid=1):
    """Pack as the vehicle, parse as a fresh GCS parser would."""
    data = msg.pack(wire.new_mavlink(sysid, 1))
    (out,) = wire.new_mavlink(245, 190).parse_buffer(data)
    return out


def count_due(streams, msg_id, t_end, dt=0.004):
    return sum(msg_id in streams.due(k * dt) for k in range(int(round(t_end / dt))))


def test_default_rates_are_pxs_and_in_sim_time():
    s = Streams(GCS_RATES_HZ, set(telemetry.BUILDERS))
    assert count_due(s, M.MAVLINK_MSG_ID_ATTITUDE, 10.0) == pytest.approx(150, abs=2)  # 15 Hz
    s = Streams(API_RATES_HZ, set(telemetry.BUILDERS))
    assert count_due(s, M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, 10.0) == pytest.approx(500, abs=2)  # 50 Hz
    s = Streams(API_RATES_HZ, set(telemetry.BUILDERS))
    assert count_due(s, M.MAVLINK_MSG_ID_HEARTBEAT, 10.0) == 10


def test_set_message_interval_sets_stops_restores_and_refuses_unknown():
    s = Streams(GCS_RATES_HZ, set(telemetry.BUILDERS))
    gpi = M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT
    assert s.set_interval(gpi, 200000)  # MAVSDK set_rate_position(5)
    assert s.interval_us(gpi) == 200000
    assert count_due(s, gpi, 10.0) == pytest.approx(50, abs=2)
    assert s.set_interval(gpi, -1) and s.interval_us(gpi) == -1
    assert count_due(s, gpi, 2.0) == 0
    assert s.set_interval(gpi, 0) and s.interval_us(gpi) == 200000  # default (5 Hz)
    assert not s.set_interval(12345, 1e5)  # no such message: PX4 answers FAILED
    assert not s.set_interval(gpi, math.nan)


def snapshot(**kw):
    q = np.array([1.0, 2.0, 3.0, 0.1, -0.05, 0.3, 0.0, 0.0])  # W: 1 m east, 2 m north, 3 m up
    qd = np.array([0.5, -0.2, 0.1, 0.0, 0.0, 0.2, 0.0, 0.0])
    pos, vel, quat, euler, omega = telemetry.paper_to_ned(q, qd)
    home = frames.Home()
    lat, lon, alt = frames.ned_to_geodetic(pos, home)
    base = dict(t=12.3456, pos_ned=pos, vel_ned=vel, quat=quat, euler=euler, omega_frd=omega, lat_deg=lat,
                lon_deg=lon, alt_amsl_m=alt, home=home, origin=home, armed=True,
                base_mode=M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | M.MAV_MODE_FLAG_SAFETY_ARMED,
                custom_mode=Mode.HOLD.custom_mode,
                landed_state=M.MAV_LANDED_STATE_IN_AIR, sensors_healthy=dict(gyro=True, accel=True, mag=True, baro=True,
                                                                            gps=True),
                armable=False, gps=GpsSample(12.3, lat, lon, alt, vel, 3, 0.5, 0.8, 12),
                actuators=np.array([0.1, -0.2, 60.0, 61.0]), actuator_limits=np.array([0.5, 0.5, 90.0, 90.0]),
                battery_v=15.6, battery_a=20.0, battery_remaining=0.8, battery_used_mah=1000.0, mission_seq=2,
                mission_total=5, mission_state=3, mission_mode=1, est_ratios=(0.1, 0.2, 0.3, 0.4),
                est_accuracy=(0.1, 0.05), est_flags=1, system_status=M.MAV_STATE_ACTIVE)
    base.update(kw)
    return telemetry.Snapshot(**base)


def test_positions_are_ned_and_scaled_as_mavlink_says():
    s = snapshot()
    np.testing.assert_allclose(s.pos_ned, [2.0, 1.0, -3.0])  # north, east, down
    gpi = roundtrip(telemetry.global_position_int(s, wire.new_mavlink(1, 1)))
    assert gpi.time_boot_ms == 12346  # sim time, ms
    assert gpi.relative_alt == 3000 and gpi.alt == pytest.approx(491000, abs=1)  # mm
    assert (gpi.vx, gpi.vy, gpi.vz) == (-20, 50, -10)  # cm/s NED
    assert gpi.lat == round(s.lat_deg * 1e7) and gpi.lat > round(frames.Home().lat_deg * 1e7)  # north of home
    lpn = roundtrip(telemetry.local_position_ned(s, wire.new_mavlink(1, 1)))
    assert (lpn.x, lpn.y, lpn.z) == pytest.approx((2.0, 1.0, -3.0))


def test_attitude_is_ned_frd_and_consistent_with_the_quaternion():
    s = snapshot()
    att = roundtrip(telemetry.attitude(s, wire.new_mavlink(1, 1)))
    roll, pitch, yaw = frames.euler_ned_from_paper(0.1, -0.05, 0.3)
    assert (att.roll, att.pitch, att.yaw) == pytest.approx((roll, pitch, yaw), abs=1e-6)
    aq = roundtrip(telemetry.attitude_quaternion(s, wire.new_mavlink(1, 1)))
    R = frames.R_from_quat(np.array([aq.q1, aq.q2, aq.q3, aq.q4]))
    assert frames.euler_zyx_from_R(R) == pytest.approx((roll, pitch, yaw), abs=1e-6)
    assert att.yawspeed == pytest.approx(aq.yawspeed)


def test_health_bits_follow_the_estimator_and_prearm():
    s = snapshot(sensors_healthy=dict(gyro=True, accel=True, mag=True, baro=True, gps=False), armable=True)
    st = roundtrip(telemetry.sys_status(s, wire.new_mavlink(1, 1)))
    gps = M.MAV_SYS_STATUS_SENSOR_GPS
    assert st.onboard_control_sensors_present & gps and not st.onboard_control_sensors_health & gps
    assert st.onboard_control_sensors_health & telemetry.PREARM_CHECK
    assert st.voltage_battery == 15600 and st.battery_remaining == 80


def test_version_capabilities_and_protocol_version():
    v = roundtrip(telemetry.autopilot_version(snapshot(), wire.new_mavlink(1, 1)))
    assert v.capabilities & M.MAV_PROTOCOL_CAPABILITY_MISSION_INT and v.capabilities == CAPABILITIES
    assert (v.flight_sw_version >> 24, (v.flight_sw_version >> 16) & 255) >= (1, 5)
    pv = roundtrip(protocol_version())
    assert pv.get_msgId() == 300 and (pv.version, pv.min_version, pv.max_version) == (200, 100, 200)


def test_heartbeat_is_px4_coaxial_with_custom_mode():
    hb = roundtrip(telemetry.heartbeat(snapshot(), wire.new_mavlink(1, 1)))
    assert (hb.type, hb.autopilot) == (M.MAV_TYPE_COAXIAL, M.MAV_AUTOPILOT_PX4)
    assert hb.base_mode & 1 and hb.base_mode & 128 and hb.custom_mode == 50593792
    assert hb.system_status == M.MAV_STATE_ACTIVE


def test_command_int_positions_become_degrees_and_amsl():
    mav = wire.new_mavlink(245, 190)
    rel = mav.command_int_encode(1, 1, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, M.MAV_CMD_DO_REPOSITION, 0, 0,
                                 -1, 1, 0, math.nan, 473977420, 85455940, 5.0)
    p = command_params(rel, home_alt_m=488.0)
    assert p[4:] == pytest.approx([47.397742, 8.545594, 493.0])
    amsl = mav.command_int_encode(1, 1, M.MAV_FRAME_GLOBAL, M.MAV_CMD_DO_REPOSITION, 0, 0, -1, 1, 0, 0.0,
                                  473977420, 85455940, 495.0)
    assert command_params(amsl, 488.0)[6] == 495.0


def test_a_diverged_estimate_still_encodes_every_message():
    """NaN state (a diverged EKF) must never stop the telemetry: integer fields become 0."""
    nan3 = np.full(3, np.nan)
    s = snapshot(pos_ned=nan3, vel_ned=nan3, quat=np.full(4, np.nan), euler=(np.nan,) * 3, omega_frd=nan3,
                 lat_deg=np.nan, lon_deg=np.nan, alt_amsl_m=np.nan, actuators=np.full(4, np.nan), battery_v=np.nan)
    mav = wire.new_mavlink(1, 1)
    for msg_id, build in telemetry.BUILDERS.items():
        out = roundtrip(build(s, mav))
        assert out.get_msgId() == msg_id
    assert roundtrip(telemetry.global_position_int(s, mav)).lat == 0
