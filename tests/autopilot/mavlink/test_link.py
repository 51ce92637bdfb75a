"""The vehicle's MAVLink module against a GCS peer (in process, packed bytes, sim time): the
connect sequence MAVSDK and QGroundControl run, commands and their ACKs, streams, missions
flown from an upload, and parameters that redesign the controller."""
import math

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mavlink

from autopilot.commander.modes import Mode
from autopilot.mavlink.link import API, GCS
from coax_model.frames import enu_to_ned, ned_to_geodetic
from tests.autopilot.mavlink.linkloop import LinkLoop

M = mavlink
NAN = math.nan


def long(loop, cmd, *p, target=(1, 1)):
    params = list(p) + [NAN] * (7 - len(p))
    return loop.gcs.command_long_encode(*target, cmd, 0, *params)


def ack_of(loop, cmd, since):
    acks = [m for m in loop.take("COMMAND_ACK", since - 1e-9) if m.command == cmd]
    assert acks, f"no COMMAND_ACK for {cmd}"
    return acks[-1]


@pytest.fixture
def loop():
    lp = LinkLoop()
    lp.run(1.0)
    return lp


def test_heartbeat_streams_and_their_rates_are_in_sim_time(loop):
    loop.run(4.0)
    hbs = [(t, l, m) for t, l, m in loop.received if m.get_type() == "HEARTBEAT" and l == GCS]
    assert len(hbs) == pytest.approx(5, abs=1)  # 1 Hz over 5 s of sim time
    hb = hbs[-1][2]
    assert (hb.type, hb.autopilot, hb.get_srcSystem(), hb.get_srcComponent()) == (M.MAV_TYPE_COAXIAL, 12, 1, 1)
    assert hb.base_mode & 1 and not hb.base_mode & 128 and hb.system_status == M.MAV_STATE_STANDBY
    assert Mode.from_custom_mode(hb.custom_mode) is Mode.HOLD  # PX4 boots in Hold (AUTO.LOITER)
    n_att = {link: sum(1 for _, lk, m in loop.received if lk == link and m.get_type() == "ATTITUDE")
             for link in (GCS, API)}
    assert n_att[GCS] == pytest.approx(75, abs=3) and n_att[API] == pytest.approx(500, abs=5)  # 15 / 100 Hz
    ess = loop.take("EXTENDED_SYS_STATE")[-1]
    assert ess.landed_state == M.MAV_LANDED_STATE_ON_GROUND
    st = loop.take("SYS_STATUS")[-1]
    assert st.onboard_control_sensors_health & M.MAV_SYS_STATUS_PREARM_CHECK  # armable (true-state estimator)


def test_connect_sequence_mavsdk_and_qgc_send(loop):
    t0 = loop.t
    for msg_id in (148, 300, 242, 49):
        loop.send(long(loop, M.MAV_CMD_REQUEST_MESSAGE, msg_id))
    acks = [m for m in loop.take("COMMAND_ACK", t0 - 1e-9) if m.command == M.MAV_CMD_REQUEST_MESSAGE]
    assert [a.result for a in acks] == [0, 0, 0, 0]
    assert all((a.target_system, a.target_component, a.get_srcComponent()) == (245, 190, 1) for a in acks)
    ver = loop.take("AUTOPILOT_VERSION", t0 - 1e-9)[-1]
    assert ver.capabilities & M.MAV_PROTOCOL_CAPABILITY_MISSION_INT
    assert loop.take("PROTOCOL_VERSION", t0 - 1e-9)[-1].version == 200
    home = loop.take("HOME_POSITION", t0 - 1e-9)[-1]
    assert (home.latitude, home.longitude) == (round(loop.core.home.lat_deg * 1e7), round(loop.core.home.lon_deg * 1e7))
    assert loop.take("GPS_GLOBAL_ORIGIN", t0 - 1e-9)
    loop.send(long(loop, M.MAV_CMD_REQUEST_MESSAGE, 4242))  # no such message
    assert ack_of(loop, M.MAV_CMD_REQUEST_MESSAGE, loop.t).result == M.MAV_RESULT_DENIED
    loop.send(long(loop, M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE, 1e6))
    assert ack_of(loop, M.MAV_CMD_SET_MESSAGE_INTERVAL, loop.t).result == 0
    loop.send(long(loop, M.MAV_CMD_SET_MESSAGE_INTERVAL, 9999, 1e6))
    assert ack_of(loop, M.MAV_CMD_SET_MESSAGE_INTERVAL, loop.t).result == M.MAV_RESULT_FAILED


