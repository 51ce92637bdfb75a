"""Several ground stations at once on the SITL pair (speed factor 10, `--allow-sysid 255,245,254`):
a QGroundControl-like pymavlink client (255/190) and a MAVProxy-like one (254/190) share the GCS
link, MAVSDK (245/190) is on the API link, and a stranger (42) speaks on the GCS link. While QGC
uploads, MAVSDK's upload is refused; afterwards all three download the same stored mission; when
MAVSDK arms and takes off, the two others see it armed and in the air, and landed and disarmed at
the end. The stranger's ARM is ignored, counted and reported once (STATUSTEXT and console)."""
import json
import math
import subprocess
import sys
import threading
import time

import pytest
from pymavlink import mavutil

from autopilot.mavlink.messages import GCS_LOCAL_BASE_PORT
from autopilot.mavlink.sysid_policy import ignoring_text
from coax_sim.launcher import Pair

pytestmark = pytest.mark.slow  # starts the SITL processes and flies

M = mavutil.mavlink
NAN = math.nan
INSTANCE = 35  # no other test's
SYSID = INSTANCE + 1
STRANGER = 42
N_ITEMS = 8
ITEM_GAP_S = 0.25  # wall s between QGC's items (2.5 sim s: inside the vehicle's 5 s upload timeout)


def recv(conn, kind, timeout=30.0, cond=lambda m: True):
    """The next message of a type from the vehicle that meets cond (wall-clock backstop)."""
    t_end = time.monotonic() + timeout
    while time.monotonic() < t_end:
        m = conn.recv_match(type=kind, blocking=True, timeout=0.5)
        if m is not None and m.get_srcSystem() == SYSID and cond(m):
            return m
    raise AssertionError(f"no {kind} within {timeout} s")


def for_me(conn):
    """A reply addressed to this client (every client of a link sees every reply: udp.py)."""
    return lambda m: (m.target_system, m.target_component) == (conn.source_system, conn.source_component)


def gcs_client(sysid: int, heard: bool = True):
    """A pymavlink client on the GCS link that speaks first (a HEARTBEAT); heard: wait for the vehicle's."""
    conn = mavutil.mavlink_connection(f"udpout:127.0.0.1:{GCS_LOCAL_BASE_PORT + INSTANCE}", source_system=sysid,
                                      source_component=M.MAV_COMP_ID_MISSIONPLANNER)
    conn.mav.heartbeat_send(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 0)
    if heard:
        recv(conn, "HEARTBEAT")
    return conn


def items(home_lat: int, home_lon: int) -> list[tuple[int, int, float]]:
    """(lat degE7, lon degE7, relative alt m) of N_ITEMS waypoints north of home."""
    return [(home_lat + 180 * k, home_lon, 2.0 + 0.1 * k) for k in range(N_ITEMS)]


def qgc_upload(conn, points, started: threading.Event, result: list) -> None:
    """QGC's upload, one item per request, slowly (MAVSDK tries its own meanwhile)."""
    conn.mav.mission_count_send(SYSID, 1, len(points), M.MAV_MISSION_TYPE_MISSION)
    sent = 0  # items sent
    while True:
        m = conn.recv_match(type=["MISSION_REQUEST_INT", "MISSION_ACK"], blocking=True, timeout=10)
        if m is None:
            result.append("timeout")
            return
        if not for_me(conn)(m):
            continue
        if m.get_type() == "MISSION_ACK":
            result.append(m.type)
            return
        if m.seq < sent:  # a re-request of an item already on its way (the vehicle asks every 0.5 sim s)
            continue
        started.set()
        time.sleep(ITEM_GAP_S)
        sent = m.seq + 1
        lat, lon, alt = points[m.seq]
        conn.mav.mission_item_int_send(SYSID, 1, m.seq, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, M.MAV_CMD_NAV_WAYPOINT,
                                       int(m.seq == 0), 1, 0, 0.3, 0, NAN, lat, lon, alt, M.MAV_MISSION_TYPE_MISSION)


def pymavlink_download(conn) -> list[tuple[int, int, int, float]]:
    """The stored mission as this client downloads it (after reading what its socket buffer
    held meanwhile: full, it drops the replies)."""
    flush(conn)
    conn.mav.mission_request_list_send(SYSID, 1, M.MAV_MISSION_TYPE_MISSION)
    count = recv(conn, "MISSION_COUNT", cond=for_me(conn)).count
    out = []
    for seq in range(count):
        conn.mav.mission_request_int_send(SYSID, 1, seq, M.MAV_MISSION_TYPE_MISSION)
        m = recv(conn, "MISSION_ITEM_INT", cond=lambda m, s=seq: for_me(conn)(m) and m.seq == s)
        out.append((m.command, m.x, m.y, round(m.z, 3)))
    conn.mav.mission_ack_send(SYSID, 1, M.MAV_MISSION_ACCEPTED, M.MAV_MISSION_TYPE_MISSION)
    return out


def flush(conn) -> None:
    """Read what the client's socket buffer holds (full, it drops the newest datagrams)."""
    while conn.recv_match(blocking=False) is not None:
        pass


