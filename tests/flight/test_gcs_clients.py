"""Real clients against the running pair: QGroundControl's connect sequence replayed with
pymavlink (version, protocol version, the full parameter download with the parameters QGC
cannot do without, mission/fence/rally download, its takeoff and goto commands, mode change by
SET_MODE), and MAVProxy driven through its console (arm, DO_SET_MODE, takeoff, land)."""
import math
import os
import subprocess
import sys
import time

import pytest
from pymavlink import mavutil

from autopilot.commander.modes import Mode
from autopilot.mavlink.messages import GCS_LOCAL_BASE_PORT, register
from coax_sim.launcher import Pair
from sitl.truth_log import TRUTH_FILE
from tests.flight.mavproxy_console import MAVPROXY, MavproxyConsole

pytestmark = pytest.mark.slow  # flies whole scenarios or starts the SITL processes

M = mavutil.mavlink
NAN = math.nan
QGC_REQUIRED = ("SYS_AUTOSTART", "BAT_CRIT_THR", "BAT_EMERGEN_THR", "BAT_LOW_THR", "BAT_N_CELLS", "BAT_V_CHARGED",
                "BAT_V_EMPTY", "BAT_V_LOAD_DROP", "CAL_ACC0_ID", "CAL_GYRO0_ID", "CAL_MAG0_ID", "SENS_BOARD_ROT",
                "MIS_TAKEOFF_ALT", "RTL_RETURN_ALT", "COM_DISARM_LAND", "COM_OF_LOSS_T")


def recv(conn, kind, timeout=10.0, cond=lambda m: True):
    """The next message of a type that meets cond, within timeout wall seconds (a backstop: the
    pair runs at speed factor 10, so this is >= 100 sim s)."""
    t_end = time.monotonic() + timeout
    while time.monotonic() < t_end:
        m = conn.recv_match(type=kind, blocking=True, timeout=0.5)
        if m is not None and cond(m):
            return m
    raise AssertionError(f"no {kind} within {timeout} s")


def gcs_link(instance: int):
    """A ground station on the vehicle's GCS link (sysid 255, as QGC): it speaks first, as QGC
    does on a manual link; target_system is the vehicle's, from its first HEARTBEAT."""
    conn = mavutil.mavlink_connection(f"udpout:127.0.0.1:{GCS_LOCAL_BASE_PORT + instance}", source_system=255,
                                      source_component=190)
    conn.mav.heartbeat_send(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 0)
    conn.target_system = recv(conn, "HEARTBEAT", cond=lambda m: m.get_srcComponent() == 1).get_srcSystem()
    return conn


def command(conn, cmd, *p):
    conn.mav.command_long_send(conn.target_system, 1, cmd, 0, *(list(p) + [NAN] * (7 - len(p))))
    return recv(conn, "COMMAND_ACK", cond=lambda m: m.command == cmd)


@pytest.fixture
def pair(tmp_path):
    with Pair(tmp_path / "sitl", instance=17, speed_factor=10.0, params_file=tmp_path / "params.json") as p:
        yield p


