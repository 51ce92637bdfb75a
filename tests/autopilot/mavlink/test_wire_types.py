"""Every message the autopilot packs fits its MAVLink field types whatever the state: telemetry
at extreme states (1e6 m, 1e4 m/s, 1e300, +-inf and NaN in every input), the module's own
replies, and the HIL reply. Integers saturate at their type's limits, NaN becomes the field's
"unknown" where MAVLink defines one (issue 12: GLOBAL_POSITION_INT's int16 velocities were
clamped to int32, and a sliding vehicle stopped the autopilot with struct.error)."""
import math

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mavlink

from autopilot.mavlink import telemetry
from autopilot.mavlink.link import GCS
from coax_link import wire
from coax_link.wire import INT_RANGES, UINT8_MAX, UINT16_MAX, saturate
from coax_model.frames import Home
from coax_model.samples import GpsSample
from tests.autopilot.mavlink.linkloop import AF, LinkLoop
from tests.autopilot.mavlink.test_streams_telemetry import roundtrip, snapshot

M = mavlink
INF, NAN = math.inf, math.nan
INT32_MIN, INT32_MAX = INT_RANGES["int32_t"]
INT16_MIN, INT16_MAX = INT_RANGES["int16_t"]


def extreme(v: float, t: float = 12.3456) -> telemetry.Snapshot:
    """A snapshot with v in every float input (position, velocity, attitude, rates, geodetic,
    home, GPS, actuators, battery, estimator)."""
    three, four = np.full(3, v), np.full(4, v)
    return snapshot(t=t, pos_ned=three, vel_ned=three, quat=four, euler=(v, v, v), omega_frd=three, lat_deg=v,
                    lon_deg=v, alt_amsl_m=v, home=Home(v, v, v), gps=GpsSample(t, v, v, v, three, 3, v, v, 12),
                    actuators=four, battery_v=v, battery_a=v, battery_remaining=v, battery_used_mah=v,
                    est_ratios=(v, v, v, v), est_accuracy=(v, v))


def fields(msg) -> dict:
    return {name: getattr(msg, name) for name in msg.get_fieldnames()}


@pytest.mark.parametrize("v", [1e6, -1e6, 1e4, -1e4, 1e300, -1e300, INF, -INF, NAN])
def test_every_telemetry_message_packs_at_extreme_states_with_integers_in_their_types(v):
    s, mav = extreme(v), wire.new_mavlink(1, 1)
    for msg_id, build in telemetry.BUILDERS.items():
        msg = build(s, mav)
        out = roundtrip(msg)  # pymavlink packs it and a GCS parses it back
        assert out.get_msgId() == msg_id
        for (name, value), kind in zip(fields(out).items(), type(out).fieldtypes, strict=True):
            if kind in INT_RANGES:  # what was packed is what arrives: nothing wrapped around
                lo, hi = INT_RANGES[kind]
                for x in np.atleast_1d(value):
                    assert lo <= x <= hi, (out.get_type(), name, x)
                np.testing.assert_array_equal(value, getattr(msg, name), err_msg=f"{out.get_type()}.{name}")


def test_velocities_beyond_int16_saturate_and_positions_keep_their_value():
    gpi = roundtrip(telemetry.global_position_int(extreme(1e4), wire.new_mavlink(1, 1)))
    assert (gpi.vx, gpi.vy, gpi.vz) == (INT16_MAX,) * 3  # 1e4 m/s = 1e6 cm/s > int16
    gpi = roundtrip(telemetry.global_position_int(extreme(-1e4), wire.new_mavlink(1, 1)))
    assert (gpi.vx, gpi.vy, gpi.vz) == (INT16_MIN,) * 3
    gpi = roundtrip(telemetry.global_position_int(extreme(1e6), wire.new_mavlink(1, 1)))
    assert gpi.relative_alt == -1_000_000_000 and gpi.alt == 1_000_000_000  # 1e6 m in mm fits int32
    assert gpi.lat == INT32_MAX  # 1e6 deg in degE7 does not
    lpn = roundtrip(telemetry.local_position_ned(extreme(1e6), wire.new_mavlink(1, 1)))
    assert (lpn.x, lpn.vz) == (1e6, 1e6)


@pytest.mark.parametrize("v", [1e300, INF])
def test_huge_values_reach_the_type_limits_and_stay_known(v):
    mav = wire.new_mavlink(1, 1)
    up, down = extreme(v), extreme(-v)
    gpi = roundtrip(telemetry.global_position_int(up, mav))
    assert (gpi.lat, gpi.alt, gpi.relative_alt, gpi.vx) == (INT32_MAX, INT32_MAX, INT32_MIN, INT16_MAX)
    assert roundtrip(telemetry.global_position_int(down, mav)).lat == INT32_MIN
    gps = roundtrip(telemetry.gps_raw_int(up, mav))
    assert (gps.eph, gps.epv, gps.vel) == (UINT16_MAX - 1,) * 3  # huge, not "unknown"
    assert gps.h_acc == INT_RANGES["uint32_t"][1]
    st = roundtrip(telemetry.sys_status(up, mav))
    battery = (UINT16_MAX, -1, -1) if math.isinf(v) else (UINT16_MAX - 1, INT16_MAX, 100)  # inf: no reading
    assert (st.voltage_battery, st.current_battery, st.battery_remaining) == battery
    servo = roundtrip(telemetry.servo_output_raw(up, mav))
    assert servo.servo1_raw == servo.servo3_raw == UINT16_MAX
    assert roundtrip(telemetry.servo_output_raw(down, mav)).servo3_raw == 0
    assert roundtrip(telemetry.vfr_hud(up, mav)).throttle == UINT16_MAX
    att = roundtrip(telemetry.attitude(up, mav))
    assert att.rollspeed == INF  # beyond float32: +-inf, as a float field can say
    assert roundtrip(telemetry.actuator_output_status(down, mav)).actuator[0] == -INF


