"""The commander's failsafe policy, as PX4's failsafe framework runs it
(docs/px4-reference.md#failsafe-framework): the conditions the commander watches
(``FailsafeFlags``, PX4's ``failsafe_flags`` topic), each active one asking for an ``Action``
(a ``Request``, the action its parameter names), and ``FailsafePolicy``, which decides once per
step what is done and said:

- A condition acts when it becomes active, or when it asks for more than it did (a battery that
  goes from low to critical); while it stays active it does not act again, so a user who changes
  the mode afterwards keeps it (PX4's user takeover). It is forgotten when it clears, and on
  disarming.
- The most severe action wins (Terminate > Lockdown > Descend > Land > Return > Hold > Warn); a
  condition that asks for no more than the action in force is only told.
- COM_FAIL_ACT_T: a Return or Land of a condition that allows it (``hold_first``: link loss,
  battery, geofence; not position loss, where Hold cannot fly) holds that long first; the user
  may change the mode meanwhile (the action is dropped), and a condition that clears meanwhile
  drops it too (the vehicle stays in Hold).
- Already returning, a Return is not restarted; already landing, neither Return nor Land are.

The policy switches no mode: the commander maps the action to a mode switch (and falls back,
as PX4 does, to Descend when the mode cannot fly without a position). Times are sim seconds.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from enum import IntEnum

from pymavlink.dialects.v20 import common as mavlink

from coax_link.wire import STATUSTEXT_LEN

M = mavlink


class Action(IntEnum):
    """PX4's failsafe actions (``FailsafeBase::Action``), ordered by severity."""
    NONE = 0
    WARN = 1  # tell, do nothing
    HOLD = 2
    RETURN = 3
    LAND = 4
    DESCEND = 5  # land without a position: level, straight down (reported as AUTO.LAND)
    LOCKDOWN = 6  # PX4's Disarm: motors off now (a forced disarm); the vehicle may be armed again
    TERMINATE = 7  # motors off, latched: no arming again until a new flight


VERB = {Action.HOLD: "holding", Action.RETURN: "returning", Action.LAND: "landing", Action.DESCEND: "landing",
        Action.LOCKDOWN: "lockdown", Action.TERMINATE: "flight terminated"}  # both: motors off


def failsafe_texts(why: str, what: str) -> list[str]:
    """"Failsafe: <why>: <what>"; too long for one STATUSTEXT (50 bytes), "Failsafe: <why>" and
    "Failsafe: <what>"."""
    text = f"Failsafe: {why}: {what}"
    return [text] if len(text.encode()) <= STATUSTEXT_LEN else [f"Failsafe: {why}", f"Failsafe: {what}"]


@dataclass(frozen=True)
class FailsafeFlags:
    """What the failsafes see at one step (PX4's ``failsafe_flags``; the ULog's
    ``failsafe_flags`` topic). True: the condition holds."""
    gcs_connection_lost: bool = False  # no GCS HEARTBEAT for COM_DL_LOSS_T (only after a first one)
    global_position_invalid: bool = False  # the commander's PositionCheck
    battery_warning: int = 0  # autopilot.flight.battery.BatteryWarning: 0 none, 1 low, 2 critical, 3 emergency
    battery_unhealthy: bool = False  # no battery telemetry
    geofence_breached: bool = False
    fd_motor_failure: bool = False
    fd_servo_failure: bool = False
    estimator_fault: bool = False  # the EKF cannot be trusted (EkfStateSource.fault)
    flight_stack_fallback: bool = False  # the stack's guarded blind descent flies
    offboard_control_signal_lost: bool = False  # Offboard with setpoints older than COM_OF_LOSS_T
    mag_unhealthy: bool = False  # the EKF's sensor health: it drops the sensor, no failsafe action
    baro_unhealthy: bool = False
    gps_unhealthy: bool = False
    simulator_link_lost: bool = False  # no HIL_SENSOR (autopilot.app.hil_client): reported only

    def values(self) -> list[int]:
        """The fields in order, as integers (the ULog row)."""
        return [int(v) for v in dataclasses.astuple(self)]


FLAG_NAMES = tuple(f.name for f in dataclasses.fields(FailsafeFlags))


@dataclass(frozen=True)
class Request:
    """One active condition at one step: ``cause`` names it (one latch per cause), ``action``
    is what its parameter asks for, ``why`` the condition as the user reads it ("GCS connection
    lost"), ``severity`` the STATUSTEXT's MAV_SEVERITY, ``hold_first`` whether
    COM_FAIL_ACT_T's Hold comes first, ``verb`` the action as said (default ``VERB``)."""
    cause: str
    action: Action
    why: str
    severity: int = M.MAV_SEVERITY_WARNING
    hold_first: bool = False
    verb: str | None = None

    def texts(self, hold_s: float = 0.0) -> list[tuple[int, str]]:
        """What is said when the request acts ((severity, text)): "Failsafe: <why>: <verb>" (after
        hold_s s of Hold: "Failsafe: <why>: <verb> in <hold_s> s"); a warning: the reason."""
        if self.action is Action.WARN:
            return [(self.severity, self.why[:1].upper() + self.why[1:])]
        verb = self.verb or VERB[self.action]
        what = f"{verb} in {hold_s:g} s" if hold_s > 0 else verb
        return [(self.severity, text) for text in failsafe_texts(self.why, what)]


