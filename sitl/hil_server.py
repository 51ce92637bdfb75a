"""The simulator side of PX4's simulator link (docs/protocol.md): a thin adapter that puts a
:class:`sitl.core.SimulatorCore` on a socket.

- TCP (default): listens on 127.0.0.1:4560+instance, one autopilot at a time (TCP_NODELAY),
  and waits for the autopilot's first HEARTBEAT before sending anything.
- UDP (``udp_port``): as PX4's ``simulator_mavlink -u``: the autopilot binds the port; the
  simulator probes it with a HEARTBEAT every 0.5 s until the autopilot's HEARTBEAT comes back,
  then sends each step as one datagram to it.

Per sensor step the simulator sends one buffer: [HIL_STATE_QUATERNION] [HIL_GPS] [DEBUG_VECT
SERVO_ENC] [BATTERY_STATUS] HIL_SENSOR (id 0, closes the step). When a step advances (lockstep
on the replies' time_usec from a connection's first step, free-run when that gets no reply,
pacing to ``speed_factor``, when the autopilot counts as gone) is ``sitl.pacing.Pacer``'s
decision; this module does the sockets.

A COMMAND_LONG MAV_CMD_INJECT_FAILURE (420) from the autopilot is ACKed at once (UNSUPPORTED with
a log line for a failure the simulator does not apply) and applied (``SimulatorCore.inject``)
at the start of the next step, before its sensors are sampled; logged, and a truth-log event.

A scheduled failure applied (``coax-sitl --fault``), a crash or a fault of the vehicle
(``SimulatorCore.take_events``) is reported once, after the step that found it: a log line, an
event in the truth log, and a STATUSTEXT to the autopilot (before the next step). After a fault
the lockstep goes on over the stopped physics.

Autopilot gone (socket closed, or the pacer's reply timeout): the vehicle is held (no physics
step), it is logged, and the next autopilot that connects continues the same flight from the
unanswered step (the same bytes are resent).
``stop()`` (signal handlers call it) ends ``serve()`` within about 0.1 s and closes every socket.
"""
from __future__ import annotations

import gc
import json
import logging
import math
import os
import queue
import socket
import time
from pathlib import Path

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

from coax_link import failures, wire
from sitl.core import SimEvent, SimulatorCore, injected_text
from sitl.pacing import Action, Pacer
from sitl.truth_log import TruthLog

log = logging.getLogger("coax_sitl.hil_server")

POLL_S = 0.1  # socket timeout slice: how quickly stop() is noticed
HEARTBEAT_WAIT_S = 30.0  # a connected peer must send its HEARTBEAT within this (TCP)
UDP_PROBE_S = 0.5
LOG_EVERY_S = 5.0  # rate limit of the clip warnings


class _Gone(Exception):
    """The autopilot went away (the message says how)."""


class _TcpLink:
    def __init__(self, host: str, port: int):
        self.srv = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        self.srv.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            self.srv.bind((host, port))
        except OSError:
            self.srv.close()
            raise
        self.srv.listen(1)
        self.srv.settimeout(POLL_S)
        self.address = self.srv.getsockname()
        self.conn: socket.socket | None = None
        self._timeout = POLL_S
        self.describe = f"tcp {self.address[0]}:{self.address[1]}"

    def wait_peer(self, stopping, rx) -> list | None:
        """Accept one autopilot and wait for its HEARTBEAT; the messages that came with and
        after it, or None if stopping."""
        while not stopping():
            try:
                conn, addr = self.srv.accept()
            except (TimeoutError, BlockingIOError):
                continue
            conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            conn.settimeout(POLL_S)
            self._timeout = POLL_S
            log.info("autopilot connected from %s:%d; waiting for its HEARTBEAT", *addr[:2])
            deadline = time.monotonic() + HEARTBEAT_WAIT_S
            self.conn = conn
            try:
                while not stopping():
                    if time.monotonic() > deadline:
                        raise _Gone(f"no HEARTBEAT within {HEARTBEAT_WAIT_S:g} s")
                    data = self.recv(POLL_S)
                    if data is None:
                        continue
                    msgs = rx.parse_buffer(data) or []
                    for i, m in enumerate(msgs):
                        if m.get_msgId() == wire.MSG_HEARTBEAT:
                            log.info("HEARTBEAT from system %d component %d", m.get_srcSystem(),
                                     m.get_srcComponent())
                            return msgs[i + 1:]
                return None
            except _Gone as e:
                log.warning("autopilot dropped before starting (%s)", e)
                self.close_peer()
        return None

    def _peer(self) -> socket.socket:
        if self.conn is None:
            raise _Gone("not connected")
        return self.conn

    def send(self, data: bytes) -> None:
        try:
            self._peer().sendall(data)
        except TimeoutError:
            raise _Gone("send blocked: the autopilot does not read") from None
        except OSError as e:
            raise _Gone(f"send failed: {e.strerror or e}") from None

    def recv(self, timeout: float) -> bytes | None:
        conn = self._peer()
        if timeout != self._timeout:
            conn.settimeout(max(timeout, 1e-4))
            self._timeout = timeout
        try:
            data = conn.recv(65536)
        except TimeoutError:
            return None
        except OSError as e:
            raise _Gone(f"connection error: {e.strerror or e}") from None
        if not data:
            raise _Gone("socket closed")
        return data

    def close_peer(self) -> None:
        if self.conn is not None:
            try:
                self.conn.close()
            finally:
                self.conn = None

    def close(self) -> None:
        self.close_peer()
        self.srv.close()


