"""The vehicle's MAVLink module: everything between decoded MAVLink messages and the vehicle's
commander (commands, modes, arming) and navigator (mission, home, offboard setpoints), for any
number of links (the GCS link and the API link), with no sockets and no clock (but signing's
timestamps, which are the wall clock's: ``autopilot.mavlink.signing``).

``handle(link, msg, t)`` takes one message heard on a link; ``update(t, cmd)`` runs the streams
and forwards the vehicle's events; both queue (link, message) pairs that ``drain`` returns for
the socket adapter to send. Replies go to the link the request came on; streams, heartbeats and
events to every link. The socket adapter (``udp.py``) sends each to every client of its link: a
reply carries the requester's ids (COMMAND_ACK's and the MISSION_* messages' target_system /
target_component), which the other clients ignore. With signing active (``signing``:
MAV_SIGN_CFG = 1 and a key) an unsigned message acts on nothing: a ground station's HEARTBEAT
only feeds the data-link failsafe.
"""
from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

from autopilot.commander.commander import Commander
from autopilot.commander.modes import MAIN_AUTO, MAIN_OFFBOARD, Mode
from autopilot.flight.battery import BatteryEstimate, BatteryEstimator
from autopilot.mavlink import telemetry
from autopilot.mavlink.commands import ACCEPTED, DENIED, FAILED, command_params, set_mode, vehicle_command
from autopilot.mavlink.messages import MSG_ID_PROTOCOL_VERSION
from autopilot.mavlink.mission_transfer import MissionProtocol, MissionStore, Outgoing
from autopilot.mavlink.params import ParamProtocol, ParamStore
from autopilot.mavlink.signing import Signing, key_path
from autopilot.mavlink.streams import API_RATES_HZ, GCS_RATES_HZ, Streams
from autopilot.navigator.mission_item import FENCE, MISSION, MissionItemInt
from coax_link.wire import encode_statustext, fitted
from coax_model import frames
from coax_model.samples import BatterySample, GpsSample

M = mavlink
GCS, API = 0, 1  # link ids
LINK_RATES = {GCS: GCS_RATES_HZ, API: API_RATES_HZ}
MODULE_COMMANDS = (M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAV_CMD_GET_MESSAGE_INTERVAL, M.MAV_CMD_REQUEST_MESSAGE,
                   M.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, M.MAV_CMD_REQUEST_PROTOCOL_VERSION,
                   M.MAV_CMD_GET_HOME_POSITION)
SEVERITY_WARNING = M.MAV_SEVERITY_WARNING
EKF_FLAGS_OK = (M.ESTIMATOR_ATTITUDE | M.ESTIMATOR_VELOCITY_HORIZ | M.ESTIMATOR_VELOCITY_VERT
                | M.ESTIMATOR_POS_HORIZ_REL | M.ESTIMATOR_POS_HORIZ_ABS | M.ESTIMATOR_POS_VERT_ABS
                | M.ESTIMATOR_PRED_POS_HORIZ_REL | M.ESTIMATOR_PRED_POS_HORIZ_ABS)
# type_mask bits of SET_POSITION_TARGET_LOCAL_NED
IGNORE_POS, IGNORE_VEL, IGNORE_ACC, IGNORE_YAW = 0b111, 0b111000, 0b111000000, 1024


@dataclass
class Peer:
    """Who spoke on a link (for routing mission replies)."""
    link: int
    sysid: int
    compid: int


