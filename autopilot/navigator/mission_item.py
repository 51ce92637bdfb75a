"""A mission, fence or rally item as the MAVLink mission protocol carries it (MISSION_ITEM_INT
fields, unscaled). Stored as received; ``autopilot.navigator.mission`` flies mission items."""
from __future__ import annotations

from dataclasses import dataclass

from pymavlink.dialects.v20 import common as mavlink

M = mavlink
MISSION, FENCE, RALLY = M.MAV_MISSION_TYPE_MISSION, M.MAV_MISSION_TYPE_FENCE, M.MAV_MISSION_TYPE_RALLY
# Altitudes relative to home (terrain frames too: the ground is flat), and AMSL.
RELATIVE_FRAMES = (M.MAV_FRAME_GLOBAL_RELATIVE_ALT, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                   M.MAV_FRAME_GLOBAL_TERRAIN_ALT, M.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT)
AMSL_FRAMES = (M.MAV_FRAME_GLOBAL, M.MAV_FRAME_GLOBAL_INT)


@dataclass(frozen=True)
class MissionItemInt:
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