def test_set_message_interval_changes_the_rate_on_that_link_only(loop):
    gpi = M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT
    loop.send(long(loop, M.MAV_CMD_SET_MESSAGE_INTERVAL, gpi, 1e5), link=API)  # 10 Hz instead of 50
    t0 = loop.t
    loop.run(2.0)
    n = {link: sum(1 for t, l, m in loop.received if t > t0 and l == link and m.get_type() == "GLOBAL_POSITION_INT")
         for link in (GCS, API)}
    assert n[API] == pytest.approx(20, abs=1) and n[GCS] == pytest.approx(10, abs=1)  # GCS keeps 5 Hz


def test_arm_takeoff_land_through_commands(loop):
    t0 = loop.t
    loop.send(long(loop, M.MAV_CMD_COMPONENT_ARM_DISARM, 1))
    assert ack_of(loop, M.MAV_CMD_COMPONENT_ARM_DISARM, t0).result == 0
    loop.send(long(loop, M.MAV_CMD_COMPONENT_ARM_DISARM, 1))  # a retransmit: idempotent
    assert ack_of(loop, M.MAV_CMD_COMPONENT_ARM_DISARM, t0).result == 0
    loop.send(long(loop, M.MAV_CMD_NAV_TAKEOFF))  # all NaN: MIS_TAKEOFF_ALT
    assert ack_of(loop, M.MAV_CMD_NAV_TAKEOFF, t0).result == 0
    assert loop.run(20.0, until=lambda lp: lp.vehicle.mode is Mode.HOLD and lp.t > t0 + 2)
    assert loop.pos()[2] - loop.core.plant.airframe.rest_height == pytest.approx(loop.params["MIS_TAKEOFF_ALT"],
                                                                               abs=0.1)
    hb = loop.take("HEARTBEAT")[-1]  # sent at once on the mode change
    assert hb.base_mode & 128 and Mode.from_custom_mode(hb.custom_mode) is Mode.HOLD
    assert loop.take("EXTENDED_SYS_STATE")[-1].landed_state == M.MAV_LANDED_STATE_IN_AIR
    t1 = loop.t
    loop.send(long(loop, M.MAV_CMD_COMPONENT_ARM_DISARM, 0))  # disarm in the air: denied, says why
    assert ack_of(loop, M.MAV_CMD_COMPONENT_ARM_DISARM, t1).result == M.MAV_RESULT_DENIED
    assert loop.take("STATUSTEXT", t1 - 1e-9)
    loop.send(long(loop, M.MAV_CMD_NAV_LAND))
    assert loop.run(30.0, until=lambda lp: not lp.vehicle.armed)
    assert not loop.take("HEARTBEAT")[-1].base_mode & 128


def test_denials_and_unsupported(loop):
    t0 = loop.t
    loop.send(long(loop, M.MAV_CMD_DO_SET_MODE, 0, 4, 4))  # no custom bit (MAVProxy "mode 4")
    assert ack_of(loop, M.MAV_CMD_DO_SET_MODE, t0).result == M.MAV_RESULT_UNSUPPORTED
    loop.send(long(loop, M.MAV_CMD_DO_SET_MODE, 1, 4, 4))  # Mission without a mission
    assert ack_of(loop, M.MAV_CMD_DO_SET_MODE, t0).result == M.MAV_RESULT_DENIED
    loop.send(long(loop, M.MAV_CMD_DO_REPOSITION, -1, 0))  # p2 must be 1
    assert ack_of(loop, M.MAV_CMD_DO_REPOSITION, t0).result == M.MAV_RESULT_UNSUPPORTED
    loop.send(long(loop, M.MAV_CMD_DO_FLIGHTTERMINATION, 1))
    assert ack_of(loop, M.MAV_CMD_DO_FLIGHTTERMINATION, t0).result == M.MAV_RESULT_UNSUPPORTED
    n = len(loop.received)
    loop.send(long(loop, M.MAV_CMD_COMPONENT_ARM_DISARM, 1, target=(7, 1)))  # another vehicle's
    assert not [m for _, _, m in loop.received[n:] if m.get_type() == "COMMAND_ACK"]
    texts = [m.text for m in loop.take("STATUSTEXT", t0 - 1e-9)]
    assert any("mission" in x.lower() for x in texts)


def upload(loop, items, mission_type=0):
    loop.send(loop.gcs.mission_count_encode(1, 1, len(items), mission_type))
    for _ in items:
        req = loop.take("MISSION_REQUEST_INT")[-1]
        loop.send(items[req.seq])
    return loop.take("MISSION_ACK")[-1]


def waypoint(loop, seq, north, east, alt, hold=0.0, radius=0.3, cmd=M.MAV_CMD_NAV_WAYPOINT):
    lat, lon, _ = ned_to_geodetic(np.array([north, east, 0.0]), loop.core.home)
    return loop.gcs.mission_item_int_encode(1, 1, seq, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, cmd, int(seq == 0), 1,
                                            hold, radius, 0, NAN, round(lat * 1e7), round(lon * 1e7), alt, 0)


