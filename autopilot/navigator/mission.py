"""Mission (AUTO.MISSION): fly the uploaded items from the current one on. The mission itself
(items, current item, state, jumps, cruise speed) is the navigator's; this mode flies it.

Items: NAV_WAYPOINT (param1 hold s, param2 acceptance radius m, param4 yaw deg), NAV_LOITER_TIME
and NAV_DELAY (param1 s), NAV_TAKEOFF (climb in place), NAV_LAND (fly over the point and land),
NAV_RETURN_TO_LAUNCH (the mission ends and hands over to Return), DO_JUMP (param1 target,
param2 repeats, < 0: forever), DO_CHANGE_SPEED (param2 m/s). Armed on the ground, the first
nav item climbs to MIS_TAKEOFF_ALT first, as PX4. At the end the vehicle loiters in Mission.
"""
from __future__ import annotations

import math
from collections.abc import Generator, Iterator

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

from autopilot.commander.arming import Phase
from autopilot.commander.modes import Mode
from autopilot.navigator.mission_block import MissionBlock, yaw_from_ned
from autopilot.navigator.mission_item import AMSL_FRAMES, RELATIVE_FRAMES, MissionItemInt

M = mavlink
NAV_COMMANDS = (M.MAV_CMD_NAV_WAYPOINT, M.MAV_CMD_NAV_LOITER_TIME, M.MAV_CMD_NAV_RETURN_TO_LAUNCH,
                M.MAV_CMD_NAV_LAND, M.MAV_CMD_NAV_TAKEOFF, M.MAV_CMD_NAV_DELAY)


class MissionMode(MissionBlock):
    def job(self) -> Iterator[None]:
        nav = self.nav
        if nav.mission_state == M.MISSION_STATE_COMPLETE:
            nav.set_seq(0)
            nav.jumps = {}
        nav.mission_state = M.MISSION_STATE_ACTIVE
        while True:
            nxt = yield from self._item(nav.mission_seq, nav.items[nav.mission_seq])
            if nxt is None:
                return
            if nxt >= len(nav.items):
                nav.mission_state = M.MISSION_STATE_COMPLETE
                flying = nav.stack.phase is Phase.FLYING
                nav.events.say("Mission finished" + (", loitering" if flying else ""), M.MAV_SEVERITY_INFO)
                return
            nav.set_seq(nxt)

    def on_inactive(self) -> None:
        super().on_inactive()
        if self.nav.mission_state == M.MISSION_STATE_ACTIVE:
            self.nav.mission_state = M.MISSION_STATE_PAUSED

    def _item(self, i: int, item: MissionItemInt) -> Generator[None, None, int | None]:
        """Fly item i; return the index of the next item, or None if the mission hands over."""
        nav = self.nav
        cmd = item.command
        if cmd == M.MAV_CMD_DO_CHANGE_SPEED:
            if item.param2 > 0:
                nav.cruise = float(item.param2)
            return i + 1
        if cmd == M.MAV_CMD_DO_JUMP:
            to, repeat, done = int(item.param1), int(item.param2), nav.jumps.get(i, 0)
            if 0 <= to < len(nav.items) and (repeat < 0 or done < repeat):
                nav.jumps[i] = done + 1
                return to
            return i + 1
        if cmd not in NAV_COMMANDS:
            nav.events.say(f"Mission item {i}: command {cmd} not supported, skipped", M.MAV_SEVERITY_WARNING)
            return i + 1
        if cmd == M.MAV_CMD_NAV_RETURN_TO_LAUNCH:
            nav.reached(i)
            nav.mission_state = M.MISSION_STATE_COMPLETE
            self.handover = Mode.RETURN
            return None
        target = self._position(item)
        if target is None:
            nav.events.say(f"Mission item {i}: frame {item.frame} not supported, skipped", M.MAV_SEVERITY_WARNING)
            return i + 1
        if cmd == M.MAV_CMD_NAV_TAKEOFF:
            alt = item.z if item.frame in AMSL_FRAMES else nav.home.alt_m + item.z
            yield from self.climb(self.takeoff_z(alt))
        elif cmd != M.MAV_CMD_NAV_DELAY:
            if nav.stack.phase is Phase.ARMED:  # armed on the ground: climb to MIS_TAKEOFF_ALT first, as PX4
                yield from self.climb(self.takeoff_z(math.nan))
            if cmd == M.MAV_CMD_NAV_LAND:
                yield from self.goto([target[0], target[1], math.nan])
                yield from self.land_here()
                nav.reached(i)
                return len(nav.items)
            waypoint = cmd == M.MAV_CMD_NAV_WAYPOINT
            radius = item.param2 if waypoint and item.param2 > 0 else None
            yaw = yaw_from_ned(math.radians(item.param4)) if waypoint and math.isfinite(item.param4) else None
            yield from self.goto(target, yaw, radius)
        yield from self.wait(max(item.param1, 0.0))  # hold / loiter / delay time
        nav.reached(i)
        return i + 1

    def _position(self, item: MissionItemInt) -> np.ndarray | None:
        """W position (m) of a nav item; NaN where it keeps the current one (lat/lon 0/0, alt
        NaN); None for a frame without a global position."""
        nav = self.nav
        if item.frame in RELATIVE_FRAMES:
            alt = nav.home.alt_m + item.z
        elif item.frame in AMSL_FRAMES:
            alt = item.z
        else:
            return None
        here = item.x == 0 and item.y == 0
        return nav.local(math.nan if here else item.lat_deg, math.nan if here else item.lon_deg, alt)
