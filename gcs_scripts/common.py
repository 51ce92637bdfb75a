"""Shared code of the ground-station scripts: command line, connection, a simulation clock,
deadlines, telemetry cache, progress lines and the flight phases (take off, hold, mission, land).

Frames and units: positions are MAVSDK local NED in m about home (LOCAL_POSITION_NED), altitudes
m above home (MAVSDK relative altitude), yaw in deg from north, times in s.

Deadlines are in SIMULATION time. The vehicle stamps ATTITUDE.time_boot_ms with sim ms, which
MAVSDK hands on as ``EulerAngle.timestamp_us``; ``SimClock`` follows it. A deadline of S sim
seconds expires when
- S sim seconds have passed *and* at least ``MIN_WALL_S`` wall seconds (MAVSDK's own retries,
  and states that only change on a HEARTBEAT, run on wall time), or
- the wall-clock backstop ``WALL_PER_SIM_S * S + WALL_MARGIN_S`` has passed (a simulator running
  much slower than real time), or
- sim time has not advanced for ``STALL_WALL_S`` wall seconds (a dead simulator or link).
So a script never hangs. Only the connection waits (before any sim time exists) are wall time.

A phase the vehicle takes over while armed (a failsafe's mode change: GPS lost in a mission ->
LAND) fails the script, but only after it has watched the vehicle land and disarm (at most
``WATCH_DOWN_SIM_S``), so the flight's end is in the logs and the message says where it landed.

Every script exits through :func:`main`: 0 on success, 1 on any failure or expired deadline,
130 on Ctrl-C, always with ``os._exit`` (MAVSDK calls run in executor threads that a normal
interpreter exit would wait for).
"""
from __future__ import annotations

import argparse
import asyncio
import math
import os
import sys
import time
import traceback
from collections.abc import AsyncIterator, Awaitable, Callable, Sequence
from dataclasses import dataclass
from typing import Any, NoReturn

from mavsdk.asyncio import ComponentType, Configuration, Mavsdk, MavsdkError
from mavsdk.asyncio.plugins.action import ActionAsync
from mavsdk.asyncio.plugins.mission import MissionAsync, MissionItem, MissionPlan
from mavsdk.asyncio.plugins.offboard import OffboardAsync
from mavsdk.asyncio.plugins.telemetry import FlightMode, Health, HomePosition, LandedState, TelemetryAsync

from gcs_scripts.defaults import PaperScenario
from gcs_scripts.geodesy import GeoPoint, tangent_plane_to_lat_lon
from gcs_scripts.geometry import Waypoint, path_length, segment_lengths

# --- deadline policy -------------------------------------------------------------------------
MIN_WALL_S = 10.0  # a deadline never expires sooner than this, wall s
STALL_WALL_S = 15.0  # sim time frozen this long (wall s) = simulator or link dead
WALL_PER_SIM_S = 1.0  # backstop: wall s allowed per sim s of budget (sim at >= ~real time) ...
WALL_MARGIN_S = 60.0  # ... plus this, wall s
POLL_WALL_S = 0.5  # deadlines are re-checked at least this often without telemetry, wall s
CONNECT_WALL_S = 120.0  # default for each connection wait, wall s (vehicle start-up included)

# --- sim-time budgets ------------------------------------------------------------------------
CMD_SIM_S = 10.0  # one MAVSDK call (MAVSDK itself gives up on a command after 2 s wall)
# a command MAVSDK gave up on is sent again, up to this many times in all: on a lossy link all of
# MAVSDK's retries can be lost (20 % each way: about 5 % of commands); the vehicle answers a
# repeated command with the same result (ARM when armed: accepted, nothing changes)
COMMAND_ATTEMPTS = 3
HEALTH_SIM_S = 60.0  # estimator converged, home set, preflight checks passed
BUDGET_FACTOR, BUDGET_MARGIN_S = 2.0, 30.0  # a phase expected to take T s gets 2 T + 30 s
CLIMB_SPEED = 0.5  # m/s, the slowest climb we expect (the paper's takeoff speed)
LAND_SPEED = 0.3  # m/s, the slowest descent we expect
DISARM_DELAY_S = 2.0  # PX4 disarms this long after touchdown (COM_DISARM_LAND)
WAYPOINT_SIM_S = 2.0  # extra per waypoint for a vehicle that stops at each (rest-to-rest legs)
ALT_TOL_M = 0.3  # takeoff counts as done within this of the target altitude
PROGRESS_SIM_S = 2.0  # one progress line per this much sim time
ACCEPTANCE_M = 0.3  # default waypoint acceptance radius, m
WATCH_DOWN_SIM_S = 90.0  # a vehicle that took over (a failsafe) is watched this long to see it land

