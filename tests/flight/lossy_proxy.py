"""A seeded lossy UDP proxy between MAVLink clients and the vehicle's API link, for tests.

Port layout (instance i; autopilot/mavlink/udp.py): the vehicle's API link is bound to 14580+i
and sends to its default remote 14540+i and to every address that spoke to it. The proxy
therefore binds its *vehicle side* to 14540+i and forwards the clients' datagrams to 14580+i from
there, so the default remote and the only peer are the proxy and nothing bypasses it; its
*client side* is ``CLIENT_BASE_PORT + i`` (24540+i):

- a ``udpout:127.0.0.1:24540+i`` client (pymavlink, MAVProxy) speaks first; the proxy learns its
  address from its first datagram and sends the vehicle's datagrams there;
- MAVSDK listens (``udpin://0.0.0.0:P``) and never speaks first: give the proxy ``client=(host, P)``
  and it sends the vehicle's datagrams there from 24540+i, where MAVSDK then answers.

Each datagram, per direction, is lost with probability ``loss``; else duplicated with
``duplicate`` (both copies go out) and held back with ``reorder`` for a uniform 0..``hold_s``
wall seconds (so later datagrams overtake it). Every decision comes from a numpy Generator
seeded with (seed, direction), four draws per datagram. ``stats`` counts what was done.
The proxy runs in a daemon thread: ``with LossyProxy(...) as proxy:``.
"""
from __future__ import annotations

import heapq
import itertools
import selectors
import socket
import threading
import time
from dataclasses import dataclass, field

import numpy as np

from autopilot.mavlink.messages import API_BASE_PORT, API_LOCAL_BASE_PORT

CLIENT_BASE_PORT = 24540  # the proxy's client side: + instance
UP, DOWN = "up", "down"  # client -> vehicle, vehicle -> client
Address = tuple[str, int]


@dataclass(frozen=True)
class Impairment:
    """What the proxy does to each datagram (probabilities 0..1; hold in wall s)."""
    loss: float = 0.2
    duplicate: float = 0.05
    reorder: float = 0.05
    hold_s: float = 0.05


@dataclass
class Counts:
    received: int = 0
    lost: int = 0
    duplicated: int = 0
    reordered: int = 0
    sent: int = 0

    def dropped_about(self, loss: float) -> bool:
        """The link was as lossy as set: at least half the expected share of datagrams lost
        (a loose binomial bound: a short flight sends few datagrams up)."""
        return self.received > 0 and self.lost >= 0.5 * loss * self.received


@dataclass(order=True)
class _Held:
    release: float
    order: int
    data: bytes = field(compare=False)
    direction: str = field(compare=False)


class LossyProxy:
    """The proxy of the vehicle on ``instance``'s API link (see the module docstring)."""

    def __init__(self, instance: int, impairment: Impairment = Impairment(), seed: int = 0,
                 client: Address | None = None, host: str = "127.0.0.1"):
        self.impairment = impairment
        self.vehicle: Address = (host, API_LOCAL_BASE_PORT + instance)
        self.client = client
        self._rng = {d: np.random.default_rng([seed, k]) for k, d in enumerate((UP, DOWN))}
        self.stats = {UP: Counts(), DOWN: Counts()}
        # by the direction of what each side receives: the vehicle side gets DOWN, the client side UP
        self._socks: dict[str, socket.socket] = {}
        try:
            for d, port in ((DOWN, API_BASE_PORT + instance), (UP, CLIENT_BASE_PORT + instance)):
                s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
                self._socks[d] = s
                s.bind((host, port))
                s.setblocking(False)
        except OSError:
            self.close()
            raise
        self.client_port = CLIENT_BASE_PORT + instance
        self._held: list[_Held] = []
        self._order = itertools.count()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name=f"lossy-proxy-{instance}", daemon=True)

    def __enter__(self) -> LossyProxy:
        self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self._stop.set()
        self._thread.join(5.0)
        self.close()

    def close(self) -> None:
        for s in self._socks.values():
            s.close()

    # --- the loop
    def _run(self) -> None:
        sel = selectors.DefaultSelector()
        for d, s in self._socks.items():
            sel.register(s, selectors.EVENT_READ, d)
        while not self._stop.is_set():
            now = time.monotonic()
            while self._held and self._held[0].release <= now:
                h = heapq.heappop(self._held)
                self._send(h.direction, h.data)
            wait = min(0.05, self._held[0].release - now) if self._held else 0.05
            for key, _ in sel.select(max(wait, 0.0)):
                self._drain(key.fileobj, key.data)
        sel.close()

    def _drain(self, sock: socket.socket, direction: str) -> None:
        while True:
            try:
                data, addr = sock.recvfrom(65536)
            except (BlockingIOError, InterruptedError):
                return
            except ConnectionError:  # ICMP unreachable from an earlier send
                continue
            if direction == UP:
                self.client = self.client or addr
            self._impair(direction, data)

    def _impair(self, direction: str, data: bytes) -> None:
        imp, c = self.impairment, self.stats[direction]
        lost, dup, reorder, hold = self._rng[direction].random(4)
        c.received += 1
        if lost < imp.loss:
            c.lost += 1
            return
        copies = 2 if dup < imp.duplicate else 1
        c.duplicated += copies - 1
        if reorder < imp.reorder:
            c.reordered += 1
            for _ in range(copies):
                heapq.heappush(self._held, _Held(time.monotonic() + hold * imp.hold_s, next(self._order), data,
                                                 direction))
            return
        for _ in range(copies):
            self._send(direction, data)

    def _send(self, direction: str, data: bytes) -> None:
        """UP leaves from the vehicle side (the vehicle answers there), DOWN from the client side."""
        dest = self.vehicle if direction == UP else self.client
        if dest is None:  # no client heard yet
            return
        out = self._socks[DOWN] if direction == UP else self._socks[UP]
        try:
            out.sendto(data, dest)
            self.stats[direction].sent += 1
        except OSError:
            pass
