"""The navigator: the mission, and the mode the commander made active, run once per step.

Frames: the flight stack flies in W (z up, x east, y north, origin ``origin`` on the ground);
commands and missions come in WGS84 (altitudes AMSL, or relative to ``home`` by MAV_FRAME),
offboard setpoints in NED about ``origin`` (the frame of LOCAL_POSITION_NED). The commander
resets ``home`` to the vehicle's position on arming, as PX4 does. No sockets, no clocks: ``t``
is the sim time (s) of the last step or activation.
"""
from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

from autopilot.commander.events import Events
from autopilot.commander.modes import Mode
from autopilot.flight.stack import FlightStack
from autopilot.navigator.config import NavigatorConfig
from autopilot.navigator.feasibility import below_home
from autopilot.navigator.land import LandMode
from autopilot.navigator.loiter import LoiterMode
from autopilot.navigator.mission import MissionMode
from autopilot.navigator.mission_item import MissionItemInt
from autopilot.navigator.mode import NavigatorMode
from autopilot.navigator.offboard import OffboardMode
from autopilot.navigator.orbit import OrbitMode
from autopilot.navigator.rtl import ReturnMode
from autopilot.navigator.takeoff import TakeoffMode
from coax_model import frames
from coax_model.frames import Home

M = mavlink


class Navigator:
    """The mission and the modes of one vehicle on ``stack``; ``config`` may be replaced at any
    time (a parameter set). ``events`` gets ("reached", seq), ("current", seq) and the mission's
    STATUSTEXTs."""

    def __init__(self, stack: FlightStack, config: NavigatorConfig, home: Home, events: Events):
        self.stack, self.config, self.events = stack, config, events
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
        self.active: NavigatorMode | None = None  # None while disarmed

    # --- the active mode --------------------------------------------------------------------
    def activate(self, mode: Mode, t: float) -> None:
        """Make ``mode`` the active one (restart it if it is already)."""
        self.t = t
        if self.active is not None:
            self.active.on_inactive()
        self.taking_off = False
        self.active = self.modes[mode]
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

    def check_upload(self, mission_type: int, items: Sequence[MissionItemInt]) -> tuple[int, str] | None:
        """The feasibility check of a complete mission upload (``mission_transfer.Check``): a
        waypoint below home is refused; fence and rally lists are not checked."""
        return below_home(items, self.home) if mission_type == M.MAV_MISSION_TYPE_MISSION else None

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