EXIT_OK, EXIT_FAILED, EXIT_INTERRUPTED = 0, 1, 130

PAPER = PaperScenario()
HELIX_TURNS = PAPER.helix_span_s / PAPER.period  # 2.25 turns
HELIX_CLIMB = PAPER.climb_rate * PAPER.helix_span_s  # 4.5 m
HELIX_SPEED = math.hypot(2 * math.pi * PAPER.radius / PAPER.period, PAPER.climb_rate)  # m/s: 20 s per turn


class FlightError(Exception):
    """The flight cannot go on (a refused command, an unexpected state)."""


class DeadlineError(FlightError):
    """A wait ran out of time."""


class CommandTimeout(FlightError):
    """MAVSDK gave up on a command: none of its own retries was answered (result TIMEOUT)."""


# --- simulation clock and deadlines (pure) ---------------------------------------------------
def budget(expected_s: float) -> float:
    """Sim-time deadline (s) of a phase expected to take expected_s sim seconds."""
    return BUDGET_FACTOR * expected_s + BUDGET_MARGIN_S


def backstop_wall_s(sim_s: float) -> float:
    """Wall seconds after which a deadline of sim_s sim seconds expires anyway."""
    return WALL_PER_SIM_S * sim_s + WALL_MARGIN_S


class SimClock:
    """Simulation time (s) from telemetry timestamps (µs); ``now`` is None until the first one.
    Never runs backwards; remembers the wall time of its last advance."""

    def __init__(self, wall: Callable[[], float] = time.monotonic) -> None:
        self.wall = wall
        self.now: float | None = None
        self.advanced_wall = wall()

    def update(self, timestamp_us: int) -> None:
        t = timestamp_us * 1e-6
        if self.now is None or t > self.now:
            self.now = t
            self.advanced_wall = self.wall()

    def deadline(self, sim_s: float, what: str) -> Deadline:
        if self.now is None:
            raise RuntimeError("no simulation time yet")
        wall = self.wall()
        return Deadline(self, what, sim_s, self.now + sim_s, wall, wall + backstop_wall_s(sim_s))


@dataclass(frozen=True)
class Deadline:
    clock: SimClock
    what: str
    sim_s: float  # budget, sim s
    sim_end: float  # sim s
    wall_start: float  # wall s
    wall_end: float  # backstop, wall s

    def expired(self) -> str | None:
        """Why the deadline has expired, or None while it has not (see the module docstring)."""
        wall, now = self.clock.wall(), self.clock.now
        if now >= self.sim_end and wall >= self.wall_start + MIN_WALL_S:
            return f"{self.what}: not done within {self.sim_s:g} s sim"
        if wall >= self.wall_end:
            return (f"{self.what}: wall-clock backstop of {self.wall_end - self.wall_start:.0f} s passed "
                    f"after only {now - (self.sim_end - self.sim_s):.1f} of {self.sim_s:g} s sim")
        if wall - self.clock.advanced_wall >= STALL_WALL_S:
            return f"{self.what}: sim time stuck at {now:.1f} s for {STALL_WALL_S:g} s wall (simulator or link dead?)"
        return None


# --- telemetry cache and progress lines ------------------------------------------------------
@dataclass
class State:
    """The latest telemetry, None/NaN/UNKNOWN until heard."""
    armed: bool | None = None
    in_air: bool | None = None
    landed: LandedState = LandedState.UNKNOWN
    mode: FlightMode = FlightMode.UNKNOWN
    yaw_deg: float = math.nan  # deg from north
    ned: tuple[float, float, float] | None = None  # m about home
    alt: float = math.nan  # m above home
    health: Health | None = None
    home: HomePosition | None = None
    mission: tuple[int, int] | None = None  # (current item, item count)


