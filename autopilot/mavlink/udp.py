"""UDP sockets of the GCS and API links (PX4 SITL's ports), around ``MavlinkModule``.

Each endpoint is bound to (host, local_port) and sends every message to its default remote
(PX4 SITL's 14550 / 14540+i, where QGroundControl and MAVSDK ``udpin://0.0.0.0:14540`` listen)
and to every peer: an address that sent a valid MAVLink message on it (a pymavlink or MAVProxy
``udpout:`` client is answered at the port it spoke from). A newcomer never takes the stream
away from a client that spoke before; the peers are bounded (MAX_PEERS: a new one drops the one
silent longest) and do not expire by time (a script may wait silently for minutes). A
``admit(sysid)`` policy (``sysid_policy.SysidPolicy``, ``--allow-sysid``) drops the messages of
other system ids before they are parsed into the vehicle: their sender is no peer. Reads are
non-blocking and whole-datagram; malformed bytes are dropped by pymavlink's robust parser.

The ports are bound exclusively (no SO_REUSEADDR, with which a second vehicle would share them
and the two would answer as one): a port in use is an OSError naming the address.
"""
from __future__ import annotations

import socket
from collections.abc import Callable
from functools import partial

from pymavlink.dialects.v20 import common as mavlink

from autopilot.mavlink.link import API, GCS
from autopilot.mavlink.messages import API_BASE_PORT, API_LOCAL_BASE_PORT, GCS_BASE_PORT, GCS_LOCAL_BASE_PORT
from autopilot.mavlink.signing import LinkSigning
from autopilot.mavlink.sysid_policy import SysidPolicy
from coax_link import wire

MAX_PEERS = 8  # client addresses a link sends to besides its default remote
Address = tuple[str, int]


class UdpEndpoint:
    def __init__(self, sysid: int, compid: int, bind: Address, remote: Address,
                 tap: Callable[[bytes], None] | None = None, admit: Callable[[int], bool] | None = None):
        self.mav = wire.new_mavlink(sysid, compid)
        self.mav.robust_parsing = True
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            self.sock.bind(bind)
        except OSError as e:
            self.sock.close()
            raise OSError(e.errno, f"udp {bind[0]}:{bind[1]}: {e.strerror}") from None
        self.sock.setblocking(False)
        self.remote = remote  # the default remote: always sent to
        self.peers: dict[Address, None] = {}  # who spoke, the one silent longest first
        self.remotes = [remote]  # where each message goes: the default remote and every peer
        self.admit = admit  # a system id's messages are heard (None: any)
        self.tap = tap  # sees every datagram sent and received (the .tlog recorder)
        self.signing: LinkSigning | None = None  # the vehicle's (autopilot.app.compose): checks heard, signs sent
        self.bad = 0  # malformed frames dropped

    def receive(self) -> list[mavlink.MAVLink_message]:
        """Every message waiting on the socket (BAD_DATA counted and dropped)."""
        out: list[mavlink.MAVLink_message] = []
        while True:
            try:
                data, addr = self.sock.recvfrom(65536)
            except (BlockingIOError, InterruptedError):
                return out
            except ConnectionError:  # ICMP port unreachable from an earlier send: nobody listening yet
                continue
            if self.tap is not None:
                self.tap(data)
            try:
                msgs = self.mav.parse_buffer(data) or []
            except Exception:  # noqa: BLE001 - hostile input must never stop the vehicle
                self.bad += 1
                self.mav = _fresh_parser(self.mav)
                continue
            good = [m for m in msgs if m.get_type() != "BAD_DATA"]
            self.bad += len(msgs) - len(good)
            if self.admit is not None:
                good = [m for m in good if self.admit(m.get_srcSystem())]
            if self.signing is not None:  # signing on: unsigned or badly signed frames dropped
                good = self.signing.admit(good)
            if any(self.signing is None or self.signing.trusted(m) for m in good):  # an unsigned HEARTBEAT: no peer
                self._heard(addr)
            out.extend(good)

    def _heard(self, addr: Address) -> None:
        """addr spoke: a peer, now the most recently heard (the one silent longest dropped past MAX_PEERS)."""
        self.peers.pop(addr, None)
        self.peers[addr] = None
        if len(self.peers) > MAX_PEERS:
            del self.peers[next(iter(self.peers))]
        self.remotes = list(dict.fromkeys([self.remote, *self.peers]))

    def send(self, msg: mavlink.MAVLink_message) -> None:
        data = msg.pack(self.mav) if self.signing is None else self.signing.pack(msg, self.mav)
        if self.tap is not None:
            self.tap(data)
        for addr in self.remotes:
            try:
                self.sock.sendto(data, addr)
            except OSError:  # nobody listening (yet): UDP telemetry is best effort
                pass

    def close(self) -> None:
        self.sock.close()


def _fresh_parser(old: mavlink.MAVLink) -> mavlink.MAVLink:
    """A new parser with the same identity and sequence after a parse error."""
    mav = wire.new_mavlink(old.srcSystem, old.srcComponent)
    mav.robust_parsing = True
    mav.seq = old.seq
    return mav


def open_links(instance: int, sysid: int, compid: int, host: str = "127.0.0.1",
               tap: Callable[[int, bytes], None] | None = None,
               policy: SysidPolicy | None = None) -> dict[int, UdpEndpoint]:
    """PX4 SITL's GCS link (18570+i -> 14550) and API link (14580+i -> 14540+i) on host, hearing
    the system ids policy admits (None: any); an OSError naming the address if a port is taken
    (none is left open then)."""
    ends = {GCS: ((host, GCS_LOCAL_BASE_PORT + instance), ("127.0.0.1", GCS_BASE_PORT)),
            API: ((host, API_LOCAL_BASE_PORT + instance), ("127.0.0.1", API_BASE_PORT + instance))}
    out: dict[int, UdpEndpoint] = {}
    try:
        for link, (bind, remote) in ends.items():
            out[link] = UdpEndpoint(sysid, compid, bind, remote, None if tap is None else partial(tap, link),
                                    None if policy is None else partial(policy.admits, link))
    except OSError:
        for ep in out.values():
            ep.close()
        raise
    return out
