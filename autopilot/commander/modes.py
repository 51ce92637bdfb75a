"""PX4 flight modes and their custom_mode encoding (main << 16 | sub << 24).

Source: PX4 ``src/modules/commander/px4_custom_mode.h`` (docs/px4-reference.md#custom-modes).
"""
from __future__ import annotations

from enum import Enum

MAIN_POSCTL, MAIN_AUTO, MAIN_OFFBOARD = 3, 4, 6
SUB_TAKEOFF, SUB_LOITER, SUB_MISSION, SUB_RTL, SUB_LAND = 2, 3, 4, 5, 6


class Mode(Enum):
    """The modes this vehicle flies, valued (main, sub) as PX4 numbers them."""
    POSITION = (MAIN_POSCTL, 0)  # hold position (no RC: same as Hold)
    TAKEOFF = (MAIN_AUTO, SUB_TAKEOFF)
    HOLD = (MAIN_AUTO, SUB_LOITER)  # AUTO.LOITER
    MISSION = (MAIN_AUTO, SUB_MISSION)
    RETURN = (MAIN_AUTO, SUB_RTL)
    LAND = (MAIN_AUTO, SUB_LAND)
    OFFBOARD = (MAIN_OFFBOARD, 0)

    @property
    def custom_mode(self) -> int:
        main, sub = self.value
        return main << 16 | sub << 24

    @property
    def label(self) -> str:
        """The name QGroundControl shows."""
        return {"RETURN": "Return"}.get(self.name, self.name.title())

    @classmethod
    def from_main_sub(cls, main: int, sub: int) -> Mode | None:
        """The mode for PX4's (main, sub) numbers, None if this vehicle has none. AUTO with sub 0
        means Mission, as PX4 reads it."""
        if main == MAIN_AUTO and sub == 0:
            sub = SUB_MISSION
        if main in (MAIN_POSCTL, MAIN_OFFBOARD):
            sub = 0
        for m in cls:
            if m.value == (main, sub):
                return m
        return None

    @classmethod
    def from_custom_mode(cls, custom_mode: int) -> Mode | None:
        return cls.from_main_sub((custom_mode >> 16) & 0xFF, (custom_mode >> 24) & 0xFF)
