"""Commander (minimal, for in-process flights): arming, flight phases, land detection and
auto-disarm. Times are simulation seconds; no clocks."""
from __future__ import annotations

from dataclasses import dataclass
from enum import Enum


class Phase(Enum):
    DISARMED = "disarmed"
    ARMED = "armed"  # on the ground, waiting for a takeoff
    FLYING = "flying"  # following the navigator's plan
    LANDING = "landing"


@dataclass(frozen=True)
class CommanderConfig:
    land_speed: float = 0.4  # descent speed of a landing, m/s
    disarm_after_land_s: float = 2.0  # PX4 COM_DISARM_LAND; < 0: never
    disarm_preflight_s: float = 0.0  # PX4 COM_DISARM_PRFLT: armed without a takeoff; <= 0: never
    landed_height_m: float = 0.03  # above the resting height, counts as on the ground
    landed_speed: float = 0.05  # m/s, below which the vehicle counts as at rest
    # disarmed (rotors stopped) the vehicle can only be on the ground unless dropped: the check
    # then only has to catch that, and must not trip on the EKF's few-cm height noise
    disarmed_height_m: float = 0.3
    disarmed_speed: float = 0.3  # m/s


class Commander:
    """Phases DISARMED -> ARMED -> FLYING -> LANDING -> DISARMED, with a land detector.

    ``disarm_after_land_s`` and ``disarm_preflight_s`` start from the config and may be changed
    at any time (a parameter set)."""

    def __init__(self, rest_height_m: float, config: CommanderConfig = CommanderConfig()):
        self.config = config
        self.rest_height = rest_height_m
        self.phase = Phase.DISARMED
        self.disarm_after_land_s = config.disarm_after_land_s
        self.disarm_preflight_s = config.disarm_preflight_s
        self._landed_since: float | None = None
        self._armed_at = 0.0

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

    def on_ground(self, z: float, speed: float) -> bool:
        """Land detector: within a few cm of the resting height and at rest (disarmed: near the
        ground and nearly still)."""
        c = self.config
        if self.phase is Phase.DISARMED:
            return z < self.rest_height + c.disarmed_height_m and speed < c.disarmed_speed
        return z < self.rest_height + c.landed_height_m and speed < c.landed_speed

    def update(self, t: float, z: float, speed: float) -> None:
        """Auto-disarm disarm_after_land_s after touchdown during a landing, and
        disarm_preflight_s after arming if the vehicle has not taken off."""
        if self.phase is Phase.ARMED:
            if 0.0 < self.disarm_preflight_s <= t - self._armed_at:
                self.disarm()
            return
        if self.phase is not Phase.LANDING:
            return
        if self.touched_down or self.on_ground(z, speed):
            if self._landed_since is None:
                self._landed_since = t
            if 0.0 <= self.disarm_after_land_s <= t - self._landed_since:
                self.disarm()