def test_qgroundcontrol_connect_sequence_and_guided_actions(pair):
    conn = mavutil.mavlink_connection(f"udpout:127.0.0.1:{GCS_LOCAL_BASE_PORT + 17}", source_system=255,
                                      source_component=190)
    conn.mav.heartbeat_send(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 0)  # QGC speaks first on a manual link
    hb = recv(conn, "HEARTBEAT", cond=lambda m: m.get_srcComponent() == 1)
    conn.target_system = hb.get_srcSystem()
    # QGC knows PROTOCOL_VERSION; pymavlink 2.4.50 does not (register after mavutil switched to MAVLink 2)
    register(sys.modules[type(conn.mav).__module__])
    assert (hb.type, hb.autopilot, hb.base_mode & 1) == (M.MAV_TYPE_COAXIAL, M.MAV_AUTOPILOT_PX4, 1)
    # 1-2: AUTOPILOT_VERSION and PROTOCOL_VERSION by REQUEST_MESSAGE
    assert command(conn, M.MAV_CMD_REQUEST_MESSAGE, 148).result == M.MAV_RESULT_ACCEPTED
    ver = recv(conn, "AUTOPILOT_VERSION")
    assert ver.capabilities & M.MAV_PROTOCOL_CAPABILITY_MISSION_INT and ver.flight_sw_version >> 8 >= 0x010401
    assert command(conn, M.MAV_CMD_REQUEST_MESSAGE, 300).result == M.MAV_RESULT_ACCEPTED
    assert recv(conn, "PROTOCOL_VERSION").max_version >= 200
    # 4: component metadata: not offered (QGC falls back to its bundled PX4 metadata)
    assert command(conn, M.MAV_CMD_REQUEST_MESSAGE, 397).result != M.MAV_RESULT_ACCEPTED
    # 5: full parameter download
    conn.mav.param_request_list_send(conn.target_system, 1)
    first = recv(conn, "PARAM_VALUE")
    assert first.param_id == "_HASH_CHECK"
    values, count = {}, None
    while count is None or len(values) < count:
        m = recv(conn, "PARAM_VALUE")
        values[m.param_id], count = m, m.param_count
    assert sorted(v.param_index for v in values.values()) == list(range(count))
    for name in QGC_REQUIRED:
        assert name in values, name
    assert values["SYS_AUTOSTART"].param_type == M.MAV_PARAM_TYPE_INT32
    # 6-8: mission, fence, rally download (empty), each ended with the GCS's ACK
    for mission_type in (0, 1, 2):
        conn.mav.mission_request_list_send(conn.target_system, 1, mission_type)
        mc = recv(conn, "MISSION_COUNT", cond=lambda m, k=mission_type: m.mission_type == k)
        assert mc.count == 0
        conn.mav.mission_ack_send(conn.target_system, 1, 0, mission_type)
    # guided takeoff as QGC does it: NAV_TAKEOFF p7 = AMSL while disarmed, arm after ACCEPTED
    home = recv(conn, "HOME_POSITION", timeout=30)
    gpi = recv(conn, "GLOBAL_POSITION_INT")
    assert recv(conn, "SYS_STATUS", timeout=60,
                cond=lambda m: m.onboard_control_sensors_health & M.MAV_SYS_STATUS_PREARM_CHECK)
    target_amsl = gpi.alt / 1000 + 2.5
    assert command(conn, M.MAV_CMD_NAV_TAKEOFF, -1, 0, 0, NAN, NAN, NAN, target_amsl).result == 0
    assert command(conn, M.MAV_CMD_COMPONENT_ARM_DISARM, 1).result == 0
    recv(conn, "HEARTBEAT", timeout=60, cond=lambda m: m.get_srcComponent() == 1
         and Mode.from_custom_mode(m.custom_mode) is Mode.HOLD and m.base_mode & 128)
    alt = recv(conn, "GLOBAL_POSITION_INT").alt / 1000
    assert alt == pytest.approx(target_amsl, abs=0.4)
    # goto: COMMAND_INT DO_REPOSITION, frame GLOBAL, p1 -1, p2 1, p4 NaN, z current AMSL, 2 m north
    lat2 = home.latitude + round(2.0 / 111_320 * 1e7)
    conn.mav.command_int_send(conn.target_system, 1, M.MAV_FRAME_GLOBAL, M.MAV_CMD_DO_REPOSITION, 0, 0,
                              -1, 1, 0, NAN, lat2, home.longitude, alt)
    assert recv(conn, "COMMAND_ACK", cond=lambda m: m.command == M.MAV_CMD_DO_REPOSITION).result == 0
    recv(conn, "LOCAL_POSITION_NED", timeout=60, cond=lambda m: abs(m.x - 2.0) < 0.3 and abs(m.vx) < 0.1)
    # Land by SET_MODE (what QGC sends for a PX4 vehicle), then it disarms by itself
    conn.mav.set_mode_send(conn.target_system, M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, Mode.LAND.custom_mode)
    recv(conn, "HEARTBEAT", timeout=90, cond=lambda m: m.get_srcComponent() == 1 and not m.base_mode & 128)
    assert recv(conn, "EXTENDED_SYS_STATE").landed_state == M.MAV_LANDED_STATE_ON_GROUND