def watch_flight(conns, timeout: float = 120.0) -> None:
    """Read every client at once until each has seen the vehicle armed off the ground (taking
    off, in the air or landing), then disarmed on the ground (HEARTBEAT's armed bit,
    EXTENDED_SYS_STATE's landed state)."""
    state = [dict(armed=False, landed=M.MAV_LANDED_STATE_ON_GROUND, phase=0) for _ in conns]
    goals = (lambda armed, landed: armed and landed != M.MAV_LANDED_STATE_ON_GROUND,
             lambda armed, landed: not armed and landed == M.MAV_LANDED_STATE_ON_GROUND)
    t_end = time.monotonic() + timeout
    while any(s["phase"] < len(goals) for s in state):
        assert time.monotonic() < t_end, f"phases seen per client: {[s['phase'] for s in state]}"
        for conn, s in zip(conns, state, strict=True):
            m = conn.recv_match(type=["HEARTBEAT", "EXTENDED_SYS_STATE"], blocking=True, timeout=0.01)
            if m is None or (m.get_srcSystem(), m.get_srcComponent()) != (SYSID, 1):
                continue
            if m.get_type() == "HEARTBEAT":
                s["armed"] = bool(m.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED)
            else:
                s["landed"] = m.landed_state
            if s["phase"] < len(goals) and goals[s["phase"]](s["armed"], s["landed"]):
                s["phase"] += 1


class MavsdkPeer:
    """tests/flight/mavsdk_peer.py in its own process: one command, one JSON answer."""

    def __init__(self, url: str):
        self.proc = subprocess.Popen([sys.executable, "-m", "tests.flight.mavsdk_peer", url], stdin=subprocess.PIPE,
                                     stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, bufsize=1)
        self.lines: list[str] = []
        assert self.answer() == {"ready": True}

    def ask(self, command: str) -> None:
        self.proc.stdin.write(command + "\n")
        self.proc.stdin.flush()

    def answer(self, timeout: float = 120.0) -> dict:
        t_end = time.monotonic() + timeout
        while time.monotonic() < t_end:
            line = self.proc.stdout.readline()
            if not line:
                break
            self.lines.append(line)
            if line.startswith("{"):
                return json.loads(line)
        raise AssertionError("MAVSDK client gave no answer:\n" + "".join(self.lines[-30:]))

    def close(self) -> None:
        try:
            self.ask("quit")
            self.proc.wait(10)
        except (OSError, subprocess.TimeoutExpired):
            self.proc.kill()
            self.proc.wait()


def test_qgc_mavsdk_and_mavproxy_at_once_see_one_mission_and_one_flight(tmp_path):
    run = tmp_path / "sitl"
    with Pair(run, instance=INSTANCE, speed_factor=10.0, params_file=tmp_path / "params.json",
              autopilot_args=("--allow-sysid", "255,245,254")) as pair:
        qgc, proxy, stranger = gcs_client(255), gcs_client(254), gcs_client(STRANGER, heard=False)
        stranger.mav.command_long_send(SYSID, 1, M.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, NAN, NAN, NAN, NAN, NAN)
        sdk = MavsdkPeer(pair.mavsdk_url)
        try:
            home = recv(qgc, "HOME_POSITION")
            points = items(home.latitude, home.longitude)
            started, result = threading.Event(), []
            upload = threading.Thread(target=qgc_upload, args=(qgc, points, started, result))
            upload.start()
            assert started.wait(10)
            sdk.ask(f"upload {home.latitude} {home.longitude + 500}")
            refused = sdk.answer()
            upload.join(60)
            assert result == [M.MAV_MISSION_ACCEPTED]
            assert refused["upload"] != "ok", "MAVSDK's upload during QGC's was accepted"
            stored = [[M.MAV_CMD_NAV_WAYPOINT, lat, lon, round(alt, 3)] for lat, lon, alt in points]
            sdk.ask("download")
            assert sdk.answer()["items"] == stored
            assert [list(i) for i in pymavlink_download(qgc)] == stored
            assert [list(i) for i in pymavlink_download(proxy)] == stored
            for conn in (qgc, proxy):
                flush(conn)
            sdk.ask("fly")  # MAVSDK arms, takes off and lands; the others watch
            watch_flight((qgc, proxy))
            assert sdk.answer() == {"flown": True}
            assert stranger.recv_match(blocking=True, timeout=1.0) is None  # no peer: nothing sent to it
        finally:
            sdk.close()
            for conn in (qgc, proxy, stranger):
                conn.close()
    tlog = mavutil.mavlink_connection(str(run / "gcs.tlog"))
    texts = [m.text for m in iter(lambda: tlog.recv_match(type="STATUSTEXT"), None)]
    assert texts.count(ignoring_text(STRANGER)) == 1
    log = (run / "autopilot.log").read_text()
    assert log.count(ignoring_text(STRANGER)) == 1, log
    assert f"messages from system {STRANGER} on the GCS link" in log
