"""The building blocks the modes fly with, as PX4's ``MissionBlock`` (src/modules/navigator/
mission_block.h): go to a point, climb or take off, land, hold, wait. Each ``Iterator`` block is
a generator to ``yield from`` inside a mode's job: it plans its leg from the current reference
(``ReferencePlan.go`` stops first, so no leg steps the reference) and yields once per step
until the leg is flown. Positions in W (m, z up), times in s.
"""
from __future__ import annotations

import math
from collections.abc import Iterator

import numpy as np
from numpy.typing import ArrayLike

from autopilot.commander.arming import Phase
from autopilot.flight.setpoints import at_rest
from autopilot.flight.trajectories import FlatOutput
from autopilot.navigator.mode import NavigatorMode
from coax_model import frames

ACCEL = 0.5  # m/s^2, peak acceleration of every leg and stop
MIN_TAKEOFF_M = 1.0  # a takeoff altitude below home + this means MIS_TAKEOFF_ALT


def yaw_from_ned(yaw_ned: float) -> float:
    """Paper yaw (rad, from east, counter-clockwise) of a MAVLink heading (rad, from north, clockwise)."""
    return frames.euler_paper_from_ned(0.0, 0.0, yaw_ned)[2]


class MissionBlock(NavigatorMode):
    """A navigator mode with the shared blocks."""

    def reference(self) -> FlatOutput:
        return self.nav.stack.plan.reference(self.nav.t)

    def speeds(self) -> tuple[float, float, float]:
        """Horizontal (DO_CHANGE_SPEED, else MPC_XY_CRUISE), up and down speed limits, m/s."""
        c = self.nav.config
        xy = self.nav.cruise if self.nav.cruise is not None else c.cruise_mps
        return xy, c.climb_max_mps, c.descent_max_mps

    def arrived(self, p: np.ndarray, radius: float) -> bool:
        """The reference rests at p and the vehicle is within radius (m) of it."""
        ref = self.reference()
        return (float(np.linalg.norm(ref.pos - p)) < 1e-6 and at_rest(ref)
                and float(np.linalg.norm(self.nav.stack.q[:3] - p)) <= radius)

    def hold(self) -> None:
        """Stop where the reference is and hover (nothing to do on the ground)."""
        if self.nav.stack.take_over():
            self.nav.stack.plan.stop(self.nav.t, ACCEL)

    def goto(self, target: ArrayLike, yaw: float | None = None, radius: float | None = None,
             speed: float | None = None) -> Iterator[None]:
        """Fly to target (NaN: keep that coordinate), turning to yaw (rad, paper frame; None keeps
        it), at speed (m/s; None: the cruise speed); done when the reference has arrived and the
        vehicle is within radius (m; None: NAV_ACC_RAD)."""
        nav = self.nav
        if not nav.stack.take_over():
            return
        xy, up, down = self.speeds()
        _, p1 = nav.stack.plan.go(nav.t, np.asarray(target, dtype=float), speed or xy, up, down, ACCEL, yaw)
        r = radius if radius is not None else nav.config.acceptance_radius_m
        while not self.arrived(p1, r):
            yield

    def climb(self, z: float) -> Iterator[None]:
        """Take off (armed on the ground) or climb in place to height z."""
        nav = self.nav
        stack = nav.stack
        if stack.phase is not Phase.ARMED:
            yield from self.goto([math.nan, math.nan, z])
            return
        q = stack.q
        target = np.array([q[0], q[1], z])
        nav.taking_off = True
        stack.takeoff(nav.t, z - q[2], nav.config.climb_max_mps)
        while not self.arrived(target, nav.config.acceptance_radius_m):
            yield
        nav.taking_off = False

    def land_here(self) -> Iterator[None]:
        """Land where the reference stops at MPC_LAND_SPEED; done at the touchdown (then the arming
        state machine disarms after COM_DISARM_LAND). Armed on the ground it has nothing to fly and
        waits (the commander disarms)."""
        stack = self.nav.stack
        if stack.take_over():
            stack.land(self.nav.t)
        while stack.arming.armed and not stack.arming.touched_down:
            yield

    def wait(self, seconds: float) -> Iterator[None]:
        t0 = self.nav.t
        while self.nav.t - t0 < seconds:
            yield

    def takeoff_z(self, alt_amsl_m: float) -> float:
        """Height (m, W) of a takeoff to alt_amsl_m (NaN or below home + MIN_TAKEOFF_M:
        MIS_TAKEOFF_ALT above home)."""
        h = self.nav.home
        if not math.isfinite(alt_amsl_m) or alt_amsl_m < h.alt_m + MIN_TAKEOFF_M:
            alt_amsl_m = h.alt_m + self.nav.config.takeoff_alt_m
        return float(self.nav.local(h.lat_deg, h.lon_deg, alt_amsl_m)[2])
