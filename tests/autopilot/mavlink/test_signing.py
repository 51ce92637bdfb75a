"""MAVLink 2 signing on the vehicle's UDP links (issue 14): a vehicle (``MavlinkPilot.idle``: the
links read and handled, the replies sent; no simulator) on loopback ports of its own, probed by
pymavlink clients (``setup_signing``, the client side a GCS script uses) that send unsigned,
with a wrong key, replayed and with the right key, and what each got; SETUP_SIGNING; the key
and timestamp persisting across a restart; MAV_SIGN_CFG without a key."""
import hashlib
import os
import stat
import threading
import time

import pytest
from pymavlink import mavutil
from pymavlink.dialects.v20 import common as mavlink

from autopilot.app.compose import MavlinkPilot, Vehicle
from autopilot.mavlink.link import API, GCS
from autopilot.mavlink.params import ParamStore
from autopilot.mavlink.signing import NEW_STREAM_TICKS, Drops, key_path, wall_timestamp
from autopilot.mavlink.udp import UdpEndpoint
from coax_model.airframe import load_airframe
from tests.flight.mavproxy_console import MAVPROXY, MavproxyConsole

M = mavlink
AF = load_airframe()
PORT = 18570 + 160  # this file's instances 160..161: GCS link 18730 (API 18731)
KEY = bytes(range(32))
OTHER_KEY = bytes(range(1, 33))
GCS_IDS = (255, 190)


class Rig:
    """A vehicle whose GCS link listens on PORT, and clients talking to it."""

    def __init__(self, params_path):
        self.store = ParamStore(path=params_path)
        self.vehicle = Vehicle(AF, self.store)
        module = self.vehicle.module
        self.endpoints = {link: UdpEndpoint(module.sysid, module.compid, ("127.0.0.1", PORT + link),
                                            ("127.0.0.1", 9))  # the default remote: discard
                          for link in (GCS, API)}
        self.pilot = MavlinkPilot(self.vehicle, self.endpoints)
        self.module = module
        self.clients: list = []

    def client(self, key=None, ids=GCS_IDS, link_id=0):
        """A pymavlink ``udpout:`` client of the GCS link, signing with key (None: unsigned)."""
        conn = mavutil.mavlink_connection(f"udpout:127.0.0.1:{PORT + GCS}", source_system=ids[0],
                                          source_component=ids[1])
        if key is not None:
            conn.setup_signing(key, sign_outgoing=True, link_id=link_id)
        self.clients.append(conn)
        return conn

    def pump(self, rounds=3):
        for _ in range(rounds):
            time.sleep(0.02)
            self.pilot.idle()

    def probe(self, conn):
        """A MAV_CMD_REQUEST_MESSAGE from conn: the COMMAND_ACK it got, or None."""
        conn.mav.command_long_send(1, 1, M.MAV_CMD_REQUEST_MESSAGE, 0, M.MAVLINK_MSG_ID_AUTOPILOT_VERSION,
                                   0, 0, 0, 0, 0, 0)
        self.pump()
        return received(conn, "COMMAND_ACK")

    def close(self):
        for conn in self.clients:
            conn.close()
        for ep in self.endpoints.values():
            ep.close()

    def drops(self):
        return self.module.signing.links[GCS].drops


def take(conn, kind):
    """The messages of that type conn got since the last take of that type (the others kept)."""
    inbox = conn.__dict__.setdefault("inbox", [])
    while (m := conn.recv_match(blocking=False)) is not None:
        inbox.append(m)
    out = [m for m in inbox if m.get_type() == kind]
    inbox[:] = [m for m in inbox if m.get_type() != kind]
    return out


def received(conn, kind):
    """The last message of that type conn got (None if none)."""
    got = take(conn, kind)
    return got[-1] if got else None


def texts(conn):
    return [m.text for m in take(conn, "STATUSTEXT")]


@pytest.fixture(autouse=True)
def mavlink2(monkeypatch):
    """pymavlink's clients in MAVLink 2 from their first frame (mavutil starts in MAVLink 1, the
    unsigned wire, and switches only once it hears a MAVLink 2 frame); restored afterwards."""
    was = "MAVLINK20" in os.environ
    monkeypatch.setenv("MAVLINK20", "1")
    mavutil.set_dialect("common")
    yield
    if not was:
        monkeypatch.delenv("MAVLINK20")
        mavutil.set_dialect("common")


@pytest.fixture
def rig(tmp_path):
    r = Rig(tmp_path / "params.json")
    yield r
    r.close()


def signing_on(rig, key=KEY):
    assert rig.store.set("MAV_SIGN_CFG", 1) is None
    rig.module.signing.set_key(key)
    assert rig.module.signing.active


