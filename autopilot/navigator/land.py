"""Land (AUTO.LAND): land where the vehicle is; and PX4's Descend, Land without a position."""
from __future__ import annotations

from collections.abc import Iterator

from autopilot.navigator.mission_block import MissionBlock


class LandMode(MissionBlock):
    def job(self) -> Iterator[None]:
        return self.land_here()


class DescendMode(MissionBlock):
    """Descend (PX4's NAVIGATION_STATE_DESCEND, reported as AUTO.LAND): straight down at
    MPC_LAND_SPEED, level, on the estimated height alone (``FlightStack.descend``); done at the
    touchdown. Armed on the ground it has nothing to fly and waits (the commander disarms)."""

    def job(self) -> Iterator[None]:
        stack = self.nav.stack
        stack.descend(self.nav.t)
        while stack.arming.armed and not stack.arming.touched_down:
            yield