def health_problems(health: Health | None) -> list[str]:
    """What keeps the vehicle from being ready to fly (docs/px4-reference.md#mavsdk-health-and-pitfalls)."""
    if health is None:
        return ["no health report"]
    checks = {"global position": health.is_global_position_ok, "home": health.is_home_position_ok,
              "armable": health.is_armable}
    return [name for name, ok in checks.items() if not ok]


def format_time(t: float | None) -> str:
    return "t=    -- s" if t is None else f"t={t:7.1f} s"


def format_progress(t: float | None, s: State) -> str:
    """One progress line: sim time, mode, armed/air, NED position, altitude, mission, health."""
    ned = "NED --" if s.ned is None else "NED {:+6.2f} {:+6.2f} {:+6.2f} m".format(*s.ned)
    air = "in air" if s.in_air else s.landed.name.lower().replace("_", " ")
    parts = [format_time(t), s.mode.name, "armed" if s.armed else "disarmed", air, ned, f"alt {s.alt:5.2f} m"]
    if s.mission is not None:
        parts.append("item {}/{}".format(*s.mission))
    problems = health_problems(s.health)
    if problems:
        parts.append("not ok: " + ", ".join(problems))
    return " | ".join(parts)


# --- the drone -------------------------------------------------------------------------------
class Drone:
    """An autopilot with its MAVSDK plugins, a telemetry cache (``state``), the sim clock and
    deadline-guarded waits. Create it with :func:`connect`."""

    def __init__(self, mavsdk: Mavsdk, system: Any) -> None:
        self.mavsdk, self.system = mavsdk, system  # kept alive for the plugins
        self.telemetry = TelemetryAsync(system)
        self.action = ActionAsync(system)
        self.mission = MissionAsync(system)
        self.offboard = OffboardAsync(system)
        self.clock = SimClock()
        self.state = State()
        self._update = asyncio.Event()
        self._tasks: list[asyncio.Task] = []

    def log(self, msg: str) -> None:
        print(f"[{format_time(self.clock.now)}] {msg}", flush=True)

    def summary(self) -> str:
        return format_progress(self.clock.now, self.state)

    def start(self) -> None:
        """Subscribe to the telemetry the scripts use and start the progress lines."""
        t, s = self.telemetry, self.state
        feeds: list[tuple[AsyncIterator, Callable[[Any], None]]] = [
            (t.subscribe_attitude_euler(), self._on_attitude),
            (t.subscribe_position(), lambda p: setattr(s, "alt", p.relative_altitude_m)),
            (t.subscribe_position_velocity_ned(),
             lambda p: setattr(s, "ned", (p.position.north_m, p.position.east_m, p.position.down_m))),
            (t.subscribe_armed(), lambda a: setattr(s, "armed", a)),
            (t.subscribe_in_air(), lambda a: setattr(s, "in_air", a)),
            (t.subscribe_landed_state(), lambda x: setattr(s, "landed", x)),
            (t.subscribe_flight_mode(), lambda m: setattr(s, "mode", m)),
            (t.subscribe_health(), lambda h: setattr(s, "health", h)),
            (t.subscribe_home(), lambda h: setattr(s, "home", h)),
            (t.subscribe_status_text(), lambda st: self.log(f"vehicle: {st.text}")),
            (self.mission.subscribe_mission_progress(), self._on_mission_progress),
        ]
        self._tasks = [asyncio.ensure_future(self._pump(stream, apply)) for stream, apply in feeds]
        self._tasks.append(asyncio.ensure_future(self._print_progress()))

    def _on_attitude(self, e: Any) -> None:
        self.clock.update(e.timestamp_us)
        self.state.yaw_deg = e.yaw_deg

    def _on_mission_progress(self, p: Any) -> None:
        if self.state.mission != (p.current, p.total):
            self.state.mission = (p.current, p.total)
            self.log(f"mission item {p.current}/{p.total}")

    async def _pump(self, stream: AsyncIterator, apply: Callable[[Any], None]) -> None:
        async for value in stream:
            apply(value)
            self._notify()

    def _notify(self) -> None:
        event, self._update = self._update, asyncio.Event()
        event.set()

    async def _next_update(self) -> None:
        """Until new telemetry arrives, or POLL_WALL_S wall seconds."""
        try:
            await asyncio.wait_for(self._update.wait(), POLL_WALL_S)
        except TimeoutError:
            pass

    async def _print_progress(self) -> None:
        next_t = -math.inf
        while True:
            await self._next_update()
            if self.clock.now is not None and self.clock.now >= next_t:
                print(self.summary(), flush=True)
                next_t = self.clock.now + PROGRESS_SIM_S

    async def wait_clock(self, wall_s: float) -> None:
        """Until the first sim timestamp (ATTITUDE) arrives, at most wall_s wall seconds."""
        end = time.monotonic() + wall_s
        while self.clock.now is None:
            if time.monotonic() >= end:
                raise DeadlineError(f"no ATTITUDE (sim time) from the vehicle within {wall_s:g} s wall")
            await self._next_update()

    async def wait_until(self, done: Callable[[], bool], sim_s: float, what: str,
                         abort: Callable[[], str | None] | None = None) -> None:
        """Until done() holds; FlightError if abort() gives a reason first (the vehicle, still
        armed, watched down first: ``_watch_down``), DeadlineError when a deadline of sim_s sim
        seconds expires."""
        deadline = self.clock.deadline(sim_s, what)
        while not done():
            reason = abort() if abort else None
            if reason:
                raise FlightError(f"{what}: {reason}; {self.summary()}{await self._watch_down()}")
            reason = deadline.expired()
            if reason:
                raise DeadlineError(f"{reason}; {self.summary()}")
            await self._next_update()

    async def _watch_down(self) -> str:
        """After the vehicle took a phase over (a failsafe's mode change, say) while armed: wait
        until it is on the ground and disarmed, at most WATCH_DOWN_SIM_S sim s, so the flight's
        end is seen, not cut off by the script's exit; what happened, as a sentence to append."""
        if self.state.armed is False:
            return ""
        self.log(f"the vehicle took over ({self.state.mode.name}): watching it until it lands and disarms")
        try:
            await self.wait_until(lambda: self.state.landed == LandedState.ON_GROUND and self.state.armed is False,
                                  WATCH_DOWN_SIM_S, "watch the vehicle land")
        except FlightError as e:
            return f"; then: {e}"
        return f"; then it landed and disarmed: {self.summary()}"

    async def call(self, request: Awaitable, what: str, sim_s: float = CMD_SIM_S) -> Any:
        """Await a MAVSDK request under a deadline; its MavsdkError becomes a FlightError."""
        task = asyncio.ensure_future(request)
        task.add_done_callback(lambda _: self._notify())
        try:
            await self.wait_until(task.done, sim_s, what)
        except FlightError:
            task.cancel()  # the executor thread may stay blocked; main() exits with os._exit
            raise
        try:
            return task.result()
        except MavsdkError as e:
            result = getattr(e, "result", None)  # the plugin's *Result enum, when there is one
            name = result.name if result is not None else str(e)
            raise (CommandTimeout if name == "TIMEOUT" else FlightError)(f"{what} failed: {name}") from e

    async def command(self, make: Callable[[], Awaitable], what: str) -> Any:
        """A MAVLink command (``make()``: the MAVSDK request, made anew per attempt) through
        ``call``, sent again while MAVSDK reports TIMEOUT, COMMAND_ATTEMPTS times in all."""
        for attempt in range(1, COMMAND_ATTEMPTS + 1):
            try:
                return await self.call(make(), what)
            except CommandTimeout:
                if attempt == COMMAND_ATTEMPTS:
                    raise
                self.log(f"{what}: no answer (TIMEOUT), sending it again")

    def airborne_problem(self) -> str | None:
        """Why the vehicle is no longer flying, None while it is."""
        if self.state.armed is False:
            return "disarmed in flight"
        if self.state.landed == LandedState.ON_GROUND:
            return "on the ground"
        return None

    def mode_problem(self, mode: FlightMode) -> Callable[[], str | None]:
        """An abort check for a phase that must stay in mode (and in the air)."""
        def check() -> str | None:
            if self.state.mode != mode:
                return f"left {mode.name} for {self.state.mode.name}"
            return self.airborne_problem()
        return check


