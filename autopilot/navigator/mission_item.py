"""A mission, fence or rally item as the MAVLink mission protocol carries it (MISSION_ITEM_INT
fields, unscaled). Stored as received; ``autopilot.commander.vehicle`` turns mission items into a plan."""
from __future__ import annotations

from dataclasses import dataclass

MISSION, FENCE, RALLY = 0, 1, 2  # MAV_MISSION_TYPE


@dataclass(frozen=True)
class MissionItem:
    seq: int
    frame: int  # MAV_FRAME
    command: int  # MAV_CMD
    param1: float = 0.0
    param2: float = 0.0
    param3: float = 0.0
    param4: float = 0.0
    x: int = 0  # latitude, degE7 (global frames) or local x
    y: int = 0  # longitude, degE7
    z: float = 0.0  # altitude, m (relative or AMSL by frame)
    current: int = 0
    autocontinue: int = 1
    mission_type: int = MISSION

    @property
    def lat_deg(self) -> float:
        return self.x * 1e-7

    @property
    def lon_deg(self) -> float:
        return self.y * 1e-7
