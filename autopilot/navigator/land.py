"""Land (AUTO.LAND): land where the vehicle is."""
from __future__ import annotations

from collections.abc import Iterator

from autopilot.navigator.mission_block import MissionBlock


class LandMode(MissionBlock):
    def job(self) -> Iterator[None]:
        return self.land_here()
