"""The test harness's lossy proxy (tests/flight/lossy_proxy.py) between two plain UDP sockets
standing for the vehicle's API link and a udpout client: where it forwards, and that its
seeded decisions give the rates asked for, the same for the same seed."""
import socket

import pytest

from autopilot.mavlink.messages import API_BASE_PORT, API_LOCAL_BASE_PORT
from tests.flight.lossy_proxy import DOWN, UP, Impairment, LossyProxy

INSTANCE = 48  # no other test's
N = 2000


def udp(port: int = 0) -> socket.socket:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", port))
    s.settimeout(0.2)
    return s


def received(sock: socket.socket, wait_s: float) -> list[bytes]:
    """Every datagram until none came for wait_s."""
    out = []
    sock.settimeout(wait_s)
    try:
        while True:
            out.append(sock.recv(100))
    except TimeoutError:
        return out


def run(impairment: Impairment, seed: int):
    """N datagrams each way (the client's first); what each end got and the proxy's counts."""
    with udp(API_LOCAL_BASE_PORT + INSTANCE) as vehicle, udp() as client, \
            LossyProxy(INSTANCE, impairment, seed=seed) as proxy:
        first = None
        while first is None:  # the proxy learns the client from its first datagram (which may be lost)
            client.sendto(b"hello", ("127.0.0.1", proxy.client_port))
            try:
                first = vehicle.recvfrom(100)
            except TimeoutError:
                pass
        assert first[1] == ("127.0.0.1", API_BASE_PORT + INSTANCE)  # it comes from where the vehicle sends
        at_vehicle, at_client = [first[0]], []
        for k in range(N):
            vehicle.sendto(b"v%d" % k, ("127.0.0.1", API_BASE_PORT + INSTANCE))
            client.sendto(b"c%d" % k, ("127.0.0.1", proxy.client_port))
            if k % 20 == 19:  # read as we go: a socket buffer holds a few hundred small datagrams
                at_vehicle += received(vehicle, 0.005)
                at_client += received(client, 0.005)
        at_vehicle += received(vehicle, impairment.hold_s + 0.1)
        at_client += received(client, 0.01)
        return at_vehicle, at_client, proxy.stats


def test_a_clean_proxy_forwards_everything_in_order_both_ways():
    at_vehicle, at_client, stats = run(Impairment(0.0, 0.0, 0.0), seed=0)
    assert at_vehicle == [b"hello"] + [b"c%d" % k for k in range(N)] and at_client == [b"v%d" % k for k in range(N)]
    assert stats[UP].sent == N + 1 and stats[DOWN].lost == 0


def test_loss_duplication_and_reordering_come_at_their_rates_from_the_seed():
    imp = Impairment(loss=0.2, duplicate=0.05, reorder=0.05, hold_s=0.05)
    at_vehicle, at_client, stats = run(imp, seed=7)
    for got, c in ((at_vehicle, stats[UP]), (at_client, stats[DOWN])):
        assert c.lost / c.received == pytest.approx(0.2, abs=0.03)
        assert c.duplicated / c.received == pytest.approx(0.05 * 0.8, abs=0.015)
        assert c.reordered / c.received == pytest.approx(0.05 * 0.8, abs=0.015)
        assert len(got) == c.sent == c.received - c.lost + c.duplicated
        order = [int(d[1:]) for d in got if d != b"hello"]
        assert order != sorted(order)  # held ones were overtaken
    again = run(imp, seed=7)[2]
    assert {d: vars(c) for d, c in again.items()} == {d: vars(c) for d, c in stats.items()}
