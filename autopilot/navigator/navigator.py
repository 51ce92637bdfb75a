"""The navigator: the mission, and the mode the commander made active, run once per step.

Frames: the flight stack flies in W (z up, x east, y north, origin ``origin`` on the ground);
commands and missions come in WGS84 (altitudes AMSL, or relative to ``home`` by MAV_FRAME),
offboard setpoints and the geofence in NED about ``origin`` (the frame of LOCAL_POSITION_NED). The commander
resets ``home`` to the vehicle's position on arming, as PX4 does. No sockets, no clocks: ``t``
is the sim time (s) of the last step or activation.
"""
from __future__ import annotations

import functools
import math
from collections.abc import Sequence

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

from autopilot.commander.arming import Phase
from autopilot.commander.events import Events
from autopilot.commander.modes import Mode
from autopilot.flight.stack import FlightStack
from autopilot.navigator.config import NavigatorConfig
from autopilot.navigator.feasibility import Waypoint, below_home, fence_refused, outside_fence, waypoints
from autopilot.navigator.geofence import Geofence, GeofenceConfig, GfAction
from autopilot.navigator.land import DescendMode, LandMode
from autopilot.navigator.loiter import LoiterMode
from autopilot.navigator.mission import MissionMode
from autopilot.navigator.mission_item import FENCE, MISSION, MissionItemInt
from autopilot.navigator.mode import NavigatorMode
from autopilot.navigator.offboard import OffboardMode
from autopilot.navigator.orbit import OrbitMode
from autopilot.navigator.rtl import ReturnMode
from autopilot.navigator.takeoff import TakeoffMode
from coax_model import frames
from coax_model.frames import Home

M = mavlink


@functools.lru_cache(maxsize=16)
def _ned(point: Home, origin: Home) -> tuple[float, float, float]:
    """NED (m) of a geodetic point about origin, cached: home is checked against the fence every step."""
    n, e, d = frames.geodetic_to_ned(point.lat_deg, point.lon_deg, point.alt_m, origin)
    return float(n), float(e), float(d)


