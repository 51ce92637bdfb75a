"""A restarted simulator is a new flight (issue 12, reproduction 2 in process): the MAVLink
vehicle flying on a raw simulator over TCP is armed and climbing when its simulator is replaced
by a new one starting at t = 0. The autopilot answers the new simulator's first step disarmed
with zero controls, builds its flight afresh (parameters and the stored mission kept), tells the
console, the GCS and the ULog; it never replays the old armed command. A STATUSTEXT from the
simulator reaches the GCS and the ULog."""
from __future__ import annotations

import socket
import threading

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mavlink
from pyulog import ULog

from autopilot.app.compose import MavlinkPilot, Vehicle
from autopilot.app.hil_client import RESTARTED, HilClient
from autopilot.logger.flight_log import AutopilotLog
from autopilot.logger.flight_ulog import FlightUlog
from autopilot.mavlink.link import API, GCS
from autopilot.mavlink.params import ParamStore
from autopilot.navigator.mission_item import MISSION
from coax_link import wire
from coax_model.frames import ned_to_geodetic
from sitl.core import SimulatorCore
from tests.sitl.simhelpers import AF

M = mavlink
CRASH = "crash at t = 1.000 s, impact 6.1 m/s (rotor)"  # what the simulator says (sitl/hil_server.py)


class FlyingSim:
    """Plays the simulator on TCP and applies the autopilot's replies (the vehicle flies);
    ``restart`` replaces it with a new simulator (a new core from t = 0) on the same port."""

    def __init__(self):
        self.srv = socket.create_server(("127.0.0.1", 0))
        self.srv.settimeout(10.0)
        self.port = self.srv.getsockname()[1]
        self.scaling = wire.ActuatorScaling.from_airframe(AF)
        self.core = SimulatorCore(AF, seed=2)
        self.tx, self.rx = wire.new_mavlink(wire.SIM_SYSTEM_ID, wire.SIM_COMPONENT_ID), wire.new_mavlink(0, 0)
        self.conn: socket.socket | None = None

    def accept(self) -> None:
        self.conn, _ = self.srv.accept()
        self.conn.settimeout(10.0)
        got: list = []
        while not any(m.get_msgId() == wire.MSG_HEARTBEAT for m in got):
            got += self.rx.parse_buffer(self.conn.recv(65536)) or []

    def step(self, extra: tuple = ()) -> wire.ActuatorCommand:
        """One step (ground truth first, ``extra`` messages before the sensors); the reply, applied."""
        samples, truth = self.core.sensor_step()
        msgs = [*extra, wire.encode_ground_truth(truth, self.core.home), *wire.encode_step(samples)]
        self.conn.sendall(b"".join(wire.pack(self.tx, m) for m in msgs))
        while True:
            for m in self.rx.parse_buffer(self.conn.recv(65536)) or []:
                if m.get_msgId() == wire.MSG_HIL_ACTUATOR_CONTROLS:
                    reply = wire.decode_actuator_controls(m, self.scaling)
                    self.core.apply(reply.cmd, reply.armed)
                    self.core.advance()
                    return reply

    def run(self, seconds: float) -> list[wire.ActuatorCommand]:
        return [self.step() for _ in range(round(seconds / self.core.period))]

    def restart(self, reconnect: bool = True) -> None:
        """A new simulator from t = 0 (on a new connection, or on this one)."""
        if reconnect:
            self.conn.close()
        self.core = SimulatorCore(AF, seed=3)
        if reconnect:
            self.accept()

    def close(self) -> None:
        if self.conn is not None:
            self.conn.close()
        self.srv.close()


class GcsLink:
    """A ground station on one link, in process: what it sends is packed and parsed as over UDP."""

    def __init__(self):
        self.gcs, self.parser = wire.new_mavlink(245, 190), wire.new_mavlink(1, 1)
        self.inbox: list = []
        self.sent: list = []

    def send(self, msg) -> None:  # the vehicle's side (UdpEndpoint.send)
        self.sent.append(msg)

    def receive(self) -> list:  # the vehicle's side (UdpEndpoint.receive)
        out, self.inbox = self.inbox, []
        return out

    def say(self, msg) -> None:  # the GCS's side
        self.inbox += self.parser.parse_buffer(msg.pack(self.gcs)) or []

    def texts(self) -> list[tuple[int, str]]:
        return [(m.severity, m.text) for m in self.sent if m.get_type() == "STATUSTEXT"]


class Flight:
    """The vehicle (on the true state) flying on a FlyingSim through a HilClient in a thread,
    with a GCS on each link and its ULog."""

    def __init__(self, log_path):
        self.sim = FlyingSim()
        self.vehicle = Vehicle(AF, ParamStore(path=None), estimator="truth", home=self.sim.core.home)
        links = {GCS: GcsLink(), API: GcsLink()}
        self.gcs = links[GCS]
        self.log_path = log_path
        self.ulog = FlightUlog(log_path, dict(self.vehicle.params), {}, airframe=AF)
        self.said: list[str] = []
        self.client = HilClient(MavlinkPilot(self.vehicle, links), host="127.0.0.1", port=self.sim.port,
                                home=self.sim.core.home, log=AutopilotLog(ulog=self.ulog),
                                say=lambda text, file=None: self.said.append(text))
        self.thread = threading.Thread(target=self.client.run, kwargs={"connect_deadline_s": 10.0,
                                                                        "until_done": False}, daemon=True)
        self.thread.start()
        self.sim.accept()

    def finish(self) -> ULog:
        """Stop the client and the simulator; the ULog as written."""
        self.client.stop()
        self.sim.close()
        self.thread.join(10.0)
        assert not self.thread.is_alive()
        self.ulog.close()
        return ULog(str(self.log_path))