class _UdpLink:
    def __init__(self, host: str, port: int):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind((host, 0))
        self.sock.connect((host, port))
        self.sock.settimeout(POLL_S)
        self._timeout = POLL_S
        self._probe = wire.pack(wire.new_mavlink(wire.SIM_SYSTEM_ID, wire.SIM_COMPONENT_ID),
                                wire.encode_heartbeat_simulator())
        self.address = self.sock.getsockname()
        self.describe = f"udp {self.address[0]}:{self.address[1]} -> {host}:{port}"

    def wait_peer(self, stopping, rx) -> list | None:
        next_probe = 0.0
        while not stopping():
            now = time.monotonic()
            if now >= next_probe:
                try:
                    self.sock.send(self._probe)
                except OSError:
                    pass
                next_probe = now + UDP_PROBE_S
            try:
                data = self.recv(POLL_S)
            except _Gone:
                continue
            if data is None:
                continue
            msgs = rx.parse_buffer(data) or []
            for i, m in enumerate(msgs):
                if m.get_msgId() == wire.MSG_HEARTBEAT:
                    log.info("HEARTBEAT from system %d component %d (udp)", m.get_srcSystem(), m.get_srcComponent())
                    return msgs[i + 1:]
        return None

    def send(self, data: bytes) -> None:
        try:
            self.sock.send(data)
        except OSError as e:
            raise _Gone(f"send failed: {e.strerror or e}") from None

    def recv(self, timeout: float) -> bytes | None:
        if timeout != self._timeout:
            self.sock.settimeout(max(timeout, 1e-4))
            self._timeout = timeout
        try:
            return self.sock.recv(65536)
        except TimeoutError:
            return None
        except OSError as e:  # ConnectionRefusedError: nobody on the autopilot's port
            raise _Gone(f"autopilot port unreachable ({e.strerror or e})") from None

    def close_peer(self) -> None:
        pass

    def close(self) -> None:
        self.sock.close()


