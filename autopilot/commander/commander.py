"""The commander: arming and disarming, the mode the vehicle is in and every switch of it, the
answers to commands, and the failsafes (as mode switches). The navigator flies the active mode.

Commands behave as PX4 answers them (docs/px4-reference.md#command-answers) and return
``(MAV_RESULT, reason)``: reason is '' when accepted, else a short text the MAVLink module sends
as STATUSTEXT. A mode that is done hands over (``NavigatorMode.handover``) and the commander
switches; a failsafe is checked every step while armed and acts by a switch and a warning. No
sockets, no clocks: times are sim seconds, passed in.

Preflight and mode checks as PX4's (docs/px4-reference.md#health-and-failsafes): arming needs
the estimator ready and healthy and a valid global position (``PositionCheck``); every mode but
Land flies on the position estimate and needs it (POSITION_MODES); Land without it is PX4's
Descend (level, straight down on the baro height, reported as AUTO.LAND).

The failsafes (docs/failures.md#failsafes) are one policy (``autopilot.commander.failsafe``):
every step the commander gathers what it sees (``failsafe_flags``) and, armed, the requests of
the active conditions: the stack's guarded fallback, an unhealthy estimator or a lost position
(Descend), offboard setpoints lost (Hold), no GCS HEARTBEAT for COM_DL_LOSS_T (NAV_DLL_ACT), the
battery's warning level (COM_LOW_BAT_ACT) and missing battery telemetry (a warning), a geofence
breach (GF_ACTION), a motor failure (Terminate; Land with PX4's CBRK_FLIGHTTERM engaged) or a
servo failure (Land; Terminate with FD_ACT_SRV_ACT = 1) that the actuator check detects; the
policy's action becomes a mode switch, a forced disarm (Lockdown) or a flight termination
(motors off, no arming again this flight).
"""
from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

from autopilot.commander.actuator_check import VELOCITY_AIDED_S, ActuatorCheck
from autopilot.commander.arming import Phase
from autopilot.commander.config import CommanderConfig
from autopilot.commander.events import Event, Events
from autopilot.commander.failsafe import (
    Action,
    FailsafeFlags,
    FailsafePolicy,
    Request,
    battery_action,
    datalink_action,
    geofence_action,
)
from autopilot.commander.modes import Mode
from autopilot.commander.position_check import PositionCheck
from autopilot.flight.battery import BatteryEstimator, BatteryWarning
from autopilot.flight.stack import FlightStack
from autopilot.navigator.loiter import Reposition
from autopilot.navigator.mission_item import MissionItemInt
from autopilot.navigator.navigator import Navigator
from autopilot.navigator.orbit import Orbit
from coax_link import failures
from coax_model.frames import Home

M = mavlink
Result = tuple[int, str]  # (MAV_RESULT, reason)
OFFBOARD_FRESH_S = 0.5  # the switch to Offboard needs a setpoint at most this old
ORBIT_MIN_RADIUS_M = 0.1
# the modes that fly on the position estimate (Land without it is Descend: it needs only the attitude and height)
POSITION_MODES = frozenset({Mode.POSITION, Mode.TAKEOFF, Mode.HOLD, Mode.MISSION, Mode.RETURN, Mode.OFFBOARD})
NO_POSITION = "no valid global position"
NO_GCS = "GCS connection lost"
GCS_REGAINED = "GCS connection regained"  # PX4's words (older PX4: "Data link regained")
TERMINATED = "flight terminated"
BATTERY_TIMEOUT_S = 2.0  # no battery sample for this long (sim s): no battery telemetry (samples at 10 Hz)
FAILSAFE_MODES = {Action.HOLD: Mode.HOLD, Action.RETURN: Mode.RETURN, Action.LAND: Mode.LAND}
BATTERY_LEVELS = {BatteryWarning.LOW: ("low", M.MAV_SEVERITY_WARNING),
                  BatteryWarning.CRITICAL: ("critical", M.MAV_SEVERITY_CRITICAL),
                  BatteryWarning.EMERGENCY: ("emergency", M.MAV_SEVERITY_EMERGENCY)}
