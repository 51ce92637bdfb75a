"""UDP sockets of the GCS and API links (PX4 SITL's ports), around ``MavlinkModule``.

Each endpoint is bound to (host, local_port) and sends to the remote address, which follows
whoever spoke last on it (so QGroundControl on 14550, MAVSDK ``udpin://0.0.0.0:14540`` and a
pymavlink ``udpout:`` client are all answered from the socket they spoke to). Reads are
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
from coax_link import wire


class UdpEndpoint:
    def __init__(self, sysid: int, compid: int, bind: tuple[str, int], remote: tuple[str, int],
                 tap: Callable[[bytes], None] | None = None):
        self.mav = wire.new_mavlink(sysid, compid)
        self.mav.robust_parsing = True
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            self.sock.bind(bind)
        except OSError as e:
            self.sock.close()
            raise OSError(e.errno, f"udp {bind[0]}:{bind[1]}: {e.strerror}") from None
        self.sock.setblocking(False)
        self.remote = remote
        self.tap = tap  # sees every datagram sent and received (the .tlog recorder)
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
            if good:
                self.remote = addr
            out.extend(good)

    def send(self, msg: mavlink.MAVLink_message) -> None:
        data = msg.pack(self.mav)
        if self.tap is not None:
            self.tap(data)
        try:
            self.sock.sendto(data, self.remote)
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
               tap: Callable[[int, bytes], None] | None = None) -> dict[int, UdpEndpoint]:
    """PX4 SITL's GCS link (18570+i -> 14550) and API link (14580+i -> 14540+i) on host; an
    OSError naming the address if a port is taken (none is left open then)."""
    ends = {GCS: ((host, GCS_LOCAL_BASE_PORT + instance), ("127.0.0.1", GCS_BASE_PORT)),
            API: ((host, API_LOCAL_BASE_PORT + instance), ("127.0.0.1", API_BASE_PORT + instance))}
    out: dict[int, UdpEndpoint] = {}
    try:
        for link, (bind, remote) in ends.items():
            out[link] = UdpEndpoint(sysid, compid, bind, remote, None if tap is None else partial(tap, link))
    except OSError:
        for ep in out.values():
            ep.close()
        raise
    return out