@pytest.mark.skipif(MAVPROXY is None, reason="MAVProxy is installed by make setup")
def test_mavproxy_arms_changes_mode_takes_off_and_lands(pair, tmp_path):
    """MAVProxy's console through a pipe (its --cmd runs before the vehicle is known)."""
    with MavproxyConsole(f"udpout:127.0.0.1:{GCS_LOCAL_BASE_PORT + 17}", 18, tmp_path) as mavproxy:
        mavproxy.wait_for("Detected vehicle 18:1")
        mavproxy.wait_for("Received")  # the parameter download ("Received N parameters")
        mavproxy.say("long DO_SET_MODE 1 4 3")  # Hold (MAVProxy's "mode LOITER" is broken for PX4)
        mavproxy.wait_for("DO_SET_MODE: ACCEPTED")
        time.sleep(3.0)  # ~30 sim s: the EKF is healthy
        mavproxy.say("arm throttle")
        mavproxy.wait_for("ARMED")
        mavproxy.say("takeoff 2")  # p7 = 2, read as "below home + 1 m": MIS_TAKEOFF_ALT
        mavproxy.wait_for("NAV_TAKEOFF: ACCEPTED")
        time.sleep(2.0)  # ~20 sim s: climbed
        mavproxy.say("long DO_SET_MODE 1 4 6")  # Land
        mavproxy.wait_for("DO_SET_MODE: ACCEPTED")
        mavproxy.wait_for("DISARMED", timeout=90)
    text = mavproxy.tail(len(mavproxy.seen))
    assert "ARMED" in text and "DISARMED" in text


def test_coax_sim_run_prints_the_addresses_and_ctrl_c_stops_both(tmp_path):
    """`coax-sim run` as a user starts it: the vehicle answers on its API port, and SIGINT (Ctrl-C)
    stops both processes and frees their ports."""
    import signal
    import socket

    from autopilot.mavlink.messages import API_BASE_PORT
    instance = 18
    proc = subprocess.Popen([sys.executable, "-m", "coax_sim.cli", "run", "--instance", str(instance),
                             "--speed-factor", "5", "--log-dir", str(tmp_path / "run")],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            env=dict(os.environ, COAX_SITL_DATA=str(tmp_path)))
    try:
        banner = [proc.stdout.readline() for _ in range(5)]
        text = "".join(banner)
        assert f"udpin://0.0.0.0:{API_BASE_PORT + instance}" in text and "QGroundControl" in text, text
        conn = mavutil.mavlink_connection(f"udpin:127.0.0.1:{API_BASE_PORT + instance}")
        hb = recv(conn, "HEARTBEAT", cond=lambda m: m.get_srcComponent() == 1)
        assert hb.get_srcSystem() == instance + 1
        conn.close()
    finally:
        proc.send_signal(signal.SIGINT)
        try:
            out, _ = proc.communicate(timeout=30)
        except subprocess.TimeoutExpired:
            proc.kill()  # its own children are its to stop; a kill here leaves them, so fail loudly
            raise
    assert proc.returncode == 0 and "stopped" in out
    for port, kind in ((4560 + instance, socket.SOCK_STREAM), (GCS_LOCAL_BASE_PORT + instance, socket.SOCK_DGRAM),
                       (14580 + instance, socket.SOCK_DGRAM)):  # all free again (TCP: as a restarted sim binds)
        with socket.socket(socket.AF_INET, kind) as s:
            if kind == socket.SOCK_STREAM:
                s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)  # TIME_WAIT of the closed link is fine
            s.bind(("127.0.0.1", port))
            if kind == socket.SOCK_STREAM:
                s.listen()
    assert (tmp_path / "run" / TRUTH_FILE).exists() and (tmp_path / "run" / "autopilot.ulg").exists()
