"""The autopilot's simulator link: a thin adapter between PX4's simulator protocol (TCP client
of the simulator's port 4560 + i) and the flight-stack core.

Per step: the simulator's messages up to HIL_SENSOR id 0 are decoded (``wire.StepAssembler``)
into samples, the flight stack handles them, the pilot (scenario driver or MAVLink vehicle,
which reads the BatterySample) runs its events, the stack computes the command, and exactly
one HIL_ACTUATOR_CONTROLS (lockstep flag, PX4 mode bits) answers the HIL_SENSOR, stamped with
its time_usec. The clock is the HIL_SENSOR time.

On connecting it sends a HEARTBEAT and SET_MESSAGE_INTERVAL for HIL_STATE_QUATERNION: off (-1)
when the stack flies on its EKF, every sensor period when it flies on the true state
(``FlightStack(estimator="truth")``): then each HIL_STATE_QUATERNION, with the hinge encoders
(DEBUG_VECT SERVO_ENC), is the state it flies on (``state_estimate.TruthStateSource``).

Simulator gone (no data for ``sensor_timeout_s`` wall seconds, or the link closed): it says so
("sensor timeout at t = ..."), sends nothing more, keeps its log, and reconnects; the same
flight continues when the simulator comes back (its first step is the one it held, or a later
one). The ground station is told too ("Simulator link lost: no sensor data", CRITICAL, then
"Simulator link regained" at the first step back), and while the simulator is away, sim time
stands still: about once a wall second the pilot serves its ground links at the last sim time
(``Pilot.idle``: the MAVLink vehicle answers, and sends HEARTBEAT and SYS_STATUS with every
sensor unhealthy). A step earlier than the last one handled (a simulator restarted from t = 0, on a new
connection or the same one) is a new flight: the pilot builds its flight afresh (disarmed,
estimator and flight stack reset), so the first reply to the new simulator is the disarmed
zeros; the console, the ULog and the GCS are told ("simulator restarted: new flight").

A failure injection the pilot accepted (MAV_CMD_INJECT_FAILURE, ``Pilot.take_injections``) is
relayed to the simulator as the same COMMAND_LONG 420, just before the step's reply, and logged.

A STATUSTEXT from the simulator (a crash, a physics fault) goes to the console and to the GCS
as "SIM: <text>". Everything the pilot tells the ground station (``Pilot.take_texts``: every
STATUSTEXT the MAVLink vehicle sends, a scenario's notes) goes into the ULog as a logged message
at its sim time, and the pilot's failsafe flags into its ``failsafe_flags`` topic.
"""
from __future__ import annotations

import gc
import queue
import socket
import sys
import time
from collections.abc import Callable, Sequence
from typing import Protocol

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

from autopilot.commander.failsafe import FailsafeFlags
from autopilot.commander.modes import Mode
from autopilot.flight.stack import FlightStack
from autopilot.flight.state_estimate import TruthStateSource
from autopilot.logger.flight_log import AutopilotLog
from coax_link import failures, wire
from coax_model.frames import Home
from coax_model.samples import ServoSample
from coax_sim.scenarios import ScenarioDriver

M = mavlink
PROGRESS_S = 10.0  # sim seconds between progress lines
RESTARTED = "simulator restarted: new flight"  # what the GCS and the ULog are told
SENSOR_TIMEOUT_S = 1.0  # wall time without simulator data after which it counts as gone
IDLE_PERIOD_S = 1.0  # wall time between the pilot's idle calls while the simulator is away
SIM_LOST = "Simulator link lost: no sensor data"  # what the GCS is told
SIM_REGAINED = "Simulator link regained"


class Pilot(Protocol):
    """What flies the stack each step: a scenario script (``ScenarioPilot``), or the MAVLink
    vehicle (``autopilot.app.compose.MavlinkPilot``)."""

    @property
    def stack(self) -> FlightStack:
        """The flight stack it flies (the client feeds it the samples)."""

    def step(self, t: float, samples: list) -> np.ndarray:
        """The command for the period starting at t (s); ``samples`` were handled already."""

    def new_flight(self) -> FlightStack:
        """Start over (a restarted simulator): the flight built afresh, disarmed; its stack."""

    def notify(self, severity: int, text: str) -> None:
        """A message (MAV_SEVERITY_*) for the ground station, if there is one (any thread)."""

    def take_texts(self) -> list[tuple[int, str]]:
        """What went to the ground station since the last call, (MAV_SEVERITY, text) in order:
        every STATUSTEXT the MAVLink vehicle sent, a scenario's notes (for the ULog)."""

    def simulator_link(self, lost: bool) -> None:
        """The simulator link is lost (no HIL_SENSOR for the sensor timeout) or back."""

    def idle(self) -> None:
        """The simulator is away (sim time stands still): serve the ground links now."""

    @property
    def failsafe_flags(self) -> FailsafeFlags | None:
        """What the failsafes see (the MAVLink vehicle's commander); None without failsafes."""

    def take_injections(self) -> list[tuple[int, int, int]]:
        """The failures (FAILURE_UNIT, FAILURE_TYPE, instance) accepted since the last call, for
        the simulator to apply (the client relays each as COMMAND_LONG INJECT_FAILURE; an
        in-process runner may call ``SimulatorCore.inject`` with them)."""

    def take_sim_params(self) -> list[tuple[str, float]]:
        """The simulator's parameters (``autopilot.app.sim_params``: the wind) set since the last
        call, (name, value) in order, for the simulator to apply (relayed as PARAM_SET)."""

    @property
    def done(self) -> bool:
        """The flight is over (the client may stop)."""

    @property
    def mode(self) -> Mode | None:
        """The flight mode, None without one."""