# --- connection and flight phases --------------------------------------------------------------
async def connect(url: str, wall_s: float = CONNECT_WALL_S) -> Drone:
    """Listen on url, wait for the first autopilot and its first sim timestamp (each at most
    wall_s wall seconds), and start the telemetry cache."""
    mavsdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    try:
        await asyncio.wait_for(mavsdk.add_any_connection(url), wall_s)
    except TimeoutError:
        raise DeadlineError(f"opening {url} took more than {wall_s:g} s wall") from None
    print(f"[{format_time(None)}] waiting for an autopilot on {url}", flush=True)
    system = await mavsdk.first_autopilot(timeout_s=wall_s)
    if system is None:
        raise DeadlineError(f"no autopilot heard on {url} within {wall_s:g} s wall")
    drone = Drone(mavsdk, system)
    drone.start()
    await drone.wait_clock(wall_s)
    drone.log(f"connected to system {await system.get_system_id()}")
    return drone


async def wait_healthy(v: Drone) -> None:
    """Until global position, home and the preflight check are ok and home is known."""
    await v.wait_until(lambda: not health_problems(v.state.health) and v.state.home is not None,
                       HEALTH_SIM_S, "wait for health")
    v.log("healthy: global position, home and preflight checks ok")


async def ready(args: argparse.Namespace) -> Drone:
    """Connect as the common arguments say and wait for health."""
    v = await connect(args.url, args.connect_timeout)
    await wait_healthy(v)
    return v


