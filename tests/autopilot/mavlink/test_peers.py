"""Several clients on one link, and strangers (in process, real UDP on loopback, sim time): every
client that spoke keeps the stream when another speaks (issue 14: one stranger's HEARTBEAT took
all telemetry of the link away from the GCS), the peers are bounded, and with --allow-sysid a
stranger's HEARTBEAT, PARAM_SET, ARM, forced disarm in flight and mission upload are ignored,
counted and reported once. Two uploads at once: the second GCS is refused, both then download
the one stored mission. Ports: instance 34 (GCS link 18604, default remote 14574)."""
import math
import select
import socket
import subprocess
import sys
from functools import partial

import pytest
from pymavlink.dialects.v20 import common as mavlink

from autopilot.commander.modes import Mode
from autopilot.mavlink.link import API, GCS
from autopilot.mavlink.messages import API_BASE_PORT, GCS_LOCAL_BASE_PORT
from autopilot.mavlink.sysid_policy import SysidPolicy, ignoring_text, parse_sysids
from autopilot.mavlink.udp import MAX_PEERS, UdpEndpoint
from coax_link import wire
from tests.autopilot.mavlink.linkloop import LinkLoop
from tests.autopilot.mavlink.test_link import waypoint

M = mavlink
NAN = math.nan
INSTANCE = 34  # no other test's
VEHICLE = ("127.0.0.1", GCS_LOCAL_BASE_PORT + INSTANCE)
DEFAULT_REMOTE = ("127.0.0.1", API_BASE_PORT + INSTANCE)  # nobody listens there unless a test does
FORCE = 21196  # ARM_DISARM p2: force (PX4's magic number)


class Client:
    """A ground station on its own UDP port, speaking to the vehicle's endpoint."""

    def __init__(self, sysid: int, compid: int = M.MAV_COMP_ID_MISSIONPLANNER, bind=("127.0.0.1", 0)):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(bind)
        self.mav = wire.new_mavlink(sysid, compid)
        self.parser = wire.new_mavlink(sysid, compid)
        self.got: list = []
        self.sent = 0

    def send(self, msg) -> None:
        self.sock.sendto(msg.pack(self.mav), VEHICLE)
        self.sent += 1

    def heartbeat(self) -> None:
        self.send(self.mav.heartbeat_encode(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, M.MAV_STATE_ACTIVE))

    def read(self, wait_s: float = 0.0) -> None:
        """Every datagram waiting (after up to wait_s for the first)."""
        while select.select([self.sock], [], [], wait_s)[0]:
            data = self.sock.recv(65536)
            self.got.extend(m for m in self.parser.parse_buffer(data) or [] if m.get_type() != "BAD_DATA")
            wait_s = 0.0

    def take(self, name: str) -> list:
        return [m for m in self.got if m.get_type() == name]

    def close(self) -> None:
        self.sock.close()


@pytest.fixture
def clients():
    made: list[Client] = []
    yield lambda *a, **k: made.append(Client(*a, **k)) or made[-1]
    for c in made:
        c.close()


@pytest.fixture
def endpoint():
    eps: list[UdpEndpoint] = []
    yield lambda **k: eps.append(UdpEndpoint(1, 1, VEHICLE, DEFAULT_REMOTE, **k)) or eps[-1]
    for ep in eps:
        ep.close()


def burst(ep: UdpEndpoint, n: int) -> None:
    for i in range(n):
        ep.send(ep.mav.attitude_encode(i, 0, 0, 0, 0, 0, 0))


def test_a_strangers_heartbeat_does_not_take_the_stream_away(endpoint, clients):
    ep = endpoint()
    gcs, stranger = clients(255), clients(42)
    gcs.heartbeat()
    gcs.read(0.05)  # nothing yet: nobody sent
    assert [m.get_type() for m in ep.receive()] == ["HEARTBEAT"]
    burst(ep, 50)
    gcs.read(0.2)
    assert len(gcs.take("ATTITUDE")) == 50
    stranger.heartbeat()
    assert [m.get_srcSystem() for m in ep.receive()] == [42]
    burst(ep, 50)
    gcs.read(0.2)
    stranger.read(0.2)
    assert len(gcs.take("ATTITUDE")) == 100  # before the fix: 50 (the stranger took the second burst)
    assert len(stranger.take("ATTITUDE")) == 50


def test_a_client_listening_at_the_default_remote_keeps_the_stream_when_others_speak(endpoint, clients):
    """MAVSDK's udpin://0.0.0.0:14540+i listens where the vehicle sends before anyone spoke; a
    MAVProxy or pymavlink udpout client speaking first must not cut it off."""
    ep = endpoint()
    listener, talker = clients(245, bind=DEFAULT_REMOTE), clients(255)
    burst(ep, 10)
    talker.heartbeat()
    ep.receive()
    burst(ep, 10)
    listener.read(0.2)
    talker.read(0.2)
    assert (len(listener.take("ATTITUDE")), len(talker.take("ATTITUDE"))) == (20, 10)