class ScenarioPilot:
    """A scenario script (``ScenarioDriver``, or none: stay on the ground) flying a stack, both
    from ``build`` (called again for a new flight: the scenario starts over)."""

    mode: Mode | None = None  # scenarios fly without PX4 modes
    failsafe_flags: FailsafeFlags | None = None  # ... and without the commander's failsafes

    def __init__(self, build: Callable[[], tuple[FlightStack, ScenarioDriver | None]]):
        self.build = build
        self.stack, self.driver = build()
        self._notes: queue.SimpleQueue[tuple[int, str]] = queue.SimpleQueue()

    def new_flight(self) -> FlightStack:
        self.stack, self.driver = self.build()
        return self.stack

    def notify(self, severity: int, text: str) -> None:
        """No ground station: kept for the log (``take_texts``)."""
        self._notes.put((severity, text))

    def take_texts(self) -> list[tuple[int, str]]:
        out = []
        while not self._notes.empty():
            out.append(self._notes.get())
        return out

    def simulator_link(self, lost: bool) -> None:
        """Nothing to tell: the console has it."""

    def idle(self) -> None:
        """No ground links to serve."""

    def take_injections(self) -> list[tuple[int, int, int]]:
        return []  # scripts schedule their failures on the simulator side (``--fault``)

    def take_sim_params(self) -> list[tuple[str, float]]:
        return []  # a scenario sets its wind on the simulator side (``--wind``)

    def step(self, t: float, samples: list) -> np.ndarray:
        if self.driver is not None:
            self.driver.update(t)
        return self.stack.step(t)

    @property
    def done(self) -> bool:
        return self.driver is not None and self.driver.done and not self.stack.arming.armed


