"""The arming state machine: phases DISARMED -> ARMED -> FLYING -> LANDING -> DISARMED, and the
auto-disarms (COM_DISARM_PRFLT after arming without a takeoff, COM_DISARM_LAND after a
touchdown: of a landing, or detected while flying in any mode). Times are simulation seconds;
no clocks."""
from __future__ import annotations

from enum import Enum

from autopilot.commander.config import CommanderConfig


class Phase(Enum):
    DISARMED = "disarmed"
    ARMED = "armed"  # on the ground, waiting for a takeoff
    FLYING = "flying"  # following the reference plan
    LANDING = "landing"


class ArmStateMachine:
    """The phase of one vehicle. ``config`` may be replaced at any time (a parameter set)."""

    def __init__(self, config: CommanderConfig = CommanderConfig()):
        self.config = config
        self.phase = Phase.DISARMED
        self._landed_since: float | None = None
        self._armed_at = 0.0
        self._airborne = False  # FLYING: the land detector has seen the vehicle off the ground
        self._contact_since: float | None = None  # FLYING: on the ground with low thrust since

    @property
    def armed(self) -> bool:
        return self.phase is not Phase.DISARMED

    def arm(self, t: float, on_ground: bool) -> tuple[bool, str]:
        """Arm if the preflight check passes (on the ground)."""
        if self.armed:
            return True, "already armed"
        if not on_ground:
            return False, "not on the ground"
        self.phase = Phase.ARMED
        self._armed_at = t
        return True, "armed"

    def disarm(self) -> None:
        self.phase = Phase.DISARMED
        self._landed_since = None

    def takeoff(self) -> bool:
        if self.phase is not Phase.ARMED:
            return False
        self.phase = Phase.FLYING
        self._airborne, self._contact_since = False, None
        return True

    def land(self) -> bool:
        if self.phase is not Phase.FLYING:
            return False
        self.phase = Phase.LANDING
        self._landed_since = None
        return True

    def resume(self) -> bool:
        """Abort a landing that has not touched down yet: back to FLYING."""
        if self.phase is not Phase.LANDING or self.touched_down:
            return False
        self.phase = Phase.FLYING
        return True

    @property
    def touched_down(self) -> bool:
        """During a landing: the land detector has fired (the rotors spool down)."""
        return self.phase is Phase.LANDING and self._landed_since is not None

    def update(self, t: float, landed: bool, low_thrust: bool = False) -> None:
        """The auto-disarms at t, from the land detector's verdict ``landed``: ``disarm_preflight_s``
        after arming without a takeoff; ``disarm_after_land_s`` after a touchdown. A landing
        touches down when the detector fires; flying in any other way, the vehicle has touched
        down once it was airborne and then sat landed with ``low_thrust`` (the commanded rotor
        speeds, PX4's LNDMC_LOW_T_THR) for ``landed_trigger_s`` (PX4's land detector)."""
        if self.phase is Phase.ARMED:
            if 0.0 < self.config.disarm_preflight_s <= t - self._armed_at:
                self.disarm()
            return
        if self.phase is Phase.FLYING:
            self._ground_contact(t, landed, low_thrust)
            return
        if self.phase is not Phase.LANDING:
            return
        if self.touched_down or landed:
            if self._landed_since is None:
                self._landed_since = t
            if 0.0 <= self.config.disarm_after_land_s <= t - self._landed_since:
                self.disarm()

    def _ground_contact(self, t: float, landed: bool, low_thrust: bool) -> None:
        """FLYING: a touchdown outside a landing (the phase becomes a touched-down LANDING)."""
        if not landed:
            self._airborne, self._contact_since = True, None
            return
        if not (self._airborne and low_thrust):
            self._contact_since = None
            return
        if self._contact_since is None:
            self._contact_since = t
        if t - self._contact_since >= self.config.landed_trigger_s:
            self.phase = Phase.LANDING
            self._landed_since = t