def test_mission_upload_then_start_flies_it_and_reports_progress(loop):
    pts = [(0, 0, 2.0), (2, 0, 2.0), (2, 2, 2.5), (0, 0, 2.0)]
    items = [waypoint(loop, i, *p) for i, p in enumerate(pts)]
    items.insert(2, loop.gcs.mission_item_int_encode(1, 1, 2, M.MAV_FRAME_MISSION, M.MAV_CMD_DO_CHANGE_SPEED, 0, 1,
                                                     1, 0.8, -1, 0, 0, 0, NAN, 0))
    for i, m in enumerate(items):
        m.seq = i
    ack = upload(loop, items)
    assert ack.type == M.MAV_MISSION_ACCEPTED and ack.mission_type == 0
    t0 = loop.t
    loop.send(long(loop, M.MAV_CMD_MISSION_START, 0, 0))
    assert ack_of(loop, M.MAV_CMD_MISSION_START, t0).result == 0
    assert loop.run(90.0, until=lambda lp: lp.vehicle.navigator.mission_state == M.MISSION_STATE_COMPLETE)
    reached = [m.seq for m in loop.take("MISSION_ITEM_REACHED", t0)]
    assert reached == [0, 1, 3, 4]  # every nav item, the last included; the DO item is not a nav item
    cur = loop.take("MISSION_CURRENT")[-1]
    assert cur.mission_state == 5 and cur.total == 5
    assert loop.vehicle.mode is Mode.MISSION  # stays in Mission (loitering) after the last item
    end = np.array(pts[-1][:2])
    assert np.linalg.norm(enu_to_ned(loop.pos())[:2] - end) < 0.3


def test_lqr_weight_parameter_redesigns_the_controller_and_bad_values_are_refused(loop):
    K0 = loop.vehicle.stack.controller.design.K.copy()
    name = "COAX_LQR_Q_Z"
    assert name in loop.params.names
    t0 = loop.t
    loop.send(loop.gcs.param_set_encode(1, 1, name.encode(), 400.0, M.MAV_PARAM_TYPE_REAL32))
    echo = [m for m in loop.take("PARAM_VALUE", t0 - 1e-9) if m.param_id == name][-1]
    assert echo.param_value == 400.0
    assert not np.allclose(loop.vehicle.stack.controller.design.K, K0)
    K1 = loop.vehicle.stack.controller.design.K.copy()
    loop.send(loop.gcs.param_set_encode(1, 1, b"COAX_LQR_R_TP", -1.0, M.MAV_PARAM_TYPE_REAL32))
    assert loop.params["COAX_LQR_R_TP"] > 0 and np.array_equal(loop.vehicle.stack.controller.design.K, K1)


def test_the_horizontal_weights_follow_the_bandwidth_until_it_is_zero(loop):
    """COAX_LQR_Q_X is ignored while COAX_XY_BW > 0 (its description says so) and acts at 0."""
    def set_param(name: str, value: float) -> np.ndarray:
        loop.send(loop.gcs.param_set_encode(1, 1, name.encode(), value, M.MAV_PARAM_TYPE_REAL32))
        assert loop.params[name] == value
        return loop.vehicle.stack.controller.design.K.copy()
    K0 = loop.vehicle.stack.controller.design.K.copy()
    assert "ignored while COAX_XY_BW > 0" in loop.params.definition("COAX_LQR_Q_X").description
    assert np.array_equal(set_param("COAX_LQR_Q_X", 400.0), K0)
    K_weights = set_param("COAX_XY_BW", 0.0)
    assert not np.allclose(K_weights, K0)
    assert not np.allclose(set_param("COAX_LQR_Q_X", 50.0), K_weights)


def test_qgc_takeoff_order_takeoff_then_arm_climbs_to_the_amsl_altitude(loop):
    """QGroundControl sends NAV_TAKEOFF (p7 = AMSL) while disarmed, then arms after the ACK."""
    t0 = loop.t
    amsl = loop.core.home.alt_m + 3.0
    loop.send(long(loop, M.MAV_CMD_NAV_TAKEOFF, -1, 0, 0, NAN, NAN, NAN, amsl))
    assert ack_of(loop, M.MAV_CMD_NAV_TAKEOFF, t0).result == 0
    assert loop.vehicle.mode is Mode.TAKEOFF and not loop.vehicle.armed
    loop.run(0.5)
    assert loop.pos()[2] == pytest.approx(loop.core.plant.airframe.rest_height, abs=0.01)  # waits for arming
    loop.send(long(loop, M.MAV_CMD_COMPONENT_ARM_DISARM, 1))
    assert loop.run(25.0, until=lambda lp: lp.vehicle.mode is Mode.HOLD)
    assert loop.pos()[2] - loop.core.plant.airframe.rest_height == pytest.approx(3.0, abs=0.1)
