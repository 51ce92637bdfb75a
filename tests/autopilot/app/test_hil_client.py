"""The autopilot side of the link (autopilot/app/hil_client.py) against a raw simulator peer:
HIL_STATE_QUATERNION request, one reply per step, sensor timeout and reconnection."""
from __future__ import annotations

import socket
import threading
import time

import numpy as np

from autopilot.app.hil_client import HilClient, ScenarioPilot
from autopilot.flight.stack import FlightStack
from autopilot.logger.flight_log import AutopilotLog
from coax_link import wire
from sitl.core import SimulatorCore
from tests.sitl.simhelpers import AF

TIMEOUT_S = 0.3


class RawSim:
    """Plays the simulator: listens, sends real sensor steps, reads the replies."""

    def __init__(self):
        self.srv = socket.create_server(("127.0.0.1", 0))
        self.srv.settimeout(5.0)
        self.port = self.srv.getsockname()[1]
        self.core = SimulatorCore(AF, seed=2)
        self.tx, self.rx = wire.new_mavlink(wire.SIM_SYSTEM_ID, wire.SIM_COMPONENT_ID), wire.new_mavlink(0, 0)
        self.conn: socket.socket | None = None
        self.bundle = b""

    def accept(self) -> list:
        """Accept the autopilot; the messages it sends first."""
        self.conn, _ = self.srv.accept()
        self.conn.settimeout(5.0)
        msgs: list = []
        while len(msgs) < 2:
            msgs += self.rx.parse_buffer(self.conn.recv(65536)) or []
        return msgs

    def step(self, resend: bool = False, truth: bool = False):
        """Send one sensor step (or the last one again), with HIL_STATE_QUATERNION first if
        ``truth``; the HIL_ACTUATOR_CONTROLS answering it."""
        if not resend:
            samples, tr = self.core.sensor_step()
            msgs = ([wire.encode_ground_truth(tr, self.core.home)] if truth else []) + wire.encode_step(samples)
            self.bundle = b"".join(wire.pack(self.tx, m) for m in msgs)
            self.core.apply(np.zeros(4), False)
            self.core.advance()
        self.conn.sendall(self.bundle)
        while True:
            for m in self.rx.parse_buffer(self.conn.recv(65536)) or []:
                if m.get_msgId() == wire.MSG_HIL_ACTUATOR_CONTROLS:
                    return m

    def close(self) -> None:
        if self.conn is not None:
            self.conn.close()
        self.srv.close()


def test_sensor_timeout_is_reported_commands_stop_and_the_client_reconnects():
    sim = RawSim()
    said: list[str] = []
    log = AutopilotLog()
    client = HilClient(ScenarioPilot(lambda: (FlightStack(AF, estimator="ekf"), None)), host="127.0.0.1",
                       port=sim.port, log=log, say=lambda text, file=None: said.append(text),
                       sensor_timeout_s=TIMEOUT_S)
    th = threading.Thread(target=client.run, kwargs={"connect_deadline_s": 5.0, "until_done": False}, daemon=True)
    th.start()
    try:
        first = sim.accept()
        assert [m.get_msgId() for m in first] == [wire.MSG_HEARTBEAT, wire.MSG_COMMAND_LONG]
        assert first[1].command == wire.CMD_SET_MESSAGE_INTERVAL
        assert (first[1].param1, first[1].param2) == (wire.MSG_HIL_STATE_QUATERNION, -1)  # EKF: no truth
        stamps = [sim.step().time_usec for _ in range(3)]
        assert stamps == [0, 4000, 8000]
        # the simulator goes quiet: reported with the sim time, nothing more is sent, the link is dropped
        t0 = time.monotonic()
        assert sim.conn.recv(65536) == b""  # closed by the client, without a command before
        assert TIMEOUT_S * 0.9 <= time.monotonic() - t0 <= TIMEOUT_S + 1.0
        assert any("sensor timeout at t = 0.008 s" in s for s in said), said
        # it comes back: the client reconnects, answers the held step again and flies on
        again = sim.accept()
        assert again[0].get_msgId() == wire.MSG_HEARTBEAT
        assert sim.step(resend=True).time_usec == 8000
        assert sim.step().time_usec == 12000
        assert any("simulator back at t = 0.008 s" in s for s in said), said
    finally:
        client.stop()
        sim.close()
        th.join(5.0)
    assert not th.is_alive()
    assert client.steps == 4  # the resent step was answered, not handled twice
    np.testing.assert_array_equal(log.arrays()["t"], [0.0, 0.004, 0.008, 0.012])  # the log is kept


def test_truth_client_flies_on_the_ground_truth_message():
    sim = RawSim()
    x = sim.core.plant.state.copy()
    x[:8] = [0.3, -0.2, 1.5, 0.05, -0.04, 0.7, 0.02, -0.01]
    x[8:11] = [0.1, 0.2, -0.3]
    sim.core.plant.set_state(x)
    client = HilClient(ScenarioPilot(lambda: (FlightStack(AF, estimator="truth"), None)), host="127.0.0.1",
                       port=sim.port, say=lambda *a, **k: None)
    th = threading.Thread(target=client.run, kwargs={"connect_deadline_s": 5.0, "until_done": False}, daemon=True)
    th.start()
    try:
        msgs = sim.accept()
        assert (msgs[1].param1, msgs[1].param2) == (wire.MSG_HIL_STATE_QUATERNION, 4000)  # every sensor period
        q_true, qd_true = sim.core.plant.q.copy(), sim.core.plant.qd.copy()
        assert sim.step(truth=True).time_usec == 0
        q, qd = client.stack.q, client.stack.qd  # set before the reply was sent
    finally:
        client.stop()
        sim.close()
        th.join(5.0)
    np.testing.assert_allclose(q[:3], q_true[:3], atol=0.01)  # lat/lon 1e-7 deg, alt 1 mm
    np.testing.assert_allclose(qd[:3], qd_true[:3], atol=0.006)  # cm/s
    np.testing.assert_allclose(q[3:6], q_true[3:6], atol=1e-6)  # float32 quaternion
    np.testing.assert_allclose(q[6:], q_true[6:], atol=0.01)  # hinge encoders (noise, steps)