class HilClient:
    """Connects to the simulator, answers every HIL_SENSOR, reconnects when it goes away."""

    def __init__(self, pilot: Pilot, *, host: str, port: int, instance: int = 0, log: AutopilotLog | None = None,
                 say: Callable[..., None] = print, home: Home = Home(), sensor_timeout_s: float = SENSOR_TIMEOUT_S):
        self.pilot = pilot
        self.host, self.port, self.home = host, port, home
        stack = pilot.stack
        self.mav = wire.new_mavlink(1 + instance, wire.AUTOPILOT_COMPONENT_ID, fast=True)
        self.scaling = wire.ActuatorScaling.from_airframe(stack.airframe)
        self.log = log
        self.say = say
        self.sensor_timeout_s = sensor_timeout_s
        self.truth = self._truth_source(stack)
        period_us = round(stack.controller.dt * 1e6)
        self._interval = wire.encode_set_message_interval(wire.MSG_HIL_STATE_QUATERNION,
                                                          -1 if self.truth is None else period_us)
        self.sock: socket.socket | None = None
        self.steps = 0
        self.stopping = False
        self.last_usec = -1  # time_usec of the last step handled
        self.last_cmd = np.zeros(4)
        self._next_progress = 0.0
        self._wall0: tuple[float, float] | None = None  # (sim s, wall s) at the first step
        self._simulator_lost = False  # no simulator data since the sensor timeout: told the pilot
        self._next_idle = 0.0  # wall s (monotonic) of the pilot's next idle call

    @property
    def stack(self) -> FlightStack:
        return self.pilot.stack

    def _truth_source(self, stack: FlightStack) -> TruthStateSource | None:
        """The true state over the link for a stack that flies on it (None: it has an EKF)."""
        if stack.estimator is not None:
            return None
        d = stack.controller.design
        return TruthStateSource(stack.airframe, d.A, d.B, self.home)

    def _progress(self, t: float) -> None:
        """A line every PROGRESS_S of sim time: sim time, real-time factor, position, phase."""
        now = time.perf_counter()
        if self._wall0 is None:
            self._wall0 = (t, now)
        t0, w0 = self._wall0
        rtf = (t - t0) / (now - w0) if now > w0 else 0.0
        x, y, z = self.stack.q[:3]
        self.say(f"autopilot: t = {t:7.1f} s, rtf {rtf:5.1f}x, position ({x:+.2f}, {y:+.2f}, {z:+.2f}) m, "
                 f"{self.stack.phase.value}")
        self._next_progress = t + PROGRESS_S

    def _connect(self, deadline_s: float) -> socket.socket | None:
        """Connect (retrying until deadline_s wall seconds from now) and greet the simulator; None
        if it did not answer in time or the client stops."""
        t_end = time.monotonic() + deadline_s
        while not self.stopping and time.monotonic() < t_end:
            try:
                s = socket.create_connection((self.host, self.port), timeout=1.0)
            except OSError:
                self._idle()
                time.sleep(0.05)
                continue
            s.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            s.settimeout(self.sensor_timeout_s)
            self.sock = s
            s.sendall(wire.pack(self.mav, wire.encode_heartbeat_autopilot(self.stack.arming.armed))
                      + wire.pack(self.mav, self._interval))
            if self.steps:
                self.say(f"autopilot: simulator back at t = {self.last_usec / 1e6:.3f} s", file=sys.stderr)
            return s
        return None

    def run(self, connect_deadline_s: float = 30.0, until_done: bool = True) -> bool:
        """Fly until the scenario is done and the vehicle disarmed (or ``stop``). Returns True if
        it ended that way. A simulator that goes away is reconnected (same flight)."""
        gc.freeze()  # the start-up objects (imports, gains, JIT) leave the collector's scans: steadier steps
        while not self.stopping:
            sock = self.sock if self.sock is not None else self._connect(connect_deadline_s)
            if sock is None:
                self.say("autopilot: no simulator to connect to", file=sys.stderr)
                return False
            try:
                if self._session(sock, until_done):
                    return True
            except TimeoutError:
                self.say(f"autopilot: sensor timeout at t = {self.last_usec / 1e6:.3f} s (no simulator data for "
                         f"{self.sensor_timeout_s:g} s): commands stopped; reconnecting", file=sys.stderr)
                self._lost()
            except OSError as e:
                self.say(f"autopilot: simulator link lost at t = {self.last_usec / 1e6:.3f} s ({e}): "
                         "commands stopped; reconnecting", file=sys.stderr)
                self._lost()
            self._drop()
        return False

    @property
    def _t(self) -> float:
        """The sim time of the last step handled (0 before the first), s."""
        return max(self.last_usec, 0) / 1e6

    def _lost(self) -> None:
        """No simulator: the pilot and the ground station are told (once), the failsafe flags
        logged, and the ground links served at once (not before the first step, no flight yet,
        nor when stopping)."""
        if not self.steps or self.stopping:
            return
        if not self._simulator_lost:
            self._simulator_lost = True
            self.pilot.simulator_link(True)
            self._tell(M.MAV_SEVERITY_CRITICAL, SIM_LOST)
            self._log_failsafe(self._t)
            self._next_idle = 0.0
        self._idle()

    def _idle(self) -> None:
        """While the simulator is away, about every IDLE_PERIOD_S wall seconds: the pilot serves
        its ground links, and what it said is logged."""
        now = time.monotonic()
        if not self._simulator_lost or now < self._next_idle:
            return
        self._next_idle = now + IDLE_PERIOD_S
        self.pilot.idle()
        self._log_texts(self._t)

    def stop(self) -> None:
        self.stopping = True

    def _drop(self) -> None:
        if self.sock is not None:
            self.sock.close()
            self.sock = None

    def _session(self, sock: socket.socket, until_done: bool) -> bool:
        assembler = wire.StepAssembler()
        while not self.stopping:
            data = sock.recv(65536)
            if not data:
                raise ConnectionResetError("simulator closed the link")
            for msg in self.mav.parse_buffer(data) or []:
                mid = msg.get_msgId()
                if mid == wire.MSG_HIL_STATE_QUATERNION and self.truth is not None:
                    self.truth.ground_truth = wire.decode_ground_truth(msg)
                elif mid == wire.MSG_STATUSTEXT:
                    self._simulator_says(msg.severity, msg.text)
                samples = assembler.feed(msg)
                if samples is None:
                    continue
                self._step(sock, assembler.time_usec, samples)
                if until_done and self.pilot.done:
                    return True
        return False

    def _simulator_says(self, severity: int, text: str) -> None:
        """A STATUSTEXT from the simulator: to the console and the GCS (and so the ULog)."""
        self.say(f"autopilot: simulator says at t = {self._t:.3f} s: {text}", file=sys.stderr)
        self._tell(severity, f"SIM: {text}")

    def _tell(self, severity: int, text: str) -> None:
        """A message for the ground station, through the pilot (the ULog has it from
        ``take_texts``, at the sim time it goes out)."""
        self.pilot.notify(min(max(severity, 0), M.MAV_SEVERITY_DEBUG), text)  # the syslog levels 0..7

    def _log_texts(self, t: float) -> None:
        """What the pilot told the ground station, into the ULog at sim time t."""
        texts = self.pilot.take_texts()
        if self.log is not None and self.log.ulog is not None:
            for severity, text in texts:
                self.log.ulog.text(t, severity, text)

    def _log_failsafe(self, t: float) -> None:
        flags = self.pilot.failsafe_flags
        if self.log is not None and self.log.ulog is not None and flags is not None:
            self.log.ulog.failsafe(t, flags)

    def _new_flight(self, t_usec: int) -> None:
        """The simulator's time went back (it restarted): build the flight afresh, disarmed."""
        before, t = self.last_usec / 1e6, t_usec / 1e6
        truth = self.truth
        stack = self.pilot.new_flight()
        self.truth = self._truth_source(stack)
        if self.truth is not None and truth is not None:
            self.truth.ground_truth = truth.ground_truth  # the new simulator's, sent before this step
        self.last_usec, self.last_cmd = -1, np.zeros(4)
        self._next_progress, self._wall0 = 0.0, None
        self.say(f"autopilot: simulator restarted (time went back from t = {before:.3f} s to {t:.3f} s): "
                 "new flight: disarmed, estimator and flight stack reset", file=sys.stderr)
        self._tell(M.MAV_SEVERITY_WARNING, RESTARTED)

    def _relay(self, t: float, injections: list[tuple[int, int, int]],
               sim_params: Sequence[tuple[str, float]] = ()) -> bytes:
        """The accepted failures as COMMAND_LONG INJECT_FAILURE and the simulator's parameters set
        (the wind) as PARAM_SET to the simulator, sent before this step's reply so that the
        simulator applies them from its next step; each logged (console, ULog)."""
        if not injections and not sim_params:
            return b""
        out = b""
        for name, value in sim_params:
            out += wire.pack(self.mav, wire.encode_sim_param(name, value))
            text = f"simulator parameter {name} = {value:g}"
            self.say(f"autopilot: {text} at t = {t:.3f} s: relayed to the simulator", file=sys.stderr)
            if self.log is not None and self.log.ulog is not None:
                self.log.ulog.text(t, M.MAV_SEVERITY_INFO, text)
        for unit, type_, instance in injections:
            out += wire.pack(self.mav, wire.encode_inject_failure(unit, type_, instance))
            text = f"failure injected: {failures.describe(unit, type_, instance)}"
            self.say(f"autopilot: {text} at t = {t:.3f} s: relayed to the simulator", file=sys.stderr)
            if self.log is not None and self.log.ulog is not None:
                self.log.ulog.text(t, M.MAV_SEVERITY_WARNING, text)
        return out

    def _step(self, sock: socket.socket, t_usec: int, samples: list) -> None:
        t = t_usec / 1e6
        if self._simulator_lost:  # data again: the flight goes on
            self._simulator_lost = False
            self.pilot.simulator_link(False)
            self._tell(M.MAV_SEVERITY_INFO, SIM_REGAINED)
        if t_usec == self.last_usec:  # the held step again after a reconnection: answer, don't re-handle
            sock.sendall(wire.actuator_controls_frame(self.mav, t_usec, self.last_cmd, self.scaling,
                                                      self.stack.arming.armed))
            return
        if t_usec < self.last_usec:
            self._new_flight(t_usec)
        self.last_usec = t_usec
        truth, stack = self.truth, self.stack
        if truth is None:
            for s in samples:
                stack.handle(s)
        else:
            for s in samples:
                if isinstance(s, ServoSample):
                    truth.handle(s)
            if truth.ready:
                stack.set_truth(*truth.state())
        if self.log is not None:
            for s in samples:
                self.log.add_sample(s)
        cmd = self.last_cmd = self.pilot.step(t, samples)
        armed = stack.arming.armed
        if truth is not None:
            truth.torques = cmd[:2].copy()
        relay = self._relay(t, self.pilot.take_injections(), self.pilot.take_sim_params())
        sock.sendall(relay + wire.actuator_controls_frame(self.mav, t_usec, cmd, self.scaling, armed))
        if self.log is not None:
            self.log.record(t, stack, cmd, self.pilot.mode, self.pilot.failsafe_flags)
        self._log_texts(t)
        self.steps += 1
        if t >= self._next_progress:
            self._progress(t)