@pytest.fixture
def flight(tmp_path):
    f = Flight(tmp_path / "autopilot.ulg")
    yield f
    f.finish()


def mission(gcs: GcsLink, sim: FlyingSim) -> list:
    lat, lon, _ = ned_to_geodetic(np.array([3.0, 0.0, 0.0]), sim.core.home)
    return [gcs.gcs.mission_item_int_encode(1, 1, seq, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, M.MAV_CMD_NAV_WAYPOINT,
                                            0, 1, 0, 0.3, 0, float("nan"), round(lat * 1e7), round(lon * 1e7),
                                            2.0 + seq, M.MAV_MISSION_TYPE_MISSION) for seq in range(2)]


def upload(gcs: GcsLink, sim: FlyingSim, items: list) -> int:
    """The mission protocol as a GCS runs it, one message per step; the MISSION_ACK type."""
    gcs.say(gcs.gcs.mission_count_encode(1, 1, len(items), M.MAV_MISSION_TYPE_MISSION))
    for _ in range(50):
        sim.step()
        for m in list(gcs.sent):
            if m.get_type() == "MISSION_REQUEST_INT":
                gcs.sent.remove(m)
                gcs.say(items[m.seq])
            elif m.get_type() == "MISSION_ACK":
                return m.type
    raise AssertionError("no MISSION_ACK")


def take_off(gcs: GcsLink, sim: FlyingSim) -> None:
    nan = float("nan")
    gcs.say(gcs.gcs.command_long_encode(1, 1, M.MAV_CMD_NAV_TAKEOFF, 0, nan, 0, 0, nan, nan, nan, nan))
    gcs.say(gcs.gcs.command_long_encode(1, 1, M.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0))


def test_a_restarted_simulator_gets_a_disarmed_new_flight(flight):
    sim, vehicle, gcs, client = flight.sim, flight.vehicle, flight.gcs, flight.client
    sim.run(0.2)
    assert upload(gcs, sim, mission(gcs, sim)) == M.MAV_MISSION_ACCEPTED
    stored = vehicle.module.missions.items(MISSION)
    assert vehicle.params.set("MIS_TAKEOFF_ALT", 3.0) is None
    take_off(gcs, sim)
    climb = sim.run(2.0)
    old_stack, old_commander = client.stack, vehicle.commander
    assert climb[-1].armed and climb[-1].cmd[2] > 40.0 and sim.core.plant.q[2] > AF.rest_height + 0.3

    sim.restart()  # the old simulator is gone (SIGTERM); a new one listens on the port from t = 0
    first = sim.step()
    assert first.time_usec == 0 and not first.armed
    np.testing.assert_array_equal(first.cmd, np.zeros(4))  # the disarmed zeros, not the old hover command
    assert client.stack is not old_stack and vehicle.commander is not old_commander
    assert not vehicle.commander.armed and vehicle.commander.navigator.items == list(stored)  # mission kept
    assert vehicle.commander.navigator.config.takeoff_alt_m == 3.0  # parameters kept
    assert (M.MAV_SEVERITY_WARNING, RESTARTED) in gcs.texts()
    assert any("simulator restarted" in s and "new flight" in s for s in flight.said), flight.said
    rest = sim.run(2.0)
    assert not any(r.armed for r in rest) and all(np.all(r.cmd == 0) for r in rest)
    assert abs(sim.core.plant.q[2] - AF.rest_height) < 0.01 and np.all(sim.core.plant.rotor_speeds < 1.0)
    heartbeats = [m for m in gcs.sent if m.get_type() == "HEARTBEAT"]
    assert not heartbeats[-1].base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED
    assert vehicle.params.set("MIS_TAKEOFF_ALT", 2.5) is None  # reaches the new flight, not the old one
    assert vehicle.commander.navigator.config.takeoff_alt_m == 2.5
    assert old_commander.navigator.config.takeoff_alt_m == 3.0
    assert RESTARTED in [m.message for m in flight.finish().logged_messages]


def test_time_going_back_on_the_same_connection_is_a_new_flight(flight):
    sim, vehicle, gcs = flight.sim, flight.vehicle, flight.gcs
    sim.run(0.2)
    take_off(gcs, sim)
    assert sim.run(1.0)[-1].armed
    sim.restart(reconnect=False)
    first = sim.step()
    assert first.time_usec == 0 and not first.armed and not vehicle.commander.armed
    assert (M.MAV_SEVERITY_WARNING, RESTARTED) in gcs.texts()


def test_the_simulators_statustext_reaches_the_gcs_and_the_ulog(flight):
    sim, gcs = flight.sim, flight.gcs
    sim.run(0.1)
    sim.step(extra=(wire.encode_statustext(M.MAV_SEVERITY_CRITICAL, CRASH),))
    sim.step()
    assert (M.MAV_SEVERITY_CRITICAL, f"SIM: {CRASH}") in gcs.texts()
    assert any(CRASH in s for s in flight.said), flight.said
    (logged,) = [m for m in flight.finish().logged_messages if CRASH in m.message]
    assert logged.log_level_str() == "CRITICAL" and logged.timestamp == pytest.approx(0.1e6, abs=5000)
