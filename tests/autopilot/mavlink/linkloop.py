"""In-process vehicle + MAVLink module + a GCS peer: messages cross as packed bytes (the GCS's
pymavlink packs, the vehicle's parser parses and back), the plant is SimulatorCore. The vehicle
flies on the true state (no sensors; its battery samples go to the module as over the simulator
link) or, with ``estimator="ekf"``, on its EKF fed the simulated sensors as quantised for the
wire. Sim time only. An accepted MAV_CMD_INJECT_FAILURE reaches the core as over the simulator
link: applied from the next step. ``heartbeat_hz`` > 0: the GCS sends a HEARTBEAT (MAV_TYPE_GCS)
at that rate of sim time, from the next step (set it to 0 to stop them: a lost data link)."""
from __future__ import annotations

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

from autopilot.app.compose import build_vehicle
from autopilot.mavlink.link import GCS
from autopilot.mavlink.params import ParamStore
from coax_link import wire
from coax_model.airframe import load_airframe
from sitl.core import SimulatorCore

AF = load_airframe()
M = mavlink


class LinkLoop:
    def __init__(self, params_path=None, gcs_ids=(245, 190), estimator="truth", seed=0, heartbeat_hz=0.0):
        self.core = SimulatorCore(AF, seed=seed, sensors=estimator == "ekf")
        self.params = ParamStore(path=params_path)
        self.vehicle, self.module = build_vehicle(AF, self.params, estimator=estimator, home=self.core.home)
        self.gcs = wire.new_mavlink(*gcs_ids)  # the GCS's packer
        self.gcs_parser = wire.new_mavlink(*gcs_ids)
        self.vehicle_parser = wire.new_mavlink(1, 1)
        self.received: list = []  # (t, link, message) as the GCS parsed them
        self.heartbeat_hz = heartbeat_hz
        self._next_heartbeat = 0.0  # sim time of the GCS's next HEARTBEAT, s
        self.last_heartbeat: float | None = None  # ... of its last one

    @property
    def t(self) -> float:
        return self.core.t

    def send(self, msg, link: int = GCS, gcs=None) -> None:
        """A GCS message, packed and parsed, handled at the current sim time."""
        for m in self.vehicle_parser.parse_buffer(msg.pack(gcs or self.gcs)) or []:
            self.module.handle(link, m, self.core.t)
        self._collect()

    def _collect(self) -> None:
        for link, m in self.module.drain():
            for parsed in self.gcs_parser.parse_buffer(m.pack(self.module.mav)) or []:
                self.received.append((self.core.t, link, parsed))

    def step(self) -> None:
        core, t = self.core, self.core.t
        stack = self.vehicle.stack
        if self.heartbeat_hz > 0 and t >= self._next_heartbeat - 1e-9:
            self.send(self.gcs.heartbeat_encode(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, M.MAV_STATE_ACTIVE))
            self.last_heartbeat, self._next_heartbeat = t, t + 1.0 / self.heartbeat_hz
        for s in wire.quantize_samples(core.sensor_step(want_truth=False)[0]):  # as over the link
            self.module.observe(s)
            if stack.estimator is not None:
                stack.handle(s)
        if stack.estimator is None:
            stack.set_truth(core.plant.q.copy(), core.plant.qd.copy())
        cmd = self.vehicle.step(t)
        self.module.update(t, cmd)
        core.apply(cmd, self.vehicle.armed)
        core.advance()
        for failure in self.vehicle.take_injections():  # the relay, without sockets: from the next step
            assert core.inject(*failure) is None
        self._collect()

    def run(self, seconds: float, until=None) -> bool:
        for _ in range(round(seconds / self.core.period)):
            self.step()
            if until is not None and until(self):
                return True
        return until is None

    def take(self, name: str, since: float = -1.0, link: int = GCS) -> list:
        """Messages of a type received on a link after sim time ``since``."""
        return [m for t, l, m in self.received if m.get_type() == name and t > since and l == link]

    def pos(self) -> np.ndarray:
        return self.core.plant.q[:3].copy()
