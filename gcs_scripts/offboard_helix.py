"""Fly the paper's helix in Offboard mode: position, velocity and acceleration setpoints at 20 Hz sim time.

    python gcs_scripts/offboard_helix.py --url udpin://0.0.0.0:14540 [--alt 2] [--radius 2]
        [--turns 2.25] [--climb 4.5] [--speed 0.636]

Take off to --alt, then stream LOCAL_NED position setpoints with the path's velocity and
acceleration as feedforward (set_position_velocity_acceleration_ned, NED about home)
along the same helix as helix.py, starting where the vehicle hovers, at a constant --speed m/s
along the path and at the vehicle's heading; hold the end point SETTLE_S s, leave Offboard
(Hold), land. Exits 0 once landed and disarmed, non-zero on any failure, on leaving Offboard
early, or on an expired deadline (deadlines in sim time; see common.py).
"""
from __future__ import annotations

import argparse
import math

from mavsdk.asyncio.plugins.offboard import AccelerationNed, PositionNedYaw, VelocityNedYaw
from mavsdk.asyncio.plugins.telemetry import FlightMode

from gcs_scripts import common
from gcs_scripts.geometry import HelixPath, Waypoint

SETPOINT_HZ = 20.0  # sim time
SETTLE_S = 3.0  # s (sim) the end point is held before leaving Offboard


def parser() -> argparse.ArgumentParser:
    p = common.base_parser(__doc__)
    common.add_helix_args(p)
    return p


def next_tick(t0: float, now: float, period: float) -> float:
    """The first tick t0 + k * period (k integer) strictly after now, s; missed ticks are skipped."""
    return t0 + (math.floor((now - t0) / period) + 1) * period


def setpoint(path: HelixPath, elapsed: float, duration: float, yaw_deg: float
             ) -> tuple[PositionNedYaw, VelocityNedYaw, AccelerationNed]:
    """The position, velocity and acceleration setpoint elapsed s into a helix flown at constant
    speed in duration s (held at rest at the end), by central differences along the path."""
    u, du = elapsed / duration, 1e-3
    p = path.point(u)
    if u >= 1.0:
        vel, acc = (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
    else:
        u0, u1 = max(u - du, 0.0), min(u + du, 1.0)  # one-sided at the ends
        a, b = path.point(u0), path.point(u1)
        vel = tuple((bi - ai) / ((u1 - u0) * duration) for ai, bi in zip(a, b, strict=False))
        h = du * duration
        inside = u0 > 0 and u1 < 1
        acc = tuple((bi - 2 * pi + ai) / (h * h) for ai, pi, bi in zip(a, p, b, strict=True)) if inside else (0.0,) * 3
    return (PositionNedYaw(north_m=p.north, east_m=p.east, down_m=-p.alt, yaw_deg=yaw_deg),
            VelocityNedYaw(north_m_s=vel[0], east_m_s=vel[1], down_m_s=-vel[2], yaw_deg=yaw_deg),
            AccelerationNed(north_m_s2=acc[0], east_m_s2=acc[1], down_m_s2=-acc[2]))


async def stream_helix(v: common.Drone, path: HelixPath, speed: float, yaw_deg: float) -> None:
    """Enter Offboard at the path's start, stream it at SETPOINT_HZ, hold the end, leave to Hold."""
    duration = path.length / speed
    first = setpoint(path, 0.0, duration, yaw_deg)
    await v.call(v.offboard.set_position_velocity_acceleration_ned(*first), "first setpoint")
    await v.call(v.offboard.start(), "start Offboard")
    await v.wait_until(lambda: v.state.mode == FlightMode.OFFBOARD, common.CMD_SIM_S, "switch to Offboard",
                       abort=v.airborne_problem)
    v.log(f"Offboard: streaming {path.length:.1f} m of helix in {duration:.1f} s")
    in_offboard = v.mode_problem(FlightMode.OFFBOARD)
    t0, period = v.clock.now, 1.0 / SETPOINT_HZ
    while (elapsed := v.clock.now - t0) < duration + SETTLE_S:
        sp = setpoint(path, elapsed, duration, yaw_deg)
        await v.call(v.offboard.set_position_velocity_acceleration_ned(*sp), "setpoint")
        tick = next_tick(t0, v.clock.now, period)
        await v.wait_until(lambda tick=tick: v.clock.now >= tick, common.CMD_SIM_S, "next setpoint time",
                           abort=in_offboard)
    await v.call(v.offboard.stop(), "stop Offboard")
    v.log("Offboard done")


async def run(args: argparse.Namespace) -> None:
    v = await common.ready(args)
    await common.take_off(v, args.alt)
    if v.state.ned is None:
        raise common.FlightError("no LOCAL_POSITION_NED from the vehicle: the helix needs its NED position")
    north, east, _ = v.state.ned
    path = HelixPath(args.radius, args.turns, args.climb, Waypoint(north, east, args.alt))
    await stream_helix(v, path, args.speed, v.state.yaw_deg)
    await common.land(v)


if __name__ == "__main__":
    common.main(run, parser())
