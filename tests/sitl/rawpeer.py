"""A raw pymavlink peer that plays the autopilot on the simulator link (loopback only, every
wait bounded). Also runnable as a script: ``python tests/sitl/rawpeer.py PORT STEPS`` runs a
lockstep ping-pong and prints steps/s (the round-trip benchmark in docs/protocol.md)."""
from __future__ import annotations

import socket
import time

from coax_link import wire

AUTOPILOT_SYSID = 1


class RawPeer:
    """TCP client (or UDP binder) speaking the autopilot side with plain sockets."""

    def __init__(self, port: int, host: str = "127.0.0.1", udp: bool = False, connect_timeout: float = 5.0):
        self.udp = udp
        self.mav = wire.new_mavlink(AUTOPILOT_SYSID, wire.AUTOPILOT_COMPONENT_ID)
        self.rx = wire.new_mavlink(0, 0)
        self.pending: list = []
        self.sim_addr = None
        if udp:
            self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            self.sock.bind((host, port))
        else:
            deadline = time.monotonic() + connect_timeout
            while True:
                try:
                    self.sock = socket.create_connection((host, port), timeout=0.5)
                    break
                except OSError:
                    if time.monotonic() > deadline:
                        raise
                    time.sleep(0.05)
            self.sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self.sock.settimeout(2.0)

    def close(self) -> None:
        self.sock.close()

    def send(self, msg) -> None:
        data = wire.pack(self.mav, msg)
        if self.udp:
            self.sock.sendto(data, self.sim_addr)
        else:
            self.sock.sendall(data)

    def send_raw(self, data: bytes) -> None:
        if self.udp:
            self.sock.sendto(data, self.sim_addr)
        else:
            self.sock.sendall(data)

    def heartbeat(self) -> None:
        self.send(wire.encode_heartbeat_autopilot())

    def _fill(self, timeout: float) -> bool:
        self.sock.settimeout(timeout)
        try:
            if self.udp:
                data, addr = self.sock.recvfrom(65536)
                self.sim_addr = addr
            else:
                data = self.sock.recv(65536)
        except TimeoutError:
            return False
        if not data:
            raise EOFError("simulator closed the connection")
        self.pending.extend(self.rx.parse_buffer(data) or [])
        return True

    def recv(self, timeout: float = 2.0) -> list:
        """Whatever arrives within timeout (at least one buffer, or [])."""
        deadline = time.monotonic() + timeout
        while not self.pending:
            left = deadline - time.monotonic()
            if left <= 0 or not self._fill(left):
                break
        out, self.pending = self.pending, []
        return out

    def quiet_for(self, seconds: float) -> bool:
        """True if nothing arrives for ``seconds``."""
        return not self.pending and not self._fill(seconds)

    def step(self, timeout: float = 2.0) -> list:
        """Messages up to and including the next HIL_SENSOR (raises TimeoutError)."""
        deadline = time.monotonic() + timeout
        out = []
        while True:
            while self.pending:
                m = self.pending.pop(0)
                out.append(m)
                if m.get_msgId() == wire.MSG_HIL_SENSOR:
                    return out
            left = deadline - time.monotonic()
            if left <= 0:
                raise TimeoutError(f"no HIL_SENSOR within {timeout} s (got {[m.get_type() for m in out]})")
            self._fill(left)

    def reply(self, time_usec: int, controls=(0.0, 0.0, 0.0, 0.0), armed: bool = False) -> None:
        c = list(controls) + [0.0] * (wire.N_CONTROLS - len(controls))
        self.send(wire.mavlink.MAVLink_hil_actuator_controls_message(
            time_usec, c, wire.MODE_CUSTOM | (wire.MODE_ARMED if armed else 0), wire.FLAG_LOCKSTEP))

    def wait_probe(self, timeout: float = 5.0) -> None:
        """UDP: wait for the simulator's probe datagram (learns its address)."""
        deadline = time.monotonic() + timeout
        while self.sim_addr is None:
            if time.monotonic() > deadline:
                raise TimeoutError("no probe from the simulator")
            self._fill(deadline - time.monotonic())
        self.pending.clear()


def ping_pong(port: int, steps: int, controls=(0.55, 0.55, 0.0, 0.0), armed: bool = True,
              truth: bool = True, udp: bool = False) -> tuple[float, float]:
    """Lockstep for ``steps`` steps as fast as possible, parsing every message as an autopilot
    would; (steps per wall second, last sim time). ``truth=False`` turns HIL_STATE_QUATERNION
    off with SET_MESSAGE_INTERVAL -1."""
    peer = RawPeer(port, udp=udp)
    if udp:
        peer.wait_probe()
    peer.heartbeat()
    if not truth:
        peer.send(wire.encode_set_message_interval(wire.MSG_HIL_STATE_QUATERNION, -1))
    t0 = None
    t_us = 0
    for i in range(steps):
        msgs = peer.step()
        t_us = msgs[-1].time_usec
        if i == 0:
            t0 = time.perf_counter()
        peer.reply(t_us, controls, armed)
    rate = (steps - 1) / (time.perf_counter() - t0)
    peer.close()
    return rate, t_us / 1e6


if __name__ == "__main__":
    import argparse
    ap = argparse.ArgumentParser(description="lockstep ping-pong against a running coax-sitl")
    ap.add_argument("port", type=int)
    ap.add_argument("steps", type=int)
    ap.add_argument("--disarmed", action="store_true")
    ap.add_argument("--no-truth", action="store_true")
    ap.add_argument("--udp", action="store_true", help="port is the UDP port to bind (coax-sitl --udp PORT)")
    a = ap.parse_args()
    rate, t = ping_pong(a.port, a.steps, armed=not a.disarmed, truth=not a.no_truth, udp=a.udp)
    print(f"{rate:.0f} steps/s, RTF {rate / 250:.1f} (sim time {t:.2f} s)")