class Navigator:
    """The mission and the modes of one vehicle on ``stack``; ``config`` may be replaced at any
    time (a parameter set). ``events`` gets ("reached", seq), ("current", seq) and the mission's
    STATUSTEXTs. ``geofence`` holds the stored fence (``set_fence``) and its parameters."""

    def __init__(self, stack: FlightStack, config: NavigatorConfig, home: Home, events: Events,
                 geofence: GeofenceConfig = GeofenceConfig()):
        self.stack, self.config, self.events = stack, config, events
        self.geofence = Geofence(geofence)
        self.origin = home  # W / local NED origin, fixed
        self.home = home
        self.t = 0.0
        self.items: list[MissionItemInt] = []
        self.mission_state = M.MISSION_STATE_NO_MISSION
        self.jumps: dict[int, int] = {}  # DO_JUMP index -> jumps done
        self.cruise: float | None = None  # DO_CHANGE_SPEED, m/s
        self.taking_off = False  # a climb from the ground is under way
        self._seq = 0
        self.takeoff, self.loiter, self.mission = TakeoffMode(self), LoiterMode(self), MissionMode(self)
        self.offboard, self.orbit = OffboardMode(self), OrbitMode(self)
        self.modes: dict[Mode, NavigatorMode] = {
            Mode.TAKEOFF: self.takeoff, Mode.HOLD: self.loiter, Mode.MISSION: self.mission,
            Mode.RETURN: ReturnMode(self), Mode.LAND: LandMode(self), Mode.OFFBOARD: self.offboard,
            Mode.POSITION: self.orbit}
        self.descend = DescendMode(self)  # Land without a position (reported as Mode.LAND)
        self.active: NavigatorMode | None = None  # None while disarmed

    # --- the active mode --------------------------------------------------------------------
    def activate(self, mode: Mode, t: float, descend: bool = False) -> None:
        """Make ``mode`` the active one (restart it if it is already); ``descend``: Land is flown
        as Descend (without a position)."""
        self.t = t
        if self.active is not None:
            self.active.on_inactive()
        self.taking_off = False
        self.active = self.descend if descend and mode is Mode.LAND else self.modes[mode]
        self.active.on_activation()

    def deactivate(self) -> None:
        """Nothing is active (disarmed)."""
        if self.active is not None:
            self.active.on_inactive()
        self.active = None
        self.taking_off = False

    def step(self, t: float) -> None:
        self.t = t
        if self.active is not None:
            self.active.on_active()

    @property
    def handover(self) -> Mode | None:
        """The mode the active one hands over to, once it is done."""
        return self.active.handover if self.active is not None else None

    # --- the mission ------------------------------------------------------------------------
    @property
    def mission_seq(self) -> int:
        return self._seq

    def set_mission(self, items: Sequence[MissionItemInt]) -> None:
        """An accepted mission upload ([] clears). Starts at the item marked current (else 0); a
        running mission goes on with the new one."""
        self.items = list(items)
        self.jumps = {}
        self.cruise = None
        self.set_seq(next((i for i, it in enumerate(self.items) if it.current), 0))
        self.mission_state = M.MISSION_STATE_NOT_STARTED if self.items else M.MISSION_STATE_NO_MISSION
        if self.items and self.active is self.mission:
            self.activate(Mode.MISSION, self.t)

    def set_fence(self, items: Sequence[MissionItemInt]) -> None:
        """An accepted fence upload ([] clears)."""
        self.geofence.set_fence(items, self.origin)

    def check_upload(self, mission_type: int, items: Sequence[MissionItemInt]) -> tuple[int, str] | None:
        """The feasibility check of a complete upload (``mission_transfer.Check``): a mission with
        a waypoint below home or outside the geofence is refused, and a fence that leaves home,
        the stored mission or (flying, GF_ACTION not none) the vehicle outside; rally lists are
        not checked."""
        if mission_type == MISSION:
            return below_home(items, self.home) or outside_fence(self._waypoints(items), self.geofence,
                                                                 self.home_ned())
        if mission_type == FENCE:
            fence = Geofence(self.geofence.config)
            fence.set_fence(items, self.origin)
            flying = self.stack.phase is Phase.FLYING and self.geofence.config.action != GfAction.NONE
            vehicle = frames.enu_to_ned(self.stack.q[:3]) if flying else None
            return fence_refused(fence, self.home_ned(), vehicle, self._waypoints(self.items))
        return None

    def fence_refuses(self, lat_deg: float, lon_deg: float, alt_amsl_m: float) -> bool:
        """A reposition to the point (NaN keeps that coordinate) leaves the geofence, and GF_ACTION
        is neither none nor warning (PX4's ``geofence_allows_position``)."""
        if self.geofence.config.action in (GfAction.NONE, GfAction.WARNING):
            return False
        point = frames.enu_to_ned(self.local(lat_deg, lon_deg, alt_amsl_m))
        return self.geofence.leaves(point, self.home_ned()) is not None

    def geofence_breach(self) -> str | None:
        """``Geofence.breach`` of the vehicle now (the stack's position and velocity), None inside
        or without a fence; for the commander's failsafe."""
        if not self.geofence.active:
            return None
        q, qd = self.stack.q, self.stack.qd
        return self.geofence.breach(frames.enu_to_ned(q[:3]), frames.enu_to_ned(qd[:3]), self.home_ned())

    def _waypoints(self, items: Sequence[MissionItemInt]) -> list[Waypoint]:
        return waypoints(items, self.home, self.origin, self.takeoff.takeoff_z)

    def start_mission(self, first_seq: int) -> None:
        """MISSION_START: the mission from item first_seq (in range), not started yet."""
        self.set_seq(first_seq)
        self.jumps = {}
        self.mission_state = M.MISSION_STATE_NOT_STARTED

    def set_current(self, seq: int) -> bool:
        """MISSION_SET_CURRENT: fly item seq next (at once if the mission runs)."""
        if not 0 <= seq < len(self.items):
            return False
        self.set_seq(seq)
        if self.mission_state == M.MISSION_STATE_COMPLETE:
            self.mission_state = M.MISSION_STATE_NOT_STARTED
        if self.active is self.mission:
            self.activate(Mode.MISSION, self.t)
        return True

    def change_speed(self, speed_mps: float) -> tuple[int, str]:
        """DO_CHANGE_SPEED: the horizontal speed of the legs that follow (m/s; NaN or < 0: no
        change). Returns (MAV_RESULT, reason)."""
        if not math.isfinite(speed_mps) or speed_mps < 0:
            return M.MAV_RESULT_ACCEPTED, ""
        if speed_mps == 0:
            return M.MAV_RESULT_DENIED, "Speed change denied: speed must be > 0"
        self.cruise = float(speed_mps)
        return M.MAV_RESULT_ACCEPTED, ""

    def set_seq(self, seq: int) -> None:
        if seq != self._seq:
            self._seq = seq
            self.events.emit("current", seq)

    def reached(self, seq: int) -> None:
        self.events.emit("reached", seq)

    # --- frames -----------------------------------------------------------------------------
    def home_ned(self) -> np.ndarray:
        """Home's NED position (m) about the origin."""
        return np.array(_ned(self.home, self.origin))

    def local(self, lat_deg: float, lon_deg: float, alt_m: float) -> np.ndarray:
        """W position (m) of a geodetic point; NaN lat/lon give NaN x/y, a NaN altitude NaN z."""
        h = self.home
        flat = not (math.isfinite(lat_deg) and math.isfinite(lon_deg))
        ned = frames.geodetic_to_ned(h.lat_deg if flat else lat_deg, h.lon_deg if flat else lon_deg,
                                     alt_m if math.isfinite(alt_m) else h.alt_m, self.origin)
        p = frames.ned_to_enu(ned)
        if flat:
            p[:2] = math.nan
        if not math.isfinite(alt_m):
            p[2] = math.nan
        return p

    def geodetic(self, pos_w: np.ndarray) -> Home:
        """The geodetic point (deg, m AMSL) of a W position (m)."""
        return Home(*frames.ned_to_geodetic(frames.enu_to_ned(pos_w), self.origin))