FAILURE_DISABLED = "Failure injection disabled (SYS_FAILURE_EN = 0)"
Injection = tuple[int, int, int]  # (FAILURE_UNIT, FAILURE_TYPE, instance)


class Commander:
    """The modes and commands of one vehicle; ``step`` at the controller rate. ``config`` may be
    replaced at any time (a parameter set); it reaches the stack's arming state machine and land
    detector too. ``events`` gets ("mode", Mode), ("armed", bool) and the commander's STATUSTEXTs.
    ``battery``: the battery estimate the battery failsafe watches; ``actuator_check``: the motor
    and servo failure detection, run every armed step (None: neither failsafe)."""

    def __init__(self, stack: FlightStack, navigator: Navigator, config: CommanderConfig, events: Events,
                 battery: BatteryEstimator | None = None, actuator_check: ActuatorCheck | None = None):
        self.stack, self.navigator, self._events = stack, navigator, events
        self.battery, self.actuator_check = battery, actuator_check
        self._u_prev = np.zeros(4)  # the command that acts until the next step
        self.config = config
        self.mode = Mode.HOLD
        self.descending = False  # Mode.LAND flown without a position (PX4's Descend)
        self.terminated = False  # a flight termination: motors off, no arming again this flight
        self.simulator_link_lost = False  # told by the simulator link (``simulator_link``)
        self.failsafe_flags = FailsafeFlags()  # what the failsafes saw at the last step
        self._policy = FailsafePolicy()
        self._gcs_heard: float | None = None  # sim time of the last GCS HEARTBEAT (None: never)
        self._battery_at_arming = BatteryWarning.NONE
        self._was_armed = False
        self._on_ground_since: float | None = None  # Land / Return armed on the ground: since when (s)
        self._position = PositionCheck()
        self._injections: list[Injection] = []  # accepted, not yet relayed to the simulator

    @property
    def config(self) -> CommanderConfig:
        return self._config

    @config.setter
    def config(self, config: CommanderConfig) -> None:
        self._config = config
        self.stack.configure_commander(config)

    # --- state for telemetry ----------------------------------------------------------------
    @property
    def armed(self) -> bool:
        return self.stack.arming.armed

    @property
    def armable(self) -> bool:
        """Disarmed and the preflight check passes (SYS_STATUS PREARM_CHECK): estimator ready and
        healthy, the global position valid (as of the last step)."""
        return not self.armed and self.stack.estimator_problem() is None and self._position.valid

    @property
    def system_status(self) -> int:
        """HEARTBEAT's MAV_STATE, as PX4's HEARTBEAT stream: FLIGHT_TERMINATION once terminated;
        armed: EMERGENCY after an actuator failure, CRITICAL with a failsafe action in force (Hold
        and above), else ACTIVE; STANDBY disarmed."""
        if self.terminated:
            return M.MAV_STATE_FLIGHT_TERMINATION
        if not self.armed:
            return M.MAV_STATE_STANDBY
        if self.actuator_check is not None and self.actuator_check.failed:
            return M.MAV_STATE_EMERGENCY
        return M.MAV_STATE_CRITICAL if self._policy.active >= Action.HOLD else M.MAV_STATE_ACTIVE

    @property
    def landed_state(self) -> int:
        """MAV_LANDED_STATE."""
        a = self.stack.arming
        if a.phase in (Phase.DISARMED, Phase.ARMED) or a.touched_down:
            return M.MAV_LANDED_STATE_ON_GROUND
        if a.phase is Phase.LANDING:
            return M.MAV_LANDED_STATE_LANDING
        return M.MAV_LANDED_STATE_TAKEOFF if self.navigator.taking_off else M.MAV_LANDED_STATE_IN_AIR

    def events(self) -> list[Event]:
        """What the commander and the navigator did since the last call (``Events``)."""
        return self._events.drain()

    # --- commands ---------------------------------------------------------------------------
    def arm(self, t: float, force: bool = False) -> Result:
        """ARM_DISARM p1 = 1: needs the preflight check (estimator ready and healthy, a valid
        global position; forced too, as PX4) and, unless forced, the vehicle on the ground. The
        mode starts; one that cannot fly now (Land, Return, Mission without items, Offboard
        without setpoints) gives way to Hold (a forced arm in the air holds there)."""
        if self.armed:
            return M.MAV_RESULT_ACCEPTED, ""
        if self.terminated:
            return M.MAV_RESULT_DENIED, f"Arming denied: {TERMINATED}"
        problem = self.stack.estimator_problem() or (None if self._position_valid(t) else NO_POSITION)
        if problem is None and self.config.datalink_loss_action and self._gcs_lost(t):
            problem = NO_GCS  # PX4: a data link failsafe configured and no link
        if problem is not None:
            return M.MAV_RESULT_TEMPORARILY_REJECTED, f"Arming denied: {problem}"
        ok, why = self.stack.arm(t, force)
        if not ok:
            return M.MAV_RESULT_DENIED, f"Arming denied: {why}"
        self.navigator.home = self.navigator.geodetic(self.stack.q[:3])
        self._battery_at_arming = self.battery.warning if self.battery is not None else BatteryWarning.NONE
        self._sync()
        mode = self.mode
        flies = mode not in (Mode.LAND, Mode.RETURN) and self._unavailable(mode, t) is None
        self._switch(t, mode if flies else Mode.HOLD)
        return M.MAV_RESULT_ACCEPTED, ""

    def disarm(self, force: bool = False) -> Result:
        """ARM_DISARM p1 = 0: on the ground only, unless forced."""
        if not self.armed:
            return M.MAV_RESULT_ACCEPTED, ""
        a = self.stack.arming
        if not (force or a.phase is Phase.ARMED or a.touched_down or self.stack.on_ground):
            return M.MAV_RESULT_DENIED, "Disarming denied: not landed"
        self._disarm()
        return M.MAV_RESULT_ACCEPTED, ""

    def takeoff(self, t: float, alt_amsl_m: float = math.nan) -> Result:
        """NAV_TAKEOFF: Takeoff mode, climbing in place to alt_amsl_m (NaN or below home + 1 m:
        MIS_TAKEOFF_ALT above home), then Hold. Disarmed, as PX4: arming next starts the climb
        (QGroundControl's order)."""
        if self.stack.arming.touched_down:
            return M.MAV_RESULT_TEMPORARILY_REJECTED, "Takeoff denied: landing"
        if not self._position_valid(t):
            return M.MAV_RESULT_TEMPORARILY_REJECTED, f"Takeoff denied: {NO_POSITION}"
        self.navigator.takeoff.alt_amsl_m = alt_amsl_m
        self._user_switch(t, Mode.TAKEOFF)
        return M.MAV_RESULT_ACCEPTED, ""

    def land(self, t: float) -> Result:
        """NAV_LAND: land where the vehicle is (without a valid position: Descend), disarm
        COM_DISARM_LAND s after touchdown."""
        self._user_switch(t, Mode.LAND)
        return M.MAV_RESULT_ACCEPTED, ""

    def rtl(self, t: float) -> Result:
        """NAV_RETURN_TO_LAUNCH: climb to RTL_RETURN_ALT above home if lower, fly home, land."""
        if not self._position_valid(t):
            return M.MAV_RESULT_TEMPORARILY_REJECTED, f"Return denied: {NO_POSITION}"
        self._user_switch(t, Mode.RETURN)
        return M.MAV_RESULT_ACCEPTED, ""

    def set_mode(self, t: float, mode: Mode) -> Result:
        """DO_SET_MODE to a PX4 custom mode; the same mode again changes nothing."""
        if mode is self.mode:
            return M.MAV_RESULT_ACCEPTED, ""
        if (refused := self._unavailable(mode, t)) is not None:
            return refused
        if mode is Mode.TAKEOFF:
            return self.takeoff(t)
        self._user_switch(t, mode)
        return M.MAV_RESULT_ACCEPTED, ""

    def mission_start(self, t: float, first_seq: int = 0) -> Result:
        """MISSION_START: Mission mode from item first_seq, and arm."""
        if not self.navigator.items:
            return M.MAV_RESULT_DENIED, "Mission start denied: no mission"
        if not 0 <= first_seq < len(self.navigator.items):
            return M.MAV_RESULT_DENIED, f"Mission start denied: no item {first_seq}"
        if not self._position_valid(t):
            return M.MAV_RESULT_TEMPORARILY_REJECTED, f"Mission start denied: {NO_POSITION}"
        self.navigator.start_mission(first_seq)
        self._user_switch(t, Mode.MISSION)
        return (M.MAV_RESULT_ACCEPTED, "") if self.armed else self.arm(t)

    def reposition(self, t: float, lat_deg: float, lon_deg: float, alt_amsl_m: float,
                   yaw_rad: float = math.nan, speed_mps: float = math.nan) -> Result:
        """DO_REPOSITION (goto): Hold, flying to the point (``Reposition``); denied if it leaves the geofence."""
        if self.armed and not self._position_valid(t):  # before take_over: a failsafe landing goes on
            return M.MAV_RESULT_TEMPORARILY_REJECTED, f"Reposition denied: {NO_POSITION}"
        if self.navigator.fence_refuses(lat_deg, lon_deg, alt_amsl_m):
            return M.MAV_RESULT_DENIED, "Reposition denied: outside geofence"
        if not self.armed or not self.stack.take_over():
            return M.MAV_RESULT_TEMPORARILY_REJECTED, "Reposition denied: not flying"
        self.navigator.loiter.reposition = Reposition(lat_deg, lon_deg, alt_amsl_m, yaw_rad, speed_mps)
        self._user_switch(t, Mode.HOLD)
        return M.MAV_RESULT_ACCEPTED, ""

    def orbit(self, t: float, radius_m: float, speed_mps: float, lat_deg: float, lon_deg: float,
              alt_amsl_m: float) -> Result:
        """DO_ORBIT (``Orbit``), |radius| at least ORBIT_MIN_RADIUS_M; Position mode."""
        if self.armed and not self._position_valid(t):  # before take_over: a failsafe landing goes on
            return M.MAV_RESULT_TEMPORARILY_REJECTED, f"Orbit denied: {NO_POSITION}"
        if not self.armed or not self.stack.take_over():
            return M.MAV_RESULT_TEMPORARILY_REJECTED, "Orbit denied: not flying"
        if not math.isfinite(radius_m) or abs(radius_m) < ORBIT_MIN_RADIUS_M:
            return M.MAV_RESULT_DENIED, f"Orbit denied: radius must be at least {ORBIT_MIN_RADIUS_M:g} m"
        self.navigator.orbit.request = Orbit(radius_m, speed_mps, lat_deg, lon_deg, alt_amsl_m)
        self._user_switch(t, Mode.POSITION)
        return M.MAV_RESULT_ACCEPTED, ""

    def set_home(self, use_current: bool, lat_deg: float = math.nan, lon_deg: float = math.nan,
                 alt_amsl_m: float = math.nan) -> Result:
        """DO_SET_HOME: here, or the given point (NaN keeps that coordinate of the current home)."""
        nav = self.navigator
        if use_current:
            nav.home = nav.geodetic(self.stack.q[:3])
        else:
            keep = lambda x, old: float(x) if math.isfinite(x) else old  # noqa: E731
            h = nav.home
            nav.home = Home(keep(lat_deg, h.lat_deg), keep(lon_deg, h.lon_deg), keep(alt_amsl_m, h.alt_m))
        return M.MAV_RESULT_ACCEPTED, ""

    def inject_failure(self, unit: int, type_: int, instance: int) -> Result:
        """INJECT_FAILURE: denied unless SYS_FAILURE_EN = 1; a failure the simulator does not apply
        (``coax_link.failures.check``) is UNSUPPORTED with the reason (never accepted and
        ignored, as PX4 does); else accepted, told ("Failure injected: gps off") and queued for
        the simulator (``take_injections``): the failure acts where the hardware is."""
        if not self.config.failure_injection:
            return M.MAV_RESULT_DENIED, FAILURE_DISABLED
        why = failures.check(unit, type_, instance)
        if why is not None:
            return M.MAV_RESULT_UNSUPPORTED, why
        self._injections.append((unit, type_, instance))
        self._events.say(f"Failure injected: {failures.describe(unit, type_, instance)}", M.MAV_SEVERITY_WARNING)
        return M.MAV_RESULT_ACCEPTED, ""

    def take_injections(self) -> list[Injection]:
        """The failures accepted since the last call, in order, for the simulator to apply."""
        out, self._injections = self._injections, []
        return out

    def set_mission(self, items: Sequence[MissionItemInt]) -> None:
        """An accepted mission upload (``Navigator.set_mission``); an empty one leaves Mission for Hold."""
        nav = self.navigator
        nav.set_mission(items)
        if self.mode is Mode.MISSION and not nav.items:
            self._switch(nav.t, Mode.HOLD)
        self._follow(nav.t)

    def step(self, t: float) -> np.ndarray:
        """The command [tau_p, tau_r, w1, w2] for the period starting at t: the position check,
        failsafes, the on-ground disarm of a Land, the navigator's step (and its handover), the
        flight stack."""
        self._position_valid(t)
        self._failsafes(t)
        since = self._on_ground_since
        if since is not None and 0.0 <= self.config.disarm_after_land_s <= t - since:
            self._disarm()
        self.navigator.step(t)
        self._follow(t)
        phase = self.stack.phase
        u = self.stack.step(t)
        if self.actuator_check is not None and self.armed:  # the estimate at t after the last command
            est = self.stack.estimator
            self.actuator_check.update(t, self.stack.q, self.stack.qd, self._u_prev,
                                       measured=est is None or est.ekf.imu_fresh(),
                                       velocity_aided=est is None or est.ekf.since_fused("gps") <= VELOCITY_AIDED_S)
        self._u_prev = u
        if phase is not Phase.DISARMED and not self.armed:
            if self.stack.fallback is not None:
                self._events.say(f"Failsafe: {self.stack.fallback}: disarmed", M.MAV_SEVERITY_CRITICAL)
            else:
                self._events.say("Disarmed: no takeoff" if phase is Phase.ARMED else "Landed: disarmed",
                                 M.MAV_SEVERITY_INFO)
        self._sync()
        return u

    # --- decisions --------------------------------------------------------------------------
    def gcs_heartbeat(self, t: float) -> None:
        """A HEARTBEAT from a ground station (MAV_TYPE_GCS, any link) at sim time t."""
        self._gcs_heard = t

    def simulator_link(self, lost: bool) -> None:
        """The simulator link is lost (no HIL_SENSOR: no step runs until it is back) or back; for
        ``failsafe_flags`` and SYS_STATUS (``autopilot.app.hil_client`` tells the ground station)."""
        self.simulator_link_lost = lost
        self.failsafe_flags = dataclasses.replace(self.failsafe_flags, simulator_link_lost=lost)

    def _gcs_lost(self, t: float) -> bool:
        """No GCS HEARTBEAT for more than COM_DL_LOSS_T; never before the first one (PX4)."""
        return self._gcs_heard is not None and t - self._gcs_heard > self.config.datalink_loss_s

    def _failsafes(self, t: float) -> None:
        """This step's failsafe flags and, armed, the policy's decision: said, then acted on."""
        flags, requests = self._conditions(t)
        self.failsafe_flags = flags
        if not self.armed:
            self._policy.reset()
            return
        flying = {Mode.RETURN: Action.RETURN, Mode.LAND: Action.DESCEND if self.descending else Action.LAND}
        decision = self._policy.update(t, requests, self.config.fail_action_s, self._position.valid,
                                       flying.get(self.mode, Action.NONE))
        for severity, text in decision.texts:
            self._events.say(text, severity)
        if "gcs" in decision.cleared:
            self._events.say(GCS_REGAINED, M.MAV_SEVERITY_INFO)
        if decision.action is not None:
            self._act(t, decision.action)

    def _conditions(self, t: float) -> tuple[FailsafeFlags, list[Request]]:
        """What the failsafes see at t, and the requests of the active conditions in precedence
        order (armed only; the first of equally severe ones is the one told)."""
        stack, c, critical = self.stack, self.config, M.MAV_SEVERITY_CRITICAL
        armed = self.armed
        requests: list[Request] = []

        def ask(cause: str, action: Action, why: str, severity: int = M.MAV_SEVERITY_WARNING,
                hold_first: bool = False, verb: str | None = None) -> None:
            if armed and action is not Action.NONE:
                requests.append(Request(cause, action, why, severity, hold_first, verb))

        fallback, fault = stack.fallback, stack.estimator_fault
        if fallback is not None:
            ask("fallback", Action.DESCEND, fallback, critical, verb="descending")
        if fault is not None:
            ask("ekf", Action.DESCEND, f"EKF {fault}", critical)
        if not self._position.valid:
            ask("position", Action.DESCEND, NO_POSITION, critical)
        offboard_lost = (self.mode is Mode.OFFBOARD
                         and self.navigator.offboard.setpoint_age(t) > c.offboard_loss_s)
        if offboard_lost:
            ask("offboard", Action.HOLD, "offboard setpoints lost")
        gcs_lost = self._gcs_lost(t)
        if gcs_lost:  # PX4 ignores it while landing
            action = Action.WARN if self.mode is Mode.LAND else datalink_action(c.datalink_loss_action)
            ask("gcs", action, NO_GCS, critical if action > Action.WARN else M.MAV_SEVERITY_WARNING, hold_first=True)
        check = self.actuator_check
        failed = () if check is None else check.failed
        for f in failed:  # one rotor cannot fly this vehicle (docs/failures.md)
            action = Action.TERMINATE if check is not None and check.config.terminates(f.kind) else Action.LAND
            ask(f"{f.kind} {f.instance}", action, f.text, critical)
        breach = self.navigator.geofence_breach() if armed else None
        if breach is not None:
            action = geofence_action(self.navigator.geofence.config.action)
            ask("geofence", action, breach, critical if action > Action.WARN else M.MAV_SEVERITY_WARNING,
                hold_first=True)
        warning, battery_silent = BatteryWarning.NONE, False
        if self.battery is not None:
            warning, b = self.battery.warning, self.battery.estimate
            battery_silent = b is None or t - b.t > BATTERY_TIMEOUT_S
            if warning is not BatteryWarning.NONE and b is not None:
                level, severity = BATTERY_LEVELS[warning]
                worse = warning > self._battery_at_arming  # PX4: no action for a level armed with
                action = battery_action(c.low_battery_action, warning) if worse else Action.WARN
                ask(f"battery {level}", action, f"battery {level} ({100 * b.remaining:.0f} %)", severity,
                    hold_first=True)
            if battery_silent:
                ask("battery telemetry", Action.WARN, "no battery telemetry")
        est = stack.estimator
        dropped = est.sensor_failures if est is not None else ()
        flags = FailsafeFlags(
            gcs_connection_lost=gcs_lost, global_position_invalid=not self._position.valid,
            battery_warning=int(warning), battery_unhealthy=battery_silent, geofence_breached=breach is not None,
            fd_motor_failure=any(f.kind == "motor" for f in failed),
            fd_servo_failure=any(f.kind == "servo" for f in failed),
            estimator_fault=fault is not None, flight_stack_fallback=fallback is not None,
            offboard_control_signal_lost=offboard_lost, mag_unhealthy="mag" in dropped,
            baro_unhealthy="baro" in dropped, gps_unhealthy="gps" in dropped,
            simulator_link_lost=self.simulator_link_lost)
        return flags, requests

    def _act(self, t: float, action: Action) -> None:
        """Carry out the policy's action: a mode switch (Hold, Return and Land without a valid
        position fall back to Descend, as PX4's), a forced disarm (Lockdown) or a termination."""
        if action is Action.TERMINATE:
            self.terminated = True
            self._disarm()
        elif action is Action.LOCKDOWN:
            self._disarm()
        elif action is Action.DESCEND or not self._position.valid:
            self._switch(t, Mode.LAND, descend=True)
        else:
            self._switch(t, FAILSAFE_MODES[action])

    @property
    def position_valid(self) -> bool:
        """The global position check's verdict at the last step (no new check)."""
        return self._position.valid

    def _position_valid(self, t: float) -> bool:
        """The global position check at t (``PositionCheck`` on the stack's position quality and
        COM_POS_FS_EPH)."""
        return self._position.update(t, *self.stack.position_quality(), self.config.pos_fs_eph_m)

    def _user_switch(self, t: float, mode: Mode) -> None:
        """A mode the user chose: the failsafe in force gives way (PX4's user takeover)."""
        self._policy.takeover()
        self._switch(t, mode)

    def _switch(self, t: float, mode: Mode, descend: bool = False) -> None:
        """Make ``mode`` the vehicle's mode and, armed, (re)start it in the navigator; Land is
        flown as Descend when asked or without a valid position. Land or Return armed on the
        ground (no takeoff) has nothing to fly: disarm COM_DISARM_LAND s later."""
        if mode is not self.mode:
            self.mode = mode
            self._events.emit("mode", mode)
        self.descending = mode is Mode.LAND and (descend or not self._position.valid)
        grounded = self.armed and mode in (Mode.LAND, Mode.RETURN) and self.stack.phase is Phase.ARMED
        self._on_ground_since = t if grounded else None
        if self.armed:
            self.navigator.activate(mode, t, self.descending)
            self._follow(t)

    def _follow(self, t: float) -> None:
        """Switch to the mode the active one hands over to, if it is done."""
        nxt = self.navigator.handover
        if nxt is not None:
            self._switch(t, nxt)

    def _disarm(self) -> None:
        self.stack.arming.disarm()
        self._sync()

    def _sync(self) -> None:
        """Report an arming change; a disarm ends the active mode."""
        if self.armed == self._was_armed:
            return
        self._was_armed = self.armed
        self._events.emit("armed", self.armed)
        if not self.armed:
            self.navigator.deactivate()
            self._on_ground_since = None

    def _unavailable(self, mode: Mode, t: float) -> Result | None:
        """Why ``mode`` cannot start at t (None: it can): a POSITION_MODES mode needs a valid
        global position, Mission a mission, Offboard a setpoint at most OFFBOARD_FRESH_S old."""
        if mode in POSITION_MODES and not self._position_valid(t):
            return M.MAV_RESULT_TEMPORARILY_REJECTED, f"{mode.label} denied: {NO_POSITION}"
        if mode is Mode.MISSION and not self.navigator.items:
            return M.MAV_RESULT_DENIED, "Mission denied: no mission"
        if mode is Mode.OFFBOARD and self.navigator.offboard.setpoint_age(t) > OFFBOARD_FRESH_S:
            return M.MAV_RESULT_TEMPORARILY_REJECTED, "Offboard denied: no recent setpoint"
        return None