class MavlinkModule:
    def __init__(self, commander: Commander, params: ParamStore, mav: mavlink.MAVLink,
                 links: tuple[int, ...] = (GCS, API), battery: BatteryEstimator | None = None):
        self.commander, self.params, self.mav = commander, params, mav
        self.navigator = commander.navigator
        self.sysid, self.compid = mav.srcSystem, mav.srcComponent
        self.param_protocol = ParamProtocol(params, mav)
        self.missions = MissionStore()
        self.mission_protocol = MissionProtocol(self.missions, mav, on_change=self._mission_changed,
                                                on_set_current=self._set_current, check=self._check_upload)
        available = set(telemetry.BUILDERS)
        self.streams = {link: Streams(LINK_RATES[link], available) for link in links}
        self.links = tuple(links)
        # MAVLink 2 signing (MAV_SIGN_CFG; the key persists beside the parameters)
        self.signing = Signing(bool(params["MAV_SIGN_CFG"]), self.links,
                               None if params.path is None else key_path(params.path))
        self.battery = battery if battery is not None else BatteryEstimator()  # BATTERY_STATUS, SYS_STATUS
        self._peers: dict[tuple[int, int], Peer] = {}
        self._param_peer: Peer | None = None
        # what clients read from HEARTBEAT / MISSION_CURRENT / EXTENDED_SYS_STATE
        self._state_key: tuple[object, ...] = ()
        self.outbox: list[tuple[int, mavlink.MAVLink_message]] = []
        self.cmd = np.zeros(4)
        self.gps: GpsSample | None = None
        self.t = 0.0

    def attach(self, commander: Commander, battery: BatteryEstimator) -> None:
        """Serve a new flight's commander and battery estimate (``autopilot.app.compose``): the
        links, their streams (restarted at the new flight's clock), the parameters and the stored
        missions stay; the stored mission and fence go to the new commander, and its state
        (disarmed) to every link at the next ``update``."""
        self.commander, self.navigator, self.battery = commander, commander.navigator, battery
        self.cmd, self.gps, self._state_key = np.zeros(4), None, ()
        for streams in self.streams.values():
            streams.restart()
        commander.set_mission(self.missions.items(MISSION))
        commander.navigator.set_fence(self.missions.items(FENCE))

    # --- input ------------------------------------------------------------------------------
    def observe(self, sample: object) -> None:
        """A sensor sample the vehicle sees (GPS kept for GPS_RAW_INT; the battery monitor's
        updates the battery estimate, with the last command's rotor speed as the throttle)."""
        if isinstance(sample, GpsSample):
            self.gps = sample
        elif isinstance(sample, BatterySample):
            w_max = self.commander.stack.airframe.rotor.w_max
            throttle = float(np.mean(self.cmd[2:])) / w_max if self.commander.armed else 0.0
            self.battery.update(sample, throttle)

    def _for_us(self, msg: mavlink.MAVLink_message) -> bool:
        ts = getattr(msg, "target_system", 0)
        tc = getattr(msg, "target_component", 0)
        return ts in (0, self.sysid) and tc in (0, self.compid)

    def handle(self, link: int, msg: mavlink.MAVLink_message, t: float) -> None:
        """One message heard on ``link`` at sim time t."""
        src = (msg.get_srcSystem(), msg.get_srcComponent())
        if src == (self.sysid, self.compid) or msg.get_type() == "BAD_DATA":
            return
        name = msg.get_type()
        if not self.signing.trusted(msg):  # signing on, msg unsigned: no command, no peer, no reply
            if name == "HEARTBEAT":
                self._heartbeat(msg, t)
            elif name != "RADIO_STATUS":  # the link's signing check let it through
                self.signing.drop_unsigned(link)
            return
        self._peers[src] = Peer(link, *src)
        if name.startswith("PARAM_"):
            if name == "PARAM_REQUEST_LIST":
                self._param_peer = self._peers[src]
            self._reply(link, self.param_protocol.handle(msg))
        elif name.startswith("MISSION_"):
            self._route(self.mission_protocol.handle(msg, t, src), link)
        elif name in ("COMMAND_LONG", "COMMAND_INT"):
            if self._for_us(msg):
                self._command(link, msg, t)
        elif name == "SET_MODE":
            if msg.target_system in (0, self.sysid):
                result, why = set_mode(self.commander, t, msg.base_mode, (msg.custom_mode >> 16) & 0xFF,
                                       (msg.custom_mode >> 24) & 0xFF)
                if result != ACCEPTED:
                    self.say(why)
        elif name == "SET_POSITION_TARGET_LOCAL_NED":
            if self._for_us(msg):
                self._setpoint(msg, t)
        elif name == "HEARTBEAT":
            self._heartbeat(msg, t)
        elif name == "SETUP_SIGNING":  # trusted: signing is off, or msg is signed with the current key
            if self._for_us(msg):
                self.say(self.signing.set_key(bytes(msg.secret_key), msg.initial_timestamp), M.MAV_SEVERITY_INFO)
        elif name == "TIMESYNC":
            if msg.tc1 == 0:
                self._reply(link, [self.mav.timesync_encode(int(round(t * 1e9)), msg.ts1)])

    def _heartbeat(self, msg: mavlink.MAVLink_message, t: float) -> None:
        if msg.type == M.MAV_TYPE_GCS:  # a ground station on any link: the data link failsafe's
            self.commander.gcs_heartbeat(t)

    def _command(self, link: int, msg: mavlink.MAVLink_message, t: float) -> None:
        cmd = msg.command
        p = command_params(msg, self.navigator.home.alt_m)
        after: list[mavlink.MAVLink_message] = []
        if cmd in MODULE_COMMANDS:
            result, why, after = self._module_command(link, cmd, p, t)
        else:
            result, why = vehicle_command(self.commander, t, cmd, p)
        self._reply(link, [self.mav.command_ack_encode(cmd, result, 0, 0, msg.get_srcSystem(), msg.get_srcComponent())])
        if why and result != ACCEPTED:
            self.say(why)
        self._reply(link, after)

    def _module_command(self, link: int, cmd: int, p: list[float], t: float
                        ) -> tuple[int, str, list[mavlink.MAVLink_message]]:
        """Commands the MAVLink module answers itself (PX4's MavlinkReceiver): (MAV_RESULT, reason,
        the messages that follow the ACK)."""
        if cmd == M.MAV_CMD_SET_MESSAGE_INTERVAL:
            ok = math.isfinite(p[0]) and self.streams[link].set_interval(int(p[0]), p[1] if math.isfinite(p[1]) else 0)
            return (ACCEPTED, "", []) if ok else (FAILED, f"no stream for message {p[0]:g}", [])
        if cmd == M.MAV_CMD_GET_MESSAGE_INTERVAL:
            msg_id = int(p[0]) if math.isfinite(p[0]) else -1
            return ACCEPTED, "", [fitted(M.MAVLink_message_interval_message, msg_id,
                                         self.streams[link].interval_us(msg_id))]
        implied = {M.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES: M.MAVLINK_MSG_ID_AUTOPILOT_VERSION,
                   M.MAV_CMD_REQUEST_PROTOCOL_VERSION: MSG_ID_PROTOCOL_VERSION,
                   M.MAV_CMD_GET_HOME_POSITION: M.MAVLINK_MSG_ID_HOME_POSITION}.get(cmd)
        if implied is not None:
            msg_id = implied
        else:  # REQUEST_MESSAGE
            msg_id = int(p[0]) if math.isfinite(p[0]) else -1
        builder = telemetry.BUILDERS.get(msg_id)
        if builder is None:
            return DENIED, f"message {msg_id} not available", []
        return ACCEPTED, "", [builder(self.snapshot(t), self.mav)]

    def _setpoint(self, msg: mavlink.MAVLink_message, t: float) -> None:
        if msg.coordinate_frame not in (M.MAV_FRAME_LOCAL_NED, M.MAV_FRAME_BODY_NED):
            return
        mask = msg.type_mask
        rot = np.eye(3)
        if msg.coordinate_frame == M.MAV_FRAME_BODY_NED:  # vectors in NED turned by the heading
            yaw = frames.euler_ned_from_paper(*self.commander.stack.q[3:6])[2]
            c, s = math.cos(yaw), math.sin(yaw)
            rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        vec = lambda *v: rot @ np.array(v, dtype=float)  # noqa: E731
        self.navigator.offboard.set_setpoint(
            t, pos_ned=None if mask & IGNORE_POS else np.array([msg.x, msg.y, msg.z], dtype=float),
            vel_ned=None if mask & IGNORE_VEL else vec(msg.vx, msg.vy, msg.vz),
            acc_ned=None if mask & IGNORE_ACC else vec(msg.afx, msg.afy, msg.afz),
            yaw_rad=None if mask & IGNORE_YAW else float(msg.yaw))

    def _mission_changed(self, mission_type: int, items: Sequence[MissionItemInt]) -> None:
        if mission_type == MISSION:
            self.commander.set_mission(list(items))
        elif mission_type == FENCE:
            self.navigator.set_fence(items)

    def _set_current(self, seq: int) -> bool:
        return self.navigator.set_current(seq)

    def _check_upload(self, mission_type: int, items: tuple[MissionItemInt, ...]) -> tuple[int, str] | None:
        return self.navigator.check_upload(mission_type, items)

    # --- output -----------------------------------------------------------------------------
    def _reply(self, link: int, msgs: Iterable[mavlink.MAVLink_message]) -> None:
        self.outbox.extend((link, m) for m in msgs)

    def _route(self, pairs: Iterable[Outgoing], default_link: int) -> None:
        """Each message to the link its peer last spoke on (default_link for a peer not heard)."""
        for m, dest in pairs:
            peer = self._peers.get(dest)
            self.outbox.append((peer.link if peer else default_link, m))

    def _broadcast(self, msg: mavlink.MAVLink_message) -> None:
        self.outbox.extend((link, msg) for link in self.links)

    def say(self, text: str, severity: int = SEVERITY_WARNING) -> None:
        """A STATUSTEXT (MAV_SEVERITY_*) to every link."""
        self._broadcast(encode_statustext(severity, text))

    def drain(self) -> list[tuple[int, mavlink.MAVLink_message]]:
        out, self.outbox = self.outbox, []
        return out

    def update(self, t: float, cmd: np.ndarray) -> None:
        """After the vehicle's step at t with command cmd: events, timers, due streams."""
        self.t, self.cmd = t, cmd
        changed = False
        for kind, value in self.commander.events():
            if kind == "statustext":
                self.say(value[1], value[0])
            elif kind == "reached":
                self._broadcast(self.mav.mission_item_reached_encode(value))
            elif kind in ("current", "mode", "armed"):
                changed = True
        c, nav = self.commander, self.navigator
        key = (nav.mission_seq, nav.mission_state, c.mode, c.armed, c.landed_state)
        changed = changed or key != self._state_key
        self._state_key = key
        for text in self.signing.poll(t):
            self.say(text)
        self._route(self.mission_protocol.poll(t), GCS)
        self._reply(self._param_link(), self.param_protocol.poll())
        due = {link: self.streams[link].due(t) for link in self.links}
        if changed:  # mode, arming, landed state, mission progress: tell the clients at once
            extra = [M.MAVLINK_MSG_ID_HEARTBEAT, M.MAVLINK_MSG_ID_MISSION_CURRENT, M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE]
            for link in self.links:
                due[link] = list(dict.fromkeys(due[link] + extra))
        if any(due.values()):
            est_due = any(M.MAVLINK_MSG_ID_ESTIMATOR_STATUS in ids for ids in due.values())
            snap = self.snapshot(t, estimator=est_due)
            built: dict[int, mavlink.MAVLink_message] = {}
            for link, ids in due.items():
                for msg_id in ids:
                    if msg_id not in built:
                        built[msg_id] = telemetry.BUILDERS[msg_id](snap, self.mav)
                    self.outbox.append((link, built[msg_id]))

    def send_now(self, t: float, msg_ids: Iterable[int]) -> None:
        """These messages to every link now, from a snapshot at t (the vehicle is not stepping:
        ``autopilot.app.compose.MavlinkPilot.idle``)."""
        snap = self.snapshot(t, estimator=False)
        for msg_id in msg_ids:
            self._broadcast(telemetry.BUILDERS[msg_id](snap, self.mav))

    def _param_link(self) -> int:
        """Parameter dumps go to the link that asked last (ParamProtocol has one dump at a time)."""
        return self._param_peer.link if self._param_peer else GCS

    # --- state ------------------------------------------------------------------------------
    def snapshot(self, t: float, estimator: bool = True) -> telemetry.Snapshot:
        """The vehicle's state for telemetry at t; ``estimator=False`` skips the EKF's test ratios
        and accuracies (only ESTIMATOR_STATUS reads them; building the estimate costs)."""
        v, nav = self.commander, self.navigator
        stack = v.stack
        pos, vel, quat, euler, omega = telemetry.paper_to_ned(stack.q, stack.qd)
        lat, lon, alt = frames.geodetic_map(nav.origin)(*pos)
        est = stack.estimator
        healthy = {"gyro": True, "accel": True, "mag": True, "baro": True, "gps": self.gps is not None or est is None}
        disabled: tuple[str, ...] = ()
        ratios, accuracy, flags = (0.0, 0.0, 0.0, 0.0), (0.0, 0.0), EKF_FLAGS_OK
        if est is not None:
            healthy, disabled = telemetry.ekf_sensors(est)
            flags = telemetry.ekf_flags(est, EKF_FLAGS_OK)
            if est.ekf.aligned and estimator:
                e = est.ekf.estimate
                inn = e.innovations
                r = lambda k: float(inn[k].test_ratio) if k in inn else 0.0  # noqa: E731
                height = "gps_hgt" if est.ekf.height_source == "gps" else "baro"  # the fused height's test
                ratios = (r("gps_vel"), r("gps_pos"), r(height), r("mag"))
                accuracy = (float(math.sqrt(e.cov_diag[0] + e.cov_diag[1])), float(math.sqrt(e.cov_diag[2])))
        if not v.position_valid:  # the commander's position check: no valid global position, no absolute one
            flags &= ~(M.ESTIMATOR_POS_HORIZ_ABS | M.ESTIMATOR_PRED_POS_HORIZ_ABS)
        mode: Mode = v.mode
        base = M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | (M.MAV_MODE_FLAG_SAFETY_ARMED if v.armed else 0)
        if mode.value[0] in (MAIN_AUTO, MAIN_OFFBOARD):
            base |= M.MAV_MODE_FLAG_AUTO_ENABLED | M.MAV_MODE_FLAG_GUIDED_ENABLED | M.MAV_MODE_FLAG_STABILIZE_ENABLED
        else:
            base |= M.MAV_MODE_FLAG_STABILIZE_ENABLED | M.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED
        limits = np.maximum(np.abs(stack.controller.u_min), np.abs(stack.controller.u_max))
        return telemetry.Snapshot(
            t=t, pos_ned=pos, vel_ned=vel, quat=quat, euler=euler, omega_frd=omega, lat_deg=lat, lon_deg=lon,
            alt_amsl_m=alt, home=nav.home, origin=nav.origin, armed=v.armed, base_mode=base,
            custom_mode=mode.custom_mode, landed_state=v.landed_state, sensors_healthy=healthy,
            armable=v.armable, gps=self.gps, actuators=np.asarray(self.cmd, float),
            actuator_limits=limits, **_battery_fields(self.battery.estimate),
            mission_seq=nav.mission_seq, mission_total=len(self.missions.items(MISSION)),
            mission_state=nav.mission_state, mission_mode=1 if mode is Mode.MISSION else 0,
            est_ratios=ratios, est_accuracy=accuracy, est_flags=flags, sensors_disabled=disabled,
            system_status=v.system_status, failsafe=v.failsafe_flags)


def _battery_fields(b: BatteryEstimate | None) -> dict[str, float]:
    """Snapshot's battery fields from an estimate; all NaN (unknown) before the first sample."""
    if b is None:
        return dict(battery_v=math.nan, battery_a=math.nan, battery_remaining=math.nan, battery_used_mah=math.nan)
    return dict(battery_v=b.voltage_v, battery_a=b.current_a, battery_remaining=b.remaining,
                battery_used_mah=b.used_mah)
