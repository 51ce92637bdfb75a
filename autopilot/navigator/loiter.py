"""Hold (AUTO.LOITER): stop where the reference is and hover, or fly to a DO_REPOSITION point and
hover there."""
from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass

from autopilot.navigator.mission_block import MissionBlock, yaw_from_ned


@dataclass(frozen=True)
class Reposition:
    """A goto in WGS84 (deg, m AMSL; NaN keeps that coordinate), turning to yaw_rad (MAVLink
    heading: from north, clockwise; NaN keeps it) at speed_mps (NaN: the cruise speed)."""
    lat_deg: float
    lon_deg: float
    alt_amsl_m: float
    yaw_rad: float = math.nan
    speed_mps: float = math.nan


class LoiterMode(MissionBlock):
    """``reposition``: flown at the next activation (then cleared); None: hold here."""

    reposition: Reposition | None = None

    def job(self) -> Iterator[None]:
        r, self.reposition = self.reposition, None
        if r is None:
            self.hold()
            return iter(())
        yaw = yaw_from_ned(r.yaw_rad) if math.isfinite(r.yaw_rad) else None
        speed = r.speed_mps if math.isfinite(r.speed_mps) and r.speed_mps > 0 else None
        return self.goto(self.nav.local(r.lat_deg, r.lon_deg, r.alt_amsl_m), yaw, speed=speed)