def test_nan_becomes_the_fields_unknown_value_where_mavlink_defines_one():
    s, mav = extreme(NAN), wire.new_mavlink(1, 1)
    gpi = roundtrip(telemetry.global_position_int(s, mav))
    assert gpi.hdg == UINT16_MAX  # heading unknown
    assert (gpi.lat, gpi.vx) == (0, 0)  # no unknown defined
    gps = roundtrip(telemetry.gps_raw_int(s, mav))
    assert (gps.eph, gps.epv, gps.vel, gps.cog) == (UINT16_MAX,) * 4
    st = roundtrip(telemetry.sys_status(s, mav))
    assert (st.voltage_battery, st.current_battery, st.battery_remaining) == (UINT16_MAX, -1, -1)
    bat = roundtrip(telemetry.battery_status(s, mav))
    assert (bat.voltages[0], bat.current_battery, bat.battery_remaining) == (UINT16_MAX, -1, -1)
    assert math.isnan(roundtrip(telemetry.attitude(s, mav)).roll)  # floats: NaN is their unknown
    none = roundtrip(telemetry.gps_raw_int(snapshot(gps=None), mav))
    assert (none.fix_type, none.eph, none.cog, none.satellites_visible) == (M.GPS_FIX_TYPE_NO_GPS, UINT16_MAX,
                                                                            UINT16_MAX, 0)


def test_microsecond_times_are_uint64_after_35_minutes():
    """GPS_RAW_INT.time_usec is uint64: at t = 1 h (3.6e9 us > int32) it was clamped to int32."""
    s = snapshot(t=3600.0, gps=GpsSample(3600.0, 47.4, 8.5, 488.0, np.zeros(3), 3, 0.5, 0.8, 12))
    assert roundtrip(telemetry.gps_raw_int(s, wire.new_mavlink(1, 1))).time_usec == 3_600_000_000
    assert roundtrip(telemetry.altitude(s, wire.new_mavlink(1, 1))).time_usec == 3_600_000_000


def test_saturate_names_the_type_and_keeps_unknown_apart():
    assert saturate(NAN, "uint16_t", UINT16_MAX) == UINT16_MAX
    assert saturate(INF, "uint16_t", UINT16_MAX) == UINT16_MAX - 1
    assert saturate(NAN, "uint8_t", UINT8_MAX) == UINT8_MAX and saturate(300.0, "uint8_t") == UINT8_MAX
    assert saturate(-INF, "int16_t") == INT16_MIN and saturate(NAN, "int16_t") == 0
    assert saturate(1e30, "uint64_t") == 2**64 - 1 and saturate(-5.0, "uint32_t") == 0
    assert saturate(-1.4, "int8_t") == -1


def test_get_message_interval_answers_any_id_and_interval():
    """GET_MESSAGE_INTERVAL for an id beyond uint16, or after an interval beyond int32 us, packed
    MESSAGE_INTERVAL out of range (struct.error stopped the vehicle)."""
    loop = LinkLoop()
    loop.run(0.1)
    cmd = M.MAV_CMD_SET_MESSAGE_INTERVAL
    loop.send(loop.gcs.command_long_encode(1, 1, cmd, 0, M.MAVLINK_MSG_ID_ATTITUDE, 1e12, 0, 0, 0, 0, 0))
    for msg_id in (M.MAVLINK_MSG_ID_ATTITUDE, 1e9):
        loop.send(loop.gcs.command_long_encode(1, 1, M.MAV_CMD_GET_MESSAGE_INTERVAL, 0, msg_id, 0, 0, 0, 0, 0, 0))
    got = loop.take("MESSAGE_INTERVAL", link=GCS)
    assert [(m.message_id, m.interval_us) for m in got] == [(M.MAVLINK_MSG_ID_ATTITUDE, INT32_MAX),
                                                            (UINT16_MAX, -1)]


def test_the_hil_reply_packs_any_command():
    """HIL_ACTUATOR_CONTROLS from commands beyond float32 or infinite: packed, and clipped by the
    simulator to the actuator ranges."""
    scaling = wire.ActuatorScaling.from_airframe(AF)
    tx, rx = wire.new_mavlink(1, 1), wire.new_mavlink(0, 0)
    frame = wire.actuator_controls_frame(tx, 4000, [1e300, -INF, INF, 1e6], scaling, True)
    (msg,) = rx.parse_buffer(frame)
    cmd = wire.decode_actuator_controls(msg, scaling)
    assert cmd.clipped == 4 and cmd.armed
    np.testing.assert_allclose(cmd.cmd, [scaling.tau_max, -scaling.tau_max, scaling.w_max, scaling.w_max])