async def take_off(v: Drone, alt: float) -> None:
    """Set MIS_TAKEOFF_ALT to alt (m above home), arm, take off, and wait until in the air within
    ALT_TOL_M of alt. Takeoff follows arming at once (PX4 disarms an idle armed vehicle)."""
    await v.call(v.action.set_takeoff_altitude(alt), "set takeoff altitude")
    await v.command(v.action.arm, "arm")
    v.log("armed")
    await v.command(v.action.takeoff, "takeoff")
    v.log(f"taking off to {alt:g} m")
    await v.wait_until(lambda: bool(v.state.armed and v.state.in_air) and abs(v.state.alt - alt) <= ALT_TOL_M,
                       budget(alt / CLIMB_SPEED), f"climb to {alt:g} m")
    v.log(f"at {v.state.alt:.2f} m")


async def hold(v: Drone, seconds: float) -> None:
    """Stay in the air for seconds (sim) where the vehicle is."""
    v.log(f"holding {seconds:g} s")
    end = v.clock.now + seconds
    await v.wait_until(lambda: v.clock.now >= end, seconds + CMD_SIM_S, f"hold {seconds:g} s",
                       abort=v.airborne_problem)


async def land(v: Drone) -> None:
    """Land where the vehicle is and wait until it is on the ground and disarmed."""
    await v.command(v.action.land, "land")
    v.log("landing")
    expected = max(v.state.alt, 0.0) / LAND_SPEED + DISARM_DELAY_S
    await v.wait_until(lambda: v.state.landed == LandedState.ON_GROUND and v.state.armed is False,
                       budget(expected), "land and disarm")
    v.log("landed and disarmed")


async def take_off_hold_land(v: Drone, alt: float, seconds: float) -> None:
    await take_off(v, alt)
    await hold(v, seconds)
    await land(v)


def mission_items(points: Sequence[Waypoint], home: GeoPoint, speed: float, yaw_deg: float,
                  acceptance_m: float, fly_through: bool) -> list[MissionItem]:
    """MAVSDK waypoints (lat/lon about home, on its tangent plane; relative altitude) at speed
    (m/s), heading yaw_deg.
    The acceptance radius (m) must stay below half the shortest leg, or the vehicle could count
    two waypoints as reached at once."""
    shortest = min(segment_lengths(points), default=math.inf)
    if not 0.0 < acceptance_m < 0.5 * shortest:
        raise ValueError(f"acceptance radius {acceptance_m:g} m must be in (0, {0.5 * shortest:.3g}) m")
    items = []
    for p in points:
        lat, lon = tangent_plane_to_lat_lon(p.north, p.east, home)
        items.append(MissionItem(latitude_deg=lat, longitude_deg=lon, relative_altitude_m=p.alt,
                                 speed_m_s=speed, is_fly_through=fly_through, loiter_time_s=0.0,
                                 acceptance_radius_m=acceptance_m, yaw_deg=yaw_deg))
    return items


