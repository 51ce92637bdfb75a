"""COMMAND_LONG / COMMAND_INT / SET_MODE for the commander and navigator: MAV_CMD -> Commander call
(``autopilot.commander.commander.Commander``; DO_CHANGE_SPEED: its navigator).

Each handler returns (MAV_RESULT, reason); the link ACKs and sends the reason as STATUSTEXT
on a denial. Unset parameters are NaN (MAVSDK) or 0 (MAVProxy, pymavlink); positions arrive as
degrees (p5, p6) and m AMSL (p7) after ``command_params`` has normalised the frame.
"""
from __future__ import annotations

import math
from collections.abc import Callable

from pymavlink.dialects.v20 import common as mavlink

from autopilot.commander.commander import Commander, Result
from autopilot.commander.modes import Mode
from autopilot.navigator.mission_item import AMSL_FRAMES, RELATIVE_FRAMES

M = mavlink
ACCEPTED, DENIED, UNSUPPORTED, FAILED = (M.MAV_RESULT_ACCEPTED, M.MAV_RESULT_DENIED, M.MAV_RESULT_UNSUPPORTED,
                                         M.MAV_RESULT_FAILED)
FORCE_MAGIC = 21196  # ARM_DISARM p2: forced
GLOBAL_FRAMES = AMSL_FRAMES + RELATIVE_FRAMES


def command_params(msg: mavlink.MAVLink_message, home_alt_m: float) -> list[float]:
    """p1..p7 of a COMMAND_LONG or COMMAND_INT, with lat/lon in degrees and altitude AMSL."""
    if msg.get_msgId() == M.MAVLINK_MSG_ID_COMMAND_LONG:
        return [msg.param1, msg.param2, msg.param3, msg.param4, msg.param5, msg.param6, msg.param7]
    z = float(msg.z)
    if msg.frame in RELATIVE_FRAMES and math.isfinite(z):
        z += home_alt_m
    scale = 1e-7 if msg.frame in GLOBAL_FRAMES else 1.0
    return [msg.param1, msg.param2, msg.param3, msg.param4, msg.x * scale, msg.y * scale, z]


def _finite(x: float, default: float = math.nan) -> float:
    return x if math.isfinite(x) else default


def set_mode(commander: Commander, t: float, base_mode: int, main: int, sub: int) -> Result:
    """DO_SET_MODE / SET_MODE: only bit 0 (custom) of base_mode matters (never an arm request)."""
    if not base_mode & M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
        return UNSUPPORTED, "only PX4 custom modes are supported"
    mode = Mode.from_main_sub(main, sub)
    if mode is None:
        return DENIED, f"mode {main}/{sub} not available"
    return commander.set_mode(t, mode)


def _arm(v: Commander, t: float, p: list[float]) -> Result:
    force = int(round(_finite(p[1], 0.0))) == FORCE_MAGIC
    return v.arm(t, force) if _finite(p[0], 0.0) >= 0.5 else v.disarm(force)


def _reposition(v: Commander, t: float, p: list[float]) -> Result:
    if _finite(p[1], 0.0) != 1.0:
        return UNSUPPORTED, "DO_REPOSITION needs param2 = 1 (change mode)"
    speed = p[0] if math.isfinite(p[0]) and p[0] > 0 else math.nan
    return v.reposition(t, p[4], p[5], p[6], yaw_rad=p[3], speed_mps=speed)


def _orbit(v: Commander, t: float, p: list[float]) -> Result:
    return v.orbit(t, p[0], p[1], p[4], p[5], p[6])


def _mission_start(v: Commander, t: float, p: list[float]) -> Result:
    first = int(p[0]) if math.isfinite(p[0]) and p[0] >= 0 else 0
    return v.mission_start(t, first)


def _set_home(v: Commander, t: float, p: list[float]) -> Result:
    return v.set_home(_finite(p[0], 0.0) >= 0.5, p[4], p[5], p[6])


def _do_set_mode(v: Commander, t: float, p: list[float]) -> Result:
    """DO_SET_MODE: p1 base_mode, p2 PX4 main mode, p3 sub mode (whole numbers as floats)."""
    return set_mode(v, t, int(_finite(p[0], 0.0)), int(_finite(p[1], 0.0)), int(_finite(p[2], 0.0)))


def _change_speed(v: Commander, t: float, p: list[float]) -> Result:
    if not math.isfinite(p[1]) or p[1] == -1:
        return ACCEPTED, ""  # no change
    return v.navigator.change_speed(p[1])


def _whole(x: float, default: int) -> int:
    """A whole-number parameter sent as a float (NaN: unset)."""
    return int(round(x)) if math.isfinite(x) else default


def _inject_failure(v: Commander, t: float, p: list[float]) -> Result:
    """INJECT_FAILURE: p1 FAILURE_UNIT, p2 FAILURE_TYPE, p3 instance (0 = all; unset: 0)."""
    return v.inject_failure(_whole(p[0], -1), _whole(p[1], -1), _whole(p[2], 0))


HANDLERS: dict[int, Callable[[Commander, float, list[float]], Result]] = {
    M.MAV_CMD_COMPONENT_ARM_DISARM: _arm,
    M.MAV_CMD_NAV_TAKEOFF: lambda v, t, p: v.takeoff(t, p[6]),
    M.MAV_CMD_NAV_LAND: lambda v, t, p: v.land(t),
    M.MAV_CMD_NAV_RETURN_TO_LAUNCH: lambda v, t, p: v.rtl(t),
    M.MAV_CMD_DO_SET_MODE: _do_set_mode,
    M.MAV_CMD_MISSION_START: _mission_start,
    M.MAV_CMD_DO_REPOSITION: _reposition,
    M.MAV_CMD_DO_ORBIT: _orbit,
    M.MAV_CMD_DO_CHANGE_SPEED: _change_speed,
    M.MAV_CMD_DO_SET_HOME: _set_home,
    M.MAV_CMD_INJECT_FAILURE: _inject_failure,
}


def vehicle_command(commander: Commander, t: float, command: int, p: list[float]) -> Result:
    """Run a commander/navigator command; anything unknown is UNSUPPORTED."""
    handler = HANDLERS.get(command)
    if handler is None:
        return UNSUPPORTED, ""
    return handler(commander, t, p)
