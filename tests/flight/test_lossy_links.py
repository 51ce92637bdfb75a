"""Transfers through a lossy link (tests/flight/lossy_proxy.py: 20 % loss each way, 5 %
duplication, 5 % reordering held up to 50 ms) between the clients and the vehicle's API link:
the MAVSDK square mission flies; a 20-item mission download and a full parameter download by
QGroundControl's rules are complete and identical to what a clean link gets; a duplicated ARM
or TAKEOFF does nothing twice; at 50 % loss an upload and a parameter download fail cleanly and
never leave a partial mission. References come over the vehicle's GCS link, which stays clean."""
from __future__ import annotations

import math
import subprocess
import sys
import time
from dataclasses import astuple

import pytest
from pymavlink import mavutil

from autopilot.commander.modes import Mode
from coax_model.airframe import load_airframe
from coax_sim.launcher import Pair
from coax_sim.scenarios import ScenarioParams
from coax_sim.via_mavsdk import check_flight, script_argv
from sitl.truth_log import TRUTH_FILE
from tests.flight.lossy_proxy import Impairment, LossyProxy
from tests.flight.test_gcs_clients import gcs_link, recv

pytestmark = pytest.mark.slow  # starts the SITL processes

M = mavutil.mavlink
NAN = math.nan
INSTANCE, SQUARE_INSTANCE = 44, 45  # no other test's
MAVSDK_BASE_PORT = 34540  # where MAVSDK listens behind the proxy: + instance
SPEED_FACTOR = 10.0
REPLY_WALL_S = 0.5  # a client's wait for one reply before it asks again (MAVSDK's default timeout), wall s
RETRIES = 5  # asks per item / parameter before a client gives up (MAVSDK's mission retries; QGC's per parameter)
# At 20 % loss each way one ask fails with 1 - 0.8**2 = 0.36, all 5 with 0.6 %: one of 20 items or
# missing parameters then fails 12 % of the downloads. The 20 % tests ask up to PATIENT times
# (3.7e-5 per item) so they test the vehicle, not the clients' budget (docs/gcs.md#lossy-links).
PATIENT = 10
LAT, LON = 473977419, 85455938  # degE7, near the default home


class TransferFailed(AssertionError):
    """A client gave up: what it was waiting for."""


def proxied_client(proxy: LossyProxy):
    """A pymavlink ground station (sysid 255, as QGC) on the proxy's client side; it speaks first
    (its HEARTBEAT every REPLY_WALL_S until the vehicle's arrives, some are lost)."""
    conn = mavutil.mavlink_connection(f"udpout:127.0.0.1:{proxy.client_port}", source_system=255,
                                      source_component=190)
    for _ in range(40):
        conn.mav.heartbeat_send(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 0)
        hb = conn.recv_match(type="HEARTBEAT", blocking=True, timeout=REPLY_WALL_S)
        if hb is not None and hb.get_srcComponent() == 1:
            conn.target_system = hb.get_srcSystem()
            return conn
    raise TransferFailed("no vehicle HEARTBEAT through the proxy")


def ask(conn, send, kind: str, cond, what: str, retries: int):
    """send(), then wait REPLY_WALL_S for a reply of kind meeting cond; retries asks in all."""
    for _ in range(retries):
        send()
        t_end = time.monotonic() + REPLY_WALL_S
        while time.monotonic() < t_end:
            m = conn.recv_match(type=kind, blocking=True, timeout=max(t_end - time.monotonic(), 0.01))
            if m is not None and cond(m):
                return m
    raise TransferFailed(f"no {kind} for {what} after {retries} asks")


def download_params(conn, retries: int = RETRIES) -> dict[str, tuple[str, int]]:
    """QGroundControl's parameter download: PARAM_REQUEST_LIST (asked again while nothing comes),
    take the stream, then fetch every missing index by PARAM_REQUEST_READ, retries asks each.
    {name: (param_value, param_type)}, without _HASH_CHECK."""
    m = ask(conn, lambda: conn.mav.param_request_list_send(conn.target_system, 1), "PARAM_VALUE",
            lambda m: True, "PARAM_REQUEST_LIST", retries)
    count = m.param_count
    values = {}
    while m is not None:  # the stream, until it is quiet
        if m.param_index < count:  # not _HASH_CHECK (index 0xFFFF)
            values[m.param_index] = m
        m = conn.recv_match(type="PARAM_VALUE", blocking=True, timeout=REPLY_WALL_S)
    for index in range(count):
        if index not in values:
            read = lambda i=index: conn.mav.param_request_read_send(conn.target_system, 1, b"", i)  # noqa: E731
            values[index] = ask(conn, read, "PARAM_VALUE", lambda m, i=index: m.param_index == i,
                                f"parameter index {index}", retries)
    return {m.param_id: (str(m.param_value), m.param_type) for m in values.values()}  # str: NaN == NaN