async def fly_mission(v: Drone, points: Sequence[Waypoint], speed: float, acceptance_m: float,
                      fly_through: bool) -> None:
    """Upload points as a mission (before arming), take off to the first point's altitude, fly
    the mission, wait until it is finished, land."""
    h = v.state.home
    items = mission_items(points, GeoPoint(h.latitude_deg, h.longitude_deg, h.absolute_altitude_m), speed,
                          v.state.yaw_deg, acceptance_m, fly_through)
    await v.call(v.mission.upload_mission(MissionPlan(items)), "mission upload", CMD_SIM_S + 0.5 * len(items))
    v.log(f"uploaded {len(items)} waypoints ({path_length(points):.1f} m at {speed:g} m/s)")
    await take_off(v, points[0].alt)
    await v.command(v.mission.start_mission, "start mission")
    await v.wait_until(lambda: v.state.mode == FlightMode.MISSION, CMD_SIM_S, "switch to Mission",
                       abort=v.airborne_problem)
    n = len(items)
    await v.wait_until(lambda: v.state.mission == (n, n), budget(path_length(points) / speed) + WAYPOINT_SIM_S * n,
                       "fly the mission", abort=v.mode_problem(FlightMode.MISSION))
    if not await v.call(v.mission.is_mission_finished(), "is_mission_finished"):
        raise FlightError(f"mission progress is {n}/{n} but is_mission_finished() is False")
    v.log("mission finished")
    await land(v)


# --- command line and exit -------------------------------------------------------------------
def base_parser(doc: str) -> argparse.ArgumentParser:
    """A parser with the arguments every script takes; doc (the script's docstring) is the help."""
    p = argparse.ArgumentParser(description=doc, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--url", default="udpin://0.0.0.0:14540", help="MAVSDK connection URL (default %(default)s)")
    p.add_argument("--connect-timeout", type=float, default=CONNECT_WALL_S,
                   help="wall s for each connection wait (default %(default)g)")
    p.add_argument("--alt", type=float, default=PAPER.height, help="m above home (default %(default)g)")
    return p


def add_helix_args(p: argparse.ArgumentParser) -> None:
    """The helix's shape and speed; defaults reproduce the paper's (2 m radius, 20 s per turn,
    0.1 m/s climb for 45 s)."""
    p.add_argument("--radius", type=float, default=PAPER.radius, help="m (default %(default)g)")
    p.add_argument("--turns", type=float, default=HELIX_TURNS, help="(default %(default)g)")
    p.add_argument("--climb", type=float, default=HELIX_CLIMB, help="total climb, m (default %(default)g)")
    p.add_argument("--speed", type=float, default=HELIX_SPEED, help="path speed, m/s (default %(default).3f)")


def add_acceptance_arg(p: argparse.ArgumentParser) -> None:
    p.add_argument("--acceptance", type=float, default=ACCEPTANCE_M,
                   help="waypoint acceptance radius, m (default %(default)g)")


def fail(msg: str, code: int = EXIT_FAILED) -> NoReturn:
    """Print msg to stderr and exit with code at once (os._exit: no waiting for MAVSDK threads)."""
    print(f"FAILED: {msg}", file=sys.stderr, flush=True)
    sys.stdout.flush()
    os._exit(code)


def main(run: Callable[[argparse.Namespace], Awaitable[None]], parser: argparse.ArgumentParser,
         argv: Sequence[str] | None = None) -> NoReturn:
    """Parse argv, run the script's coroutine and exit: 0 on success, non-zero on any failure."""
    args = parser.parse_args(argv)
    loop = asyncio.new_event_loop()  # not asyncio.run(): it would join blocked executor threads
    try:
        loop.run_until_complete(run(args))
    except FlightError as e:
        fail(str(e))
    except MavsdkError as e:
        fail(f"MAVSDK: {e}")
    except KeyboardInterrupt:
        fail("interrupted", EXIT_INTERRUPTED)
    except Exception:  # noqa: BLE001 - any bug must still end the process with a failure code
        traceback.print_exc()
        fail("unexpected error")
    print("OK", flush=True)
    sys.stderr.flush()
    os._exit(EXIT_OK)
