"""Offboard: follow a client's SET_POSITION_TARGET_LOCAL_NED setpoints through a smooth tracker.
The mode only reports how old its setpoint is (``setpoint_age``); losing them is the commander's
failsafe (COM_OF_LOSS_T)."""
from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from autopilot.commander.arming import Phase
from autopilot.flight.setpoints import SetpointTracker
from autopilot.navigator.mission_block import MissionBlock, yaw_from_ned
from coax_model import frames

if TYPE_CHECKING:
    from autopilot.navigator.navigator import Navigator

OFFBOARD_CLIMB = 0.2  # m above the vehicle, or m/s up: an offboard setpoint that takes off


@dataclass(frozen=True)
class Setpoint:
    """An offboard setpoint in W (None: ignored by the type_mask), received at t (s)."""
    t: float
    pos: np.ndarray | None
    vel: np.ndarray | None
    acc: np.ndarray | None
    yaw: float | None


class OffboardMode(MissionBlock):
    def __init__(self, nav: Navigator) -> None:
        super().__init__(nav)
        self.setpoint: Setpoint | None = None

    def set_setpoint(self, t: float, pos_ned: np.ndarray | None = None, vel_ned: np.ndarray | None = None,
                     acc_ned: np.ndarray | None = None, yaw_rad: float | None = None) -> None:
        """SET_POSITION_TARGET_LOCAL_NED at t: NED about the origin (m, m/s, m/s^2), MAVLink heading
        (rad); None = ignored by the type_mask."""
        w = lambda v: None if v is None else frames.ned_to_enu(np.asarray(v, dtype=float))  # noqa: E731
        yaw = None if yaw_rad is None or not math.isfinite(yaw_rad) else yaw_from_ned(yaw_rad)
        self.setpoint = Setpoint(t, w(pos_ned), w(vel_ned), w(acc_ned), yaw)

    def setpoint_age(self, t: float) -> float:
        """Seconds since the last setpoint (inf: none yet)."""
        return math.inf if self.setpoint is None else t - self.setpoint.t

    def job(self) -> Iterator[None]:
        nav = self.nav
        stack, c = nav.stack, nav.config
        stack.take_over()
        tracker: SetpointTracker | None = None
        while (sp := self.setpoint) is not None:
            if stack.phase is Phase.ARMED and self._wants_climb(sp):
                stack.arming.takeoff()
            if stack.phase is Phase.FLYING:
                if tracker is None:
                    tracker = SetpointTracker(self.reference(), nav.t, stack.controller.dt)
                    stack.plan.replace(nav.t, tracker)
                tracker.set_target(sp.pos, sp.vel, sp.acc, sp.yaw, c.xy_vel_max_mps, c.climb_max_mps,
                                   c.descent_max_mps)
            yield

    def _wants_climb(self, sp: Setpoint) -> bool:
        z = self.nav.stack.q[2]
        return ((sp.pos is not None and sp.pos[2] > z + OFFBOARD_CLIMB)
                or (sp.pos is None and sp.vel is not None and sp.vel[2] > OFFBOARD_CLIMB)
                or (sp.pos is None and sp.vel is None and sp.acc is not None and sp.acc[2] > OFFBOARD_CLIMB))
