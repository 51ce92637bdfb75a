"""Position with a DO_ORBIT: fly to the circle, then around it (reported as Position, as PX4's
orbit); without an orbit, Position holds where the vehicle is (no RC: the same as Hold)."""
from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from autopilot.flight.trajectories import FlatSamples, Helix, TimeTrajectory
from autopilot.navigator.mission_block import MissionBlock

ORBIT_ACCEL = 1.0  # m/s^2, the orbit speed is limited to sqrt(this * radius)


@dataclass(frozen=True)
class Orbit:
    """About the centre (deg, m AMSL; NaN: the current position / altitude), radius_m > 0
    clockwise, < 0 counter-clockwise, at speed_mps (NaN: MPC_XY_CRUISE)."""
    radius_m: float
    speed_mps: float
    lat_deg: float
    lon_deg: float
    alt_amsl_m: float


@dataclass(frozen=True, eq=False)
class _Mirrored(TimeTrajectory):
    """A helix reflected across the line y = y0 (W): a counter-clockwise circle flown clockwise."""
    traj: Helix
    y0: float

    @property
    def duration(self) -> float:
        return self.traj.duration

    @property
    def tracking_start(self) -> float:
        return self.traj.tracking_start

    def sample(self, ts: ArrayLike) -> FlatSamples:
        s = self.traj.sample(ts)
        d = np.array(s.derivs)
        d[:, :, 1] *= -1.0
        d[:, 0, 1] += 2.0 * self.y0
        return FlatSamples(d, s.yaw)


class OrbitMode(MissionBlock):
    """``request``: the orbit flown at the next activation (then cleared); None: hold here."""

    request: Orbit | None = None

    def job(self) -> Iterator[None]:
        o, self.request = self.request, None
        if o is None:
            self.hold()
            return iter(())
        speed = o.speed_mps if math.isfinite(o.speed_mps) and o.speed_mps > 0 else self.nav.config.cruise_mps
        speed = min(abs(speed), math.sqrt(ORBIT_ACCEL * abs(o.radius_m)))
        return self._circle(self.nav.local(o.lat_deg, o.lon_deg, o.alt_amsl_m), o.radius_m, speed)

    def _circle(self, center: np.ndarray, radius_m: float, speed: float) -> Iterator[None]:
        nav = self.nav
        here = self.reference()
        c = np.where(np.isnan(center), here.pos, center)
        d = here.pos[:2] - c[:2]
        r = abs(radius_m)
        out = d / np.linalg.norm(d) if np.linalg.norm(d) > 1e-6 else np.array([1.0, 0.0])
        start = np.array([*(c[:2] + r * out), c[2]])
        yield from self.goto(start)
        cw = radius_m > 0
        mirror = lambda p: np.array([p[0], 2 * c[1] - p[1], p[2]]) if cw else p  # noqa: E731
        helix = Helix(center=mirror(c), radius=r, period=2 * math.pi * r / speed, climb_rate=0.0, t_start=nav.t,
                      start_pos=mirror(start), yaw=self.reference().yaw, t_end=math.inf)
        nav.stack.plan.replace(nav.t, _Mirrored(helix, float(c[1])) if cw else helix)