def test_signing_off_answers_everyone_unsigned(rig):
    ack = rig.probe(rig.client())
    assert ack is not None and ack.result == M.MAV_RESULT_ACCEPTED and not ack.get_signed()
    assert rig.drops() == Drops()


def test_probes_unsigned_wrong_key_replayed_and_right_key(rig):
    signing_on(rig)
    right = rig.client(KEY)
    ack = rig.probe(right)  # answered, and the answer is signed with the key (the client checked it)
    assert ack is not None and ack.result == M.MAV_RESULT_ACCEPTED and ack.get_signed()
    assert rig.probe(rig.client()) is None  # unsigned: dropped
    assert rig.probe(rig.client(OTHER_KEY)) is None  # wrong key: dropped
    # a frame signed with the key, captured and sent again: replayed, dropped
    frame = right.mav.command_long_encode(1, 1, M.MAV_CMD_REQUEST_MESSAGE, 0,
                                          M.MAVLINK_MSG_ID_AUTOPILOT_VERSION, 0, 0, 0, 0, 0, 0).pack(right.mav)
    right.write(frame)
    rig.pump()
    assert received(right, "COMMAND_ACK") is not None
    replayer = rig.client()
    replayer.write(frame)
    rig.pump()
    assert received(right, "COMMAND_ACK") is None and received(replayer, "COMMAND_ACK") is None
    assert rig.drops() == Drops(unsigned=1, bad=1, replayed=1)
    assert rig.module.signing.links[API].drops == Drops()


def test_drops_are_reported_at_most_every_10_s_of_sim_time(rig):
    signing_on(rig)
    right, stranger = rig.client(KEY), rig.client()
    rig.probe(right)
    texts(right)
    for _ in range(3):
        rig.probe(stranger)
    reports = [t for t in texts(right) if t.startswith("Signing: dropped")]
    assert reports == ["Signing: dropped 1 unsigned, 0 bad, 0 replayed"]  # the first at once, then quiet
    rig.module.t += 10.0  # sim time goes on (the vehicle is idle here)
    rig.pump()
    assert "Signing: dropped 2 unsigned, 0 bad, 0 replayed" in texts(right)
    rig.module.t += 10.0
    rig.pump()
    assert not [t for t in texts(right) if t.startswith("Signing: dropped")]  # no drops, no report


def test_an_unsigned_gcs_heartbeat_only_tells_that_a_gcs_is_there(rig):
    signing_on(rig)
    stranger = rig.client()
    stranger.mav.heartbeat_send(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, M.MAV_STATE_ACTIVE)
    rig.module.t = 3.0
    rig.pump()
    assert rig.vehicle.commander._gcs_heard == 3.0  # the data-link failsafe saw a ground station
    assert GCS_IDS not in rig.module._peers  # never a peer to route to
    assert received(stranger, "HEARTBEAT") is None  # nothing sent to it
    assert rig.drops() == Drops()  # an allowed unsigned message is not a drop


def test_a_forged_frame_does_not_lock_the_key_holder_out(rig):
    """pymavlink records a stream's timestamp before it checks the signature: a frame with a
    wrong signature and a far-future timestamp in the key holder's stream would make every
    later frame of the holder a replay. The vehicle undoes it."""
    signing_on(rig)
    right = rig.client(KEY)
    forger = rig.client(OTHER_KEY)
    forger.mav.signing.timestamp = wall_timestamp() + 1000 * NEW_STREAM_TICKS
    assert rig.probe(forger) is None
    ack = rig.probe(right)
    assert ack is not None and ack.result == M.MAV_RESULT_ACCEPTED
    assert rig.drops() == Drops(bad=1)


def setup_signing(conn, key, timestamp=None):
    conn.mav.setup_signing_send(1, 1, list(key), wall_timestamp() if timestamp is None else timestamp)


def test_setup_signing_is_accepted_while_signing_is_off(rig, tmp_path):
    setup_signing(rig.client(), KEY)
    rig.pump()
    assert rig.module.signing.key == KEY and not rig.module.signing.active  # MAV_SIGN_CFG is 0
    path = key_path(tmp_path / "params.json")
    assert stat.S_IMODE(os.stat(path).st_mode) == 0o600


def test_setup_signing_while_signing_is_on_needs_the_current_key(rig):
    signing_on(rig)
    setup_signing(rig.client(), OTHER_KEY)  # unsigned: dropped
    setup_signing(rig.client(OTHER_KEY), OTHER_KEY)  # signed with another key: dropped
    rig.pump()
    assert rig.module.signing.key == KEY and rig.drops() == Drops(unsigned=1, bad=1)
    holder = rig.client(KEY)
    setup_signing(holder, OTHER_KEY)  # signed with the current key: the new key
    rig.pump()
    assert rig.module.signing.key == OTHER_KEY
    assert rig.probe(holder) is None  # the old key no longer works
    assert rig.probe(rig.client(OTHER_KEY)) is not None
    setup_signing(rig.client(OTHER_KEY), bytes(32), 0)  # the spec's all-zero key: signing stops
    rig.pump()
    assert rig.module.signing.key is None and rig.probe(rig.client()) is not None