def download_mission(conn, retries: int = RETRIES) -> list[tuple]:
    """MAVSDK's download: MISSION_REQUEST_LIST, each MISSION_REQUEST_INT asked up to retries
    times, the final ACK; the items as tuples of their fields."""
    mc = ask(conn, lambda: conn.mav.mission_request_list_send(conn.target_system, 1, M.MAV_MISSION_TYPE_MISSION),
             "MISSION_COUNT", lambda m: True, "MISSION_REQUEST_LIST", retries)
    items = []
    for seq in range(mc.count):
        m = ask(conn, lambda s=seq: conn.mav.mission_request_int_send(conn.target_system, 1, s),
                "MISSION_ITEM_INT", lambda m, s=seq: m.seq == s, f"item {seq}", retries)
        items.append(fields(m))
    conn.mav.mission_ack_send(conn.target_system, 1, M.MAV_MISSION_ACCEPTED)
    return items


def fields(m) -> tuple:
    return (m.seq, m.frame, m.command, m.current, m.autocontinue, m.param1, m.param2, m.param3, m.param4, m.x, m.y,
            m.z, m.mission_type)


def upload_mission(conn, items: list[tuple]) -> int:
    """QGroundControl's upload: MISSION_COUNT (again while no request comes), each requested item,
    the last one again while no MISSION_ACK comes, each requested one again when asked again
    (RETRIES sends of each message in all); the ACK's result, or TransferFailed."""
    def send() -> None:
        if seq is None:
            conn.mav.mission_count_send(conn.target_system, 1, len(items))
        else:
            conn.mav.mission_item_int_send(conn.target_system, 1, *items[seq])

    seq, sends = None, 0
    while sends < RETRIES:
        send()
        sends += 1
        t_end = time.monotonic() + REPLY_WALL_S
        while time.monotonic() < t_end:
            m = conn.recv_match(type=["MISSION_REQUEST_INT", "MISSION_ACK"], blocking=True,
                                timeout=max(t_end - time.monotonic(), 0.01))
            if m is None:
                continue
            if m.get_type() == "MISSION_ACK":
                return m.type
            if m.seq != seq:  # a new request: a fresh budget
                seq, sends = m.seq, 0
            break  # (re)send what is asked for
    raise TransferFailed(f"upload: no reply after {RETRIES} sends (last request {seq})")


def mission(n: int, dx: int = 0) -> list[tuple]:
    """n waypoints 1 m apart (frame GLOBAL_RELATIVE_ALT_INT, 3 m), the first current; as MISSION_ITEM_INT fields."""
    return [(k, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, M.MAV_CMD_NAV_WAYPOINT, int(k == 0), 1, 0.0, 0.5, 0.0, NAN,
             LAT + 90 * k + dx, LON, 3.0, M.MAV_MISSION_TYPE_MISSION) for k in range(n)]


def comparable(items) -> list[tuple]:
    return [tuple("nan" if isinstance(v, float) and math.isnan(v) else v for v in i) for i in items]


@pytest.fixture(scope="module")
def pair(tmp_path_factory):
    out = tmp_path_factory.mktemp("lossy")
    with Pair(out / "sitl", instance=INSTANCE, speed_factor=SPEED_FACTOR, params_file=out / "params.json") as p:
        clean = gcs_link(INSTANCE)  # the reference: the GCS link, not proxied
        assert upload_mission(clean, mission(20)) == M.MAV_MISSION_ACCEPTED
        yield p, clean


@pytest.fixture
def clean(pair):
    """The clean GCS link, its backlog read (idle during another test, its socket buffer filled
    with telemetry and the kernel dropped what came next: replies included)."""
    conn = pair[1]
    while conn.recv_match(blocking=False) is not None:
        pass
    return conn


def test_mission_and_parameter_downloads_at_20_percent_loss_are_complete_and_identical(clean):
    reference_params, reference_mission = download_params(clean), download_mission(clean)
    assert len(reference_mission) == 20
    with LossyProxy(INSTANCE, Impairment(loss=0.2), seed=1) as proxy:
        conn = proxied_client(proxy)
        assert comparable(download_mission(conn, PATIENT)) == comparable(reference_mission)
        params = download_params(conn, PATIENT)
    assert params == reference_params and len(params) > 50
    down = proxy.stats["down"]
    assert down.dropped_about(0.2) and down.duplicated > 10 and down.reordered > 10  # the link was as bad as it says


