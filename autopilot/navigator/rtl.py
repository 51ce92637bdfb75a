"""Return (AUTO.RTL): climb to RTL_RETURN_ALT above home if lower, fly home at that height, land."""
from __future__ import annotations

import math
from collections.abc import Iterator

from autopilot.navigator.mission_block import MissionBlock


class ReturnMode(MissionBlock):
    def job(self) -> Iterator[None]:
        nav = self.nav
        if nav.stack.take_over():
            h = nav.home
            home = nav.local(h.lat_deg, h.lon_deg, h.alt_m)
            z = max(self.reference().pos[2], home[2] + nav.config.return_alt_m)
            yield from self.goto([math.nan, math.nan, z])
            yield from self.goto([home[0], home[1], math.nan])
        yield from self.land_here()