def test_key_and_timestamp_persist_across_a_restart(tmp_path):
    first = Rig(tmp_path / "params.json")
    try:
        signing_on(first)
        assert first.probe(first.client(KEY)) is not None
        first.module.signing.save()
        used = first.module.signing.timestamp()
    finally:
        first.close()
    again = Rig(tmp_path / "params.json")
    try:
        signing = again.module.signing
        assert signing.active and signing.key == KEY  # MAV_SIGN_CFG and the key both persisted
        assert signing.timestamp() >= used  # never back
        assert again.probe(again.client()) is None
        ack = again.probe(again.client(KEY))
        assert ack is not None and ack.get_signed()
    finally:
        again.close()


def test_mav_sign_cfg_without_a_key_is_said_once_and_nothing_is_signed(rig):
    assert rig.store.set("MAV_SIGN_CFG", 1) is None
    conn = rig.client()
    ack = rig.probe(conn)
    assert ack is not None and not ack.get_signed()  # unsigned traffic still works
    rig.probe(conn)
    assert [t for t in texts(conn) if "no key" in t] == ["Signing: MAV_SIGN_CFG=1 but no key: not signing"]


def test_mav_sign_cfg_applies_at_once(rig):
    rig.module.signing.set_key(KEY)
    stranger = rig.client()
    assert rig.probe(stranger) is not None  # a key, MAV_SIGN_CFG 0: not signing
    assert rig.store.set("MAV_SIGN_CFG", 1) is None
    assert rig.probe(stranger) is None
    assert rig.store.set("MAV_SIGN_CFG", 0) is None
    assert rig.probe(stranger) is not None


def test_the_drop_counters_go_into_the_ulog(rig, tmp_path):
    from pyulog import ULog

    from autopilot.logger.flight_ulog import FlightUlog

    path = tmp_path / "autopilot.ulg"
    with FlightUlog(path, {}, {}, airframe=AF) as ulog:
        rig.module.signing.on_drops = ulog.signing
        signing_on(rig)
        rig.probe(rig.client())
        rig.probe(rig.client(OTHER_KEY))
    rows = {d.name: d.data for d in ULog(str(path)).data_list}["mavlink_signing"]
    last = {k: int(v[-1]) for k, v in rows.items() if k != "timestamp"}
    assert last == {"unsigned[0]": 1, "unsigned[1]": 0, "bad[0]": 1, "bad[1]": 0, "replayed[0]": 0, "replayed[1]": 0}
    assert len(rows["timestamp"]) == 2  # a row when a frame is dropped


@pytest.mark.slow  # starts MAVProxy
@pytest.mark.skipif(MAVPROXY is None, reason="MAVProxy is installed by make setup")
def test_mavproxy_signing_setup_gives_the_vehicle_its_key_and_then_signs(rig, tmp_path):
    """MAVProxy's ``signing setup PASSPHRASE``: SETUP_SIGNING with SHA-256(PASSPHRASE), then its
    frames signed; with MAV_SIGN_CFG set (by MAVProxy, signed) it is answered, a stranger not."""
    stop = threading.Event()

    def serve():  # the vehicle, idle, every 20 ms
        while not stop.is_set():
            rig.pilot.idle()
            time.sleep(0.02)
    server = threading.Thread(target=serve, daemon=True)
    server.start()
    try:
        with MavproxyConsole(f"udpout:127.0.0.1:{PORT + GCS}", 1, tmp_path) as mavproxy:
            mavproxy.wait_for("Detected vehicle 1:1")
            mavproxy.say("module load signing")  # MAVProxy loads it by default ("already loaded")
            mavproxy.say("signing setup coax-secret")
            mavproxy.wait_for("Signing: key set")  # the vehicle's STATUSTEXT, unsigned (MAV_SIGN_CFG still 0)
            mavproxy.wait_for("Received")  # its parameter download ("Received N parameters"): it knows MAV_SIGN_CFG
            mavproxy.say("param set MAV_SIGN_CFG 1")  # signed with the new key: taken
            t_end = time.monotonic() + 30
            while not rig.module.signing.active:
                assert time.monotonic() < t_end, mavproxy.tail()
                time.sleep(0.1)
            mavproxy.say("long DO_SET_MODE 1 4 3")  # Hold
            mavproxy.wait_for("DO_SET_MODE: ACCEPTED")  # MAVProxy now takes only signed frames: the ACK was signed
    finally:
        stop.set()
        server.join(5)
    assert rig.module.signing.key == hashlib.sha256(b"coax-secret").digest()
    assert rig.probe(rig.client()) is None  # a stranger: dropped