def test_peers_are_bounded_and_the_one_silent_longest_goes_first(endpoint, clients):
    ep = endpoint()
    first, *others = [clients(200 + k) for k in range(MAX_PEERS)]
    for c in (first, *others):
        c.heartbeat()
        ep.receive()
    first.heartbeat()  # heard again: now the most recent
    ep.receive()
    newcomer = clients(250)
    newcomer.heartbeat()
    ep.receive()
    assert len(ep.peers) == MAX_PEERS
    burst(ep, 5)
    for c in (first, newcomer, *others[1:]):
        c.read(0.2)
        assert len(c.take("ATTITUDE")) == 5
    others[0].read(0.1)  # silent longest: dropped
    assert others[0].take("ATTITUDE") == []


def test_allow_sysid_drops_a_strangers_messages_counts_them_and_reports_once(endpoint, clients):
    said: list[int] = []
    policy = SysidPolicy(parse_sysids("255,245"), on_first=said.append)
    ep = endpoint(admit=partial(policy.admits, GCS))
    gcs, stranger = clients(255), clients(42)
    for _ in range(3):
        stranger.heartbeat()
    gcs.heartbeat()
    got = ep.receive()
    assert [m.get_srcSystem() for m in got] == [255]
    assert list(ep.peers) == [gcs.sock.getsockname()]  # the stranger is no peer: it hears nothing
    burst(ep, 5)
    stranger.read(0.1)
    assert stranger.got == []
    assert policy.ignored == {(GCS, 42): 3} and said == [42]
    assert ignoring_text(42) == "ignoring system 42 (not in --allow-sysid)"  # a STATUSTEXT holds 50 bytes
    assert len(ignoring_text(255)) <= 50


@pytest.mark.parametrize("text", ["", "0", "256", "255,,1", "42x", "-1", "1.5"])
def test_a_bad_sysid_list_is_refused_naming_the_flag(text):
    with pytest.raises(ValueError, match="--allow-sysid"):
        parse_sysids(text)


def test_coax_autopilot_refuses_a_bad_sysid_list_in_one_line_exit_2():
    r = subprocess.run([sys.executable, "-m", "autopilot.app.cli", "run", "--instance", str(INSTANCE),
                        "--sim", "tcp:127.0.0.1:1", "--allow-sysid", "255,300"], capture_output=True, text=True,
                       timeout=60)
    assert r.returncode == 2 and r.stderr.strip().splitlines() == [
        "coax-autopilot: error: --allow-sysid '255,300': give system ids 1..255, comma-separated (e.g. 255,245)"]


def test_coax_sim_run_refuses_a_bad_sysid_list_before_starting_anything(tmp_path, capsys):
    from coax_sim.cli import main
    assert main(["run", "--instance", str(INSTANCE), "--log-dir", str(tmp_path / "run"), "--allow-sysid", "42,x"]) == 2
    assert capsys.readouterr().err.strip().splitlines() == [
        "coax-sim: error: --allow-sysid '42,x': give system ids 1..255, comma-separated (e.g. 255,245)"]
    assert not (tmp_path / "run").exists()


class UdpLoop(LinkLoop):
    """LinkLoop whose GCS link is a real UdpEndpoint: clients speak to it over loopback."""

    def __init__(self, policy: SysidPolicy | None = None):
        super().__init__()
        admit = None if policy is None else partial(policy.admits, GCS)
        self.ep = UdpEndpoint(1, 1, VEHICLE, DEFAULT_REMOTE, admit=admit)

    def _collect(self) -> None:
        for m in self.ep.receive():
            self.module.handle(GCS, m, self.core.t)
        for link, m in self.module.drain():
            if link == GCS:
                self.ep.send(m)

    def fly(self, seconds: float, *clients: Client) -> None:
        """Run the vehicle, the clients reading every 0.25 s of sim time (their socket buffers
        hold a few hundred datagrams)."""
        for _ in range(round(seconds / 0.25)):
            self.run(0.25)
            for c in clients:
                c.read(0.01)

    def pump(self, *clients: Client) -> None:
        """Hand over what the clients sent and deliver the replies."""
        self._collect()
        for c in clients:
            c.read(0.05)


@pytest.fixture
def udp_loop():
    loops: list[UdpLoop] = []
    yield lambda **k: loops.append(UdpLoop(**k)) or loops[-1]
    for lp in loops:
        lp.ep.close()


def command(client: Client, cmd: int, *p) -> None:
    client.send(client.mav.command_long_encode(1, 1, cmd, 0, *(list(p) + [NAN] * (7 - len(p)))))


def acks(client: Client, cmd: int) -> list[int]:
    return [m.result for m in client.take("COMMAND_ACK") if m.command == cmd]


def test_the_gcs_keeps_its_telemetry_when_a_stranger_speaks_on_the_link(udp_loop, clients):
    """The issue's reproduction: the GCS's stream (here ~130 messages per 2.5 s of sim time at the
    GCS link's default rates) dropped to 0 after a stranger's HEARTBEAT; now both get it."""
    loop = udp_loop()
    gcs, stranger = clients(255), clients(42)
    gcs.heartbeat()
    loop.fly(2.5, gcs)
    before = len(gcs.got)
    assert before > 100
    stranger.heartbeat()
    loop.fly(2.5, gcs, stranger)
    assert len(gcs.got) - before > 0.8 * before and len(stranger.got) > 0.8 * before  # before: 0 to the GCS