def test_a_duplicated_arm_or_takeoff_does_nothing_twice(clean):
    """Each COMMAND_LONG datagram arrives twice (a duplicating link): both copies get the same
    COMMAND_ACK and the state is what one copy gives (armed; TAKEOFF, then HOLD at the altitude)."""
    conn = clean
    assert recv(conn, "SYS_STATUS", timeout=60,
                cond=lambda m: m.onboard_control_sensors_health & M.MAV_SYS_STATUS_PREARM_CHECK)
    home_alt = recv(conn, "GLOBAL_POSITION_INT").relative_alt / 1000

    def twice(cmd: int, *p: float) -> list[int]:
        data = conn.mav.command_long_encode(conn.target_system, 1, cmd, 0,
                                            *(list(p) + [NAN] * (7 - len(p)))).pack(conn.mav)
        conn.write(data)
        conn.write(data)
        return [recv(conn, "COMMAND_ACK", cond=lambda m: m.command == cmd).result for _ in range(2)]

    assert twice(M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == [M.MAV_RESULT_ACCEPTED] * 2
    assert twice(M.MAV_CMD_NAV_TAKEOFF, -1, 0, 0, NAN, NAN, NAN, NAN) == [M.MAV_RESULT_ACCEPTED] * 2
    hb = recv(conn, "HEARTBEAT", cond=lambda m: m.get_srcComponent() == 1)
    assert hb.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED and Mode.from_custom_mode(hb.custom_mode) is Mode.TAKEOFF
    recv(conn, "HEARTBEAT", timeout=60, cond=lambda m: m.get_srcComponent() == 1
         and Mode.from_custom_mode(m.custom_mode) is Mode.HOLD)
    climbed = recv(conn, "GLOBAL_POSITION_INT").relative_alt / 1000 - home_alt
    assert twice(M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == [M.MAV_RESULT_ACCEPTED] * 2  # armed already: no change
    hb = recv(conn, "HEARTBEAT", cond=lambda m: m.get_srcComponent() == 1)
    assert hb.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED and Mode.from_custom_mode(hb.custom_mode) is Mode.HOLD
    assert climbed > 1.0
    conn.mav.set_mode_send(conn.target_system, M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, Mode.LAND.custom_mode)
    recv(conn, "HEARTBEAT", timeout=90, cond=lambda m: m.get_srcComponent() == 1 and not m.base_mode & 128)


def test_at_50_percent_loss_transfers_fail_cleanly_and_no_partial_mission_is_stored(clean):
    old = download_mission(clean)
    new = mission(20, dx=7)
    with LossyProxy(INSTANCE, Impairment(loss=0.5), seed=2) as proxy:
        conn = proxied_client(proxy)
        t0 = time.monotonic()
        try:  # gives up, or the vehicle ends it (MISSION_ACK ERROR "Operation timeout")
            result = upload_mission(conn, new)
        except TransferFailed:
            result = None
        with pytest.raises(TransferFailed):
            download_params(conn)
        assert time.monotonic() - t0 < 120.0  # each gave up within its retries, none hung
    time.sleep(1.0)  # > the vehicle's upload timeout (5 sim s at speed factor 10)
    stored = comparable(download_mission(clean))
    # The vehicle re-requests a lost item every 0.5 sim s, so this client (which re-sends on each
    # request) can even get through: seed 2 did. Either way the list is whole: the new one after
    # an ACCEPTED, else the old or (its final ACK lost) the new one.
    assert stored == comparable(new) if result == M.MAV_MISSION_ACCEPTED else stored in (comparable(old),
                                                                                          comparable(new))
    assert proxy.stats["up"].dropped_about(0.5)


def test_mavsdk_square_mission_at_20_percent_loss_uploads_flies_lands_and_disarms(tmp_path):
    port = MAVSDK_BASE_PORT + SQUARE_INSTANCE
    argv = script_argv("square", ScenarioParams())
    with Pair(tmp_path, instance=SQUARE_INSTANCE, speed_factor=SPEED_FACTOR, params_file=tmp_path / "params.json"), \
            LossyProxy(SQUARE_INSTANCE, Impairment(loss=0.2), seed=3, client=("127.0.0.1", port)) as proxy:
        run = subprocess.run([sys.executable, "-m", "gcs_scripts.square", "--url", f"udpin://0.0.0.0:{port}", *argv],
                             capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, (run.stdout + run.stderr)[-3000:]
    assert "uploaded" in run.stdout and "mission finished" in run.stdout
    check = check_flight(tmp_path / TRUTH_FILE, "square", argv, load_airframe(None).rest_height)
    assert check.landed and check.disarmed, astuple(check)
    assert proxy.stats["up"].dropped_about(0.2) and proxy.stats["down"].dropped_about(0.2)