class HilServer:
    """Serve one :class:`SimulatorCore` over the simulator link (see the module doc).

    ``port``: TCP port (default 4560 + instance; 0 picks a free one, see ``address``).
    ``udp_port``: use UDP to the autopilot's port instead. ``truth_interval_us``: the initial
    HIL_STATE_QUATERNION interval (0 = every step, -1 = off; SET_MESSAGE_INTERVAL changes it).
    ``max_time_s``: stop by itself at this sim time. ``truth_log``: a TruthLog to record every
    step into. ``stats`` counts steps, connections and clipped commands.
    """

    def __init__(self, core: SimulatorCore, *, instance: int = 0, host: str = "127.0.0.1",
                 port: int | None = None, udp_port: int | None = None, speed_factor: float = 0.0,
                 reply_timeout: float = 1.0, truth_interval_us: int = 0, max_time_s: float | None = None,
                 truth_log: TruthLog | None = None):
        self.core = core
        self.scaling = wire.ActuatorScaling.from_airframe(core.airframe)
        self.pacer = Pacer(speed_factor, reply_timeout, core.period_us)
        self.max_time_s = max_time_s
        self.truth_log = truth_log
        self._notices: queue.SimpleQueue[tuple[int, str]] = queue.SimpleQueue()  # see ``notify``
        self._stopping = False
        self._tx = wire.new_mavlink(wire.SIM_SYSTEM_ID, wire.SIM_COMPONENT_ID)
        self._truth_interval = int(truth_interval_us)
        self._truth_next = 0
        self._bundle: bytes | None = None  # the current step's messages (sent, not yet answered)
        self._bundle_usec = -1
        self._cmd = np.zeros(4)
        self._armed = False
        self._last_clip_warning = -math.inf
        self._injections: list[tuple[int, int, int]] = []  # INJECT_FAILURE accepted, applied at the next step
        self.stats = {"steps": 0, "lockstep_steps": 0, "free_steps": 0, "connections": 0, "holds": 0,
                      "clipped_values": 0, "clipped_msgs": 0, "actuator_msgs": 0, "bad_data": 0}
        self._link: _TcpLink | _UdpLink
        if udp_port is not None:
            self._link = _UdpLink(host, int(udp_port))
        else:
            self._link = _TcpLink(host, wire.TCP_BASE_PORT + int(instance) if port is None else int(port))
        self.address = self._link.address

    # --- control ----------------------------------------------------------------------------
    def stop(self) -> None:
        """Ask serve() to return (safe from a signal handler or another thread)."""
        self._stopping = True

    def _should_stop(self) -> bool:
        return self._stopping

    def close(self) -> None:
        self._link.close()

    def serve(self) -> None:
        """Run until stop() or max_time_s; always closes the sockets."""
        gc.freeze()  # the start-up objects (imports, JIT) leave the collector's scans: steadier steps
        log.info("simulator on %s: airframe %s, sensors %s, %d Hz sensor step, %d physics substeps, "
                 "speed factor %g", self._link.describe, self.core.airframe.name, self.core.sensor_config.preset,
                 self.core.rate_hz, self.core.substeps, self.pacer.speed_factor)
        try:
            while not self._stopping:
                rx = wire.new_mavlink(0, 0, fast=True)  # a fresh parser per connection
                first = self._link.wait_peer(self._should_stop, rx)
                if first is None:
                    break
                self.stats["connections"] += 1
                try:
                    self._session(rx, first)
                except _Gone as e:
                    self._gone(str(e))
                finally:
                    self._link.close_peer()
        finally:
            self._link.close()
            s = self.stats
            log.info("stopped at t = %.3f s after %d steps (%d lockstep, %d free-run), %d connection(s); "
                     "clipped %d value(s) in %d message(s)", self.core.t, s["steps"], s["lockstep_steps"],
                     s["free_steps"], s["connections"], s["clipped_values"], s["clipped_msgs"])

    def _gone(self, why: str) -> None:
        self.stats["holds"] += 1
        log.warning("autopilot gone (%s) at t = %.3f s: holding the vehicle, waiting for a new connection",
                    why, self.core.t)

    # --- one connection ---------------------------------------------------------------------
    def _session(self, rx, first: list) -> None:
        core, link, pacer = self.core, self._link, self.pacer
        self._cmd[:] = 0.0
        self._armed = False  # free-run with zero commands until this connection's first reply
        now = time.monotonic()
        pacer.begin(now, core.time_usec)
        for m in first:
            self._handle(m, now)
        stats = self.stats
        parse = rx.parse_buffer
        handle = self._handle
        while not self._stopping:
            if self.max_time_s is not None and core.t >= self.max_time_s - 1e-9:
                log.info("reached max time %.3f s", core.t)
                self._stopping = True
                return
            bundle = self._bundle if self._bundle is not None else self._make_bundle()
            link.send(bundle)
            now = time.monotonic()
            pacer.sent(self._bundle_usec, now)
            action, wait = pacer.next(now)
            while action is Action.WAIT:
                data = link.recv(min(wait, POLL_S))
                now = time.monotonic()
                if data is not None:
                    for m in parse(data) or ():
                        handle(m, now)
                if self._stopping:
                    return
                action, wait = pacer.next(now)
            if action is Action.GONE:
                raise _Gone(f"no HIL_ACTUATOR_CONTROLS for {pacer.reply_timeout:g} s")
            stats["lockstep_steps" if action is Action.LOCKSTEP else "free_steps"] += 1
            core.apply(self._cmd, self._armed)
            if self.truth_log is not None:
                self.truth_log.record(core)
            core.advance()
            stats["steps"] += 1
            for event in core.take_events():
                self._report(event)
            while not self._notices.empty():
                self._link.send(wire.pack(self._tx, wire.encode_statustext(*self._notices.get())))
            self._bundle = None
            delay = pacer.sleep_s(core.time_usec, time.monotonic())
            if delay > 0.0:
                time.sleep(delay)

    def notify(self, severity: int, text: str) -> None:
        """A STATUSTEXT (MAV_SEVERITY_*) for the autopilot, sent after the current step; callable
        from any thread (the truth log's flusher reports a failed write with it)."""
        self._notices.put((severity, text))

    def _report(self, event: SimEvent) -> None:
        """A scheduled failure applied, a crash or a fault, once: the log, the truth log and a
        STATUSTEXT to the autopilot."""
        log.warning("%s", event.text)
        if self.truth_log is not None:
            self.truth_log.event(event.t, event.text)
        self._link.send(wire.pack(self._tx, wire.encode_statustext(event.severity, event.text)))

    def _inject(self) -> None:
        """The failures the autopilot relayed since the last step, applied now (before this
        step's sensors), each logged: the log line and a truth-log event."""
        core = self.core
        for unit, type_, instance in self._injections:
            why = core.inject(unit, type_, instance)
            if why is not None:  # checked when it came: cannot happen
                log.warning("failure not injected: %s", why)
                continue
            text = injected_text(unit, type_, instance, core.t)
            log.warning("%s", text)
            if self.truth_log is not None:
                self.truth_log.event(core.t, text)
        self._injections = []

    def _make_bundle(self) -> bytes:
        core = self.core
        if self._injections:
            self._inject()
        samples, truth = core.sensor_step()
        t_us = core.time_usec
        iv = self._truth_interval
        send_truth = iv == 0 or (iv > 0 and t_us >= self._truth_next)
        if send_truth and iv > 0:
            self._truth_next += iv
            if self._truth_next <= t_us:
                self._truth_next = t_us + iv
        self._bundle = wire.step_frames(self._tx, samples, truth if send_truth else None, core.home)
        self._bundle_usec = t_us
        return self._bundle

    # --- incoming messages --------------------------------------------------------------------
    def _handle(self, m, now: float) -> None:
        """One message from the autopilot, received at wall time now."""
        mid = m.get_msgId()
        if mid == wire.MSG_HIL_ACTUATOR_CONTROLS:
            self.stats["actuator_msgs"] += 1
            if not self.pacer.lockstep:
                log.info("first HIL_ACTUATOR_CONTROLS (time_usec %d) at t = %.3f s: lockstep", m.time_usec,
                         self.core.t)
            self.pacer.reply(m.time_usec, now)
            c = wire.decode_actuator_controls(m, self.scaling)  # a NaN faults the plant (core.take_events)
            self._cmd[:] = c.cmd
            self._armed = c.armed
            if c.clipped:
                self.stats["clipped_values"] += c.clipped
                self.stats["clipped_msgs"] += 1
                self._warn_clipped(f"HIL_ACTUATOR_CONTROLS at t = {c.t:.3f} s out of range: {c.clipped} "
                                   f"control(s) clipped ({self.stats['clipped_values']} so far)")
        elif mid == wire.MSG_COMMAND_LONG:
            self._command(m)
        elif mid == wire.MSG_PARAM_SET:  # a simulator parameter the autopilot relays (the wind)
            name, value = wire.decode_sim_param(m)
            why = self.core.set_wind_param(name, value)
            if why is None:
                log.info("%s = %g at t = %.3f s (relayed by the autopilot)", name, value, self.core.t)
            else:
                log.warning("PARAM_SET refused: %s", why)
        elif mid < 0:  # MAVLink_bad_data
            self.stats["bad_data"] += 1

    def _command(self, m) -> None:
        if m.command == wire.CMD_SET_MESSAGE_INTERVAL:
            if int(m.param1) == wire.MSG_HIL_STATE_QUATERNION:
                iv = m.param2
                self._truth_interval = -1 if iv < 0 else int(round(iv))
                self._truth_next = self.core.time_usec
                log.info("HIL_STATE_QUATERNION interval set to %s", "off" if iv < 0 else
                         "every step" if iv == 0 else f"{int(round(iv))} us")
                result = mavlink.MAV_RESULT_ACCEPTED
            else:
                result = mavlink.MAV_RESULT_FAILED  # no such stream here
        elif m.command == wire.CMD_INJECT_FAILURE:
            unit, type_, instance = wire.decode_inject_failure(m)
            why = failures.check(unit, type_, instance)
            if why is None:
                self._injections.append((unit, type_, instance))
                result = mavlink.MAV_RESULT_ACCEPTED
            else:
                log.warning("INJECT_FAILURE refused: %s", why)
                result = mavlink.MAV_RESULT_UNSUPPORTED
        else:
            result = mavlink.MAV_RESULT_UNSUPPORTED
        ack = wire.encode_command_ack(m.command, result, m.get_srcSystem(), m.get_srcComponent())
        self._link.send(wire.pack(self._tx, ack))

    def _warn_clipped(self, text: str) -> None:
        now = time.monotonic()
        if now - self._last_clip_warning >= LOG_EVERY_S:
            self._last_clip_warning = now
            log.warning(text)


def write_outputs(server: HilServer, log_dir: str | Path) -> None:
    """At stop: close the truth log (written as the flight went: this writes its last second)
    and write the counters (sim_stats.json) to log_dir; a failed write is a warning."""
    if server.truth_log is not None:
        server.truth_log.close()
    stats = Path(log_dir) / "sim_stats.json"
    try:
        stats.write_text(json.dumps({**server.stats, "t_end_s": server.core.t}, indent=2) + "\n")
    except OSError as e:
        log.warning("cannot write %s: %s", stats, e.strerror or e)


def pin_to_cpu(cpu: int) -> None:
    """Run this process on one CPU (lockstep pairs are fastest on a shared core)."""
    os.sched_setaffinity(0, {cpu})
