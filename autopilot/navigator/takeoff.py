"""Takeoff (AUTO.TAKEOFF): climb in place to the takeoff altitude, then hand over to Hold."""
from __future__ import annotations

import math
from collections.abc import Iterator

from autopilot.commander.modes import Mode
from autopilot.navigator.mission_block import MissionBlock


class TakeoffMode(MissionBlock):
    """``alt_amsl_m``: the altitude of the takeoff the commander accepted (m AMSL; NaN or below
    home + 1 m: MIS_TAKEOFF_ALT above home)."""

    alt_amsl_m = math.nan

    def job(self) -> Iterator[None]:
        yield from self.climb(self.takeoff_z(self.alt_amsl_m))
        self.handover = Mode.HOLD