@dataclass(frozen=True)
class Decision:
    """What one step of the policy decided: ``action`` to take now (None: nothing), ``texts`` to
    say ((MAV_SEVERITY, text), in order), ``cleared``: the causes that stopped holding."""
    action: Action | None = None
    texts: tuple[tuple[int, str], ...] = ()
    cleared: tuple[str, ...] = ()


@dataclass(frozen=True)
class _Pending:
    request: Request  # the delayed action's
    due: float  # s


class FailsafePolicy:
    """The failsafe state of one flight (see the module docstring). ``active``: the action in
    force (NONE: none, or the user has taken over since)."""

    def __init__(self) -> None:
        self._latched: dict[str, Action] = {}  # each active cause: the most it asked for
        self.active = Action.NONE
        self._pending: _Pending | None = None

    @property
    def delayed(self) -> Action | None:
        """The action waiting for COM_FAIL_ACT_T's hold to end, if any."""
        return None if self._pending is None else self._pending.request.action

    def takeover(self) -> None:
        """The user changed the mode: the action in force gives way and a delayed one is dropped
        (PX4's user takeover). Lockdown and Terminate have disarmed: nothing to take over."""
        if self.active < Action.LOCKDOWN:
            self.active, self._pending = Action.NONE, None

    def reset(self) -> None:
        """Disarmed: every condition is forgotten (PX4 clears its actions on disarming)."""
        self._latched.clear()
        self.active, self._pending = Action.NONE, None

    def update(self, t: float, requests: list[Request], hold_s: float, can_hold: bool,
               flying: Action = Action.NONE) -> Decision:
        """One step at t: the active conditions' requests (in order of precedence among equals),
        COM_FAIL_ACT_T (s), whether Hold can fly now, and ``flying``: RETURN while the vehicle
        is in Return, LAND while it lands (their failsafes are not restarted)."""
        causes = {r.cause for r in requests}
        cleared = tuple(c for c in self._latched if c not in causes)
        for c in cleared:
            del self._latched[c]
        pending = self._pending
        if pending is not None and pending.request.cause in cleared:
            self._pending = None  # the condition cleared during the hold: nothing more to do
        firing = [r for r in requests if r.action > self._latched.get(r.cause, Action.NONE)]
        for r in firing:
            self._latched[r.cause] = r.action
        texts = [st for r in firing if r.action is Action.WARN for st in r.texts()]
        acting = [r for r in firing if r.action > Action.WARN]
        top = max(acting, key=lambda r: r.action, default=None)  # the first of the most severe
        in_force = max(self.active, self.delayed or Action.NONE, flying)
        if top is not None and top.action > in_force:
            return self._act(t, top, hold_s, can_hold, texts, cleared)
        for r in acting:  # subsumed by the action in force: told only
            texts.append((r.severity, f"Failsafe: {r.why}"))
        pending = self._pending
        if pending is not None and t >= pending.due:
            self._pending, self.active = None, pending.request.action
            texts += pending.request.texts()
            return Decision(pending.request.action, tuple(texts), cleared)
        return Decision(None, tuple(texts), cleared)

    def _act(self, t: float, r: Request, hold_s: float, can_hold: bool, texts: list[tuple[int, str]],
             cleared: tuple[str, ...]) -> Decision:
        """The request acts: at once, or Hold first for hold_s."""
        if r.hold_first and hold_s > 0 and can_hold and r.action in (Action.RETURN, Action.LAND) \
                and self.active < Action.HOLD:
            self._pending, self.active = _Pending(r, t + hold_s), Action.HOLD
            texts += r.texts(hold_s)
            return Decision(Action.HOLD, tuple(texts), cleared)
        self._pending, self.active = None, r.action
        texts += r.texts()
        return Decision(r.action, tuple(texts), cleared)


# --- the parameters' actions (PX4's failsafe.cpp ``from*ActParam``) ----------------------------
def datalink_action(nav_dll_act: int) -> Action:
    """NAV_DLL_ACT: 1 Hold, 2 Return, 3 Land, 5 Terminate, 6 Lockdown; 0 (disabled) and 4 (not
    one of PX4's values) only warn."""
    return {1: Action.HOLD, 2: Action.RETURN, 3: Action.LAND, 5: Action.TERMINATE,
            6: Action.LOCKDOWN}.get(nav_dll_act, Action.WARN)


def battery_action(com_low_bat_act: int, warning: int) -> Action:
    """COM_LOW_BAT_ACT at a battery warning level (1 low, 2 critical, 3 emergency; BatteryWarning):
    low only warns; critical: 1 and 3 Return, 2 Land; emergency: 1 Return, 2 and 3 Land; 0 always
    warns."""
    if warning >= 3:
        return {1: Action.RETURN, 2: Action.LAND, 3: Action.LAND}.get(com_low_bat_act, Action.WARN)
    if warning == 2:
        return {1: Action.RETURN, 2: Action.LAND, 3: Action.RETURN}.get(com_low_bat_act, Action.WARN)
    return Action.WARN if warning == 1 else Action.NONE


def geofence_action(gf_action: int) -> Action:
    """GF_ACTION: 0 none, 1 warning, 2 Hold, 3 Return, 4 Terminate, 5 Land."""
    return {0: Action.NONE, 2: Action.HOLD, 3: Action.RETURN, 4: Action.TERMINATE,
            5: Action.LAND}.get(gf_action, Action.WARN)