def test_with_allow_sysid_a_strangers_param_set_arm_forced_disarm_and_upload_are_ignored(udp_loop, clients):
    said: list[int] = []
    policy = SysidPolicy(parse_sysids("255"), on_first=said.append)
    loop = udp_loop(policy=policy)
    gcs, stranger = clients(255), clients(42)
    gcs.heartbeat()
    loop.run(1.0)
    stranger.heartbeat()
    stranger.send(stranger.mav.param_set_encode(1, 1, b"MIS_TAKEOFF_ALT", 5.0, M.MAV_PARAM_TYPE_REAL32))
    command(stranger, M.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    loop.pump(gcs, stranger)
    assert loop.params["MIS_TAKEOFF_ALT"] == 2.0 and not loop.vehicle.armed
    # the GCS flies; the stranger tries a forced disarm in the air and a mission upload
    command(gcs, M.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    command(gcs, M.MAV_CMD_NAV_TAKEOFF)
    loop.pump(gcs)
    assert acks(gcs, M.MAV_CMD_COMPONENT_ARM_DISARM) == [M.MAV_RESULT_ACCEPTED]
    assert loop.run(20.0, until=lambda lp: lp.vehicle.mode is Mode.HOLD)
    command(stranger, M.MAV_CMD_COMPONENT_ARM_DISARM, 0, FORCE)
    stranger.send(stranger.mav.mission_count_encode(1, 1, 1, M.MAV_MISSION_TYPE_MISSION))
    stranger.send(waypoint(loop, 0, 5, 0, 2.0))  # packed with the stranger's ids
    loop.run(1.0)
    loop.pump(gcs, stranger)
    assert loop.vehicle.armed and loop.vehicle.mode is Mode.HOLD
    assert loop.module.missions.items(M.MAV_MISSION_TYPE_MISSION) == ()
    assert stranger.got == []  # never a peer: not even telemetry
    assert policy.ignored == {(GCS, 42): stranger.sent} and said == [42]
    assert not [m for m in gcs.take("MISSION_ACK")] and len(gcs.take("HEARTBEAT")) > 5


def test_without_a_policy_a_stranger_is_heard(udp_loop, clients):
    """What --allow-sysid is for: by default (any system id) a stranger's PARAM_SET is applied."""
    loop = udp_loop()
    stranger = clients(42)
    loop.run(0.5)
    stranger.send(stranger.mav.param_set_encode(1, 1, b"MIS_TAKEOFF_ALT", 5.0, M.MAV_PARAM_TYPE_REAL32))
    loop.pump(stranger)
    assert loop.params["MIS_TAKEOFF_ALT"] == 5.0 and stranger.take("PARAM_VALUE")


def test_two_uploads_at_once_the_second_gcs_is_refused_and_both_download_the_stored_mission():
    """QGroundControl (255/190) on the GCS link starts an upload; MAVSDK (245/190) on the API link
    uploads meanwhile: MISSION_ACK ERROR to MAVSDK only; QGC's completes; both download it."""
    loop = LinkLoop()
    loop.run(1.0)
    qgc, sdk = wire.new_mavlink(255, M.MAV_COMP_ID_MISSIONPLANNER), loop.gcs  # LinkLoop's GCS has MAVSDK's ids
    mine = [waypoint(loop, i, 2.0 * i, 0, 2.0) for i in range(3)]
    loop.send(qgc.mission_count_encode(1, 1, len(mine), M.MAV_MISSION_TYPE_MISSION), gcs=qgc)
    assert loop.take("MISSION_REQUEST_INT")[-1].seq == 0
    n = len(loop.received)
    loop.send(sdk.mission_count_encode(1, 1, 2, M.MAV_MISSION_TYPE_MISSION), link=API, gcs=sdk)
    [(link, refusal)] = [(lk, m) for _, lk, m in loop.received[n:] if m.get_type() == "MISSION_ACK"]
    assert (link, refusal.type, refusal.target_system) == (API, M.MAV_MISSION_ERROR, 245)
    for item in mine:
        loop.send(item, gcs=qgc)
    assert loop.take("MISSION_ACK")[-1].type == M.MAV_MISSION_ACCEPTED
    downloads = {}
    for link, packer in ((GCS, qgc), (API, sdk)):
        loop.send(packer.mission_request_list_encode(1, 1, M.MAV_MISSION_TYPE_MISSION), link=link, gcs=packer)
        count = loop.take("MISSION_COUNT", link=link)[-1]
        assert count.target_system == packer.srcSystem
        got = []
        for seq in range(count.count):
            loop.send(packer.mission_request_int_encode(1, 1, seq, M.MAV_MISSION_TYPE_MISSION), link=link, gcs=packer)
            item = loop.take("MISSION_ITEM_INT", link=link)[-1]
            got.append((item.seq, item.x, item.y, item.z, item.command))
        downloads[link] = got
    assert downloads[GCS] == downloads[API] == [(m.seq, m.x, m.y, m.z, m.command) for m in mine]
