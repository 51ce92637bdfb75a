"""Inject failures through MAVSDK's Failure plugin (MAV_CMD_INJECT_FAILURE) in flight: take off to
--alt, hold --before s, inject each FAILURE --every s apart, watch --after s (the vehicle's
failsafes may act: no abort), land if still flying. --alt 0 injects on the ground, no flight.

    python gcs_scripts/inject_failure.py --url udpin://0.0.0.0:14540 --enable gps:off

FAILURE is UNIT[N]:TYPE as PX4's ``failure`` command names them: UNIT one of gyro, accel, mag,
baro, gps, optical_flow, vio, distance_sensor, airspeed, battery, motor, servo, avoidance,
rc_signal, mavlink_signal, N the instance (none: 0, all); TYPE one of ok, off, stuck, garbage,
wrong, slow, delayed, intermittent. E.g. gps:off, motor1:off, servo2:stuck.

--enable sets SYS_FAILURE_EN = 1 first. MAVSDK reads SYS_FAILURE_EN itself: while it is 0 the
plugin answers DISABLED without sending anything. Each answer is printed ("inject gps off:
SUCCESS"); exits 0 if every failure was injected and the flight ended landed and disarmed,
1 otherwise (deadlines in sim time; see common.py).
"""
from __future__ import annotations

import argparse
import re
from typing import NamedTuple

from mavsdk.asyncio.plugins.failure import FailureAsync, FailureError, FailureType, FailureUnit
from mavsdk.asyncio.plugins.param import ParamAsync

from gcs_scripts import common

UNITS = {u.name.lower().removeprefix("sensor_").removeprefix("system_"): u for u in FailureUnit}
TYPES = {t.name.lower(): t for t in FailureType}
_SPEC = re.compile(r"([a-z_]+?)(\d*):([a-z]+)")


class Failure(NamedTuple):
    name: str  # as given, e.g. "motor1 off"
    unit: FailureUnit
    type_: FailureType
    instance: int  # 0 = all, else 1-based


def failure(spec: str) -> Failure:
    """UNIT[N]:TYPE as a Failure (argparse type: a bad one is a usage error)."""
    m = _SPEC.fullmatch(spec.lower())
    if m is None or m[1] not in UNITS or m[3] not in TYPES:
        raise argparse.ArgumentTypeError(f"{spec!r}: expected UNIT[N]:TYPE, UNIT one of {', '.join(UNITS)}, "
                                         f"TYPE one of {', '.join(TYPES)}")
    return Failure(f"{m[1]}{m[2]} {m[3]}", UNITS[m[1]], TYPES[m[3]], int(m[2] or 0))


def parser() -> argparse.ArgumentParser:
    p = common.base_parser(__doc__)
    p.add_argument("failures", nargs="+", type=failure, metavar="FAILURE")
    p.add_argument("--enable", action="store_true", help="set SYS_FAILURE_EN = 1 first")
    p.add_argument("--before", type=float, default=2.0, help="s (sim) held before the first (default %(default)g)")
    p.add_argument("--every", type=float, default=5.0, help="s (sim) between two failures (default %(default)g)")
    p.add_argument("--after", type=float, default=10.0, help="s (sim) watched after the last (default %(default)g)")
    return p


async def inject(v: common.Drone, plugin: FailureAsync, f: Failure) -> str:
    """The plugin's answer: SUCCESS or the FailureResult's name (DISABLED, DENIED, UNSUPPORTED...)."""
    try:
        await v.call(plugin.inject(f.unit, f.type_, f.instance), f"inject {f.name}")
    except common.FlightError as e:
        if isinstance(e.__cause__, FailureError):
            return e.__cause__.result.name
        raise  # a deadline
    return "SUCCESS"


async def watch(v: common.Drone, seconds: float) -> None:
    """Let seconds (sim) pass whatever the vehicle does."""
    end = v.clock.now + seconds
    await v.wait_until(lambda: v.clock.now >= end, seconds + common.CMD_SIM_S, f"watch {seconds:g} s")


async def run(args: argparse.Namespace) -> None:
    v = await common.ready(args)
    if args.enable:
        await v.call(ParamAsync(v.system).set_param_int("SYS_FAILURE_EN", 1), "set SYS_FAILURE_EN")
        v.log("SYS_FAILURE_EN = 1")
    plugin = FailureAsync(v.system)  # after the set: it reads SYS_FAILURE_EN when created
    flying = args.alt > 0.0
    if flying:
        await common.take_off(v, args.alt)
        await common.hold(v, args.before)
    refused = []
    for k, f in enumerate(args.failures):
        if k:
            await watch(v, args.every)
        answer = await inject(v, plugin, f)
        v.log(f"inject {f.name}: {answer}")
        if answer != "SUCCESS":
            refused.append(f"{f.name} ({answer})")
    if flying:
        await watch(v, args.after)
        if v.state.armed:
            await common.land(v)
        else:
            v.log("landed and disarmed")  # by a failsafe
    if refused:
        raise common.FlightError(f"not injected: {', '.join(refused)}")


if __name__ == "__main__":
    common.main(run, parser())
