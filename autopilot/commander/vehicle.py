"""A PX4-style vehicle: commander modes and navigator missions on top of the flight stack.

Commands behave as PX4 answers them (``notes/px4-protocol.md`` 2.5, ``mavsdk-compat.md`` 5-8)
and return ``(MAV_RESULT, reason)``: reason is '' when accepted, else a short text the MAVLink
link sends as STATUSTEXT. No sockets, no clocks: times are sim seconds, passed in.

Frames: the flight stack flies in W (z up, x east, y north, origin ``origin`` on the ground);
commands and missions come in WGS84 (altitudes AMSL, or relative to ``home`` by MAV_FRAME),
offboard setpoints in NED about ``origin`` (the frame of LOCAL_POSITION_NED). ``home`` is reset
to the vehicle's position on arming, as PX4 does.

Each mode runs as a job: a generator advanced once per step that plans navigator legs from the
current reference (``Navigator.stop`` first, so a mode change never steps the reference) and
waits for them to be flown.
"""
from __future__ import annotations

import math
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from autopilot.commander.arming import Phase
from autopilot.flight.stack import FlightStack
from autopilot.navigator.mission_item import MissionItem
from autopilot.commander.modes import Mode
from autopilot.flight.setpoints import SetpointTracker, at_rest
from autopilot.flight.trajectories import FlatSamples, Helix, TimeTrajectory
from coax_model import frames
from coax_model.frames import Home

ACCEPTED, TEMPORARILY_REJECTED, DENIED, UNSUPPORTED, FAILED = 0, 1, 2, 3, 4  # MAV_RESULT
ON_GROUND, IN_AIR, TAKING_OFF, LANDING = 1, 2, 3, 4  # MAV_LANDED_STATE
NO_MISSION, NOT_STARTED, ACTIVE, PAUSED, COMPLETE = 1, 2, 3, 4, 5  # MISSION_STATE
SEVERITY_WARNING, SEVERITY_INFO = 4, 6  # MAV_SEVERITY
NAV_WAYPOINT, NAV_LOITER_TIME, NAV_RTL, NAV_LAND, NAV_TAKEOFF, NAV_DELAY = 16, 19, 20, 21, 22, 93
DO_JUMP, DO_CHANGE_SPEED = 177, 178
RELATIVE_FRAMES = (3, 6, 10, 11)  # GLOBAL_RELATIVE_ALT(_INT), GLOBAL_TERRAIN_ALT(_INT): the ground is flat
AMSL_FRAMES = (0, 5)  # GLOBAL, GLOBAL_INT

ACCEL = 0.5  # m/s^2, peak acceleration of every leg and stop
MIN_TAKEOFF_M = 1.0  # a takeoff altitude below home + this means MIS_TAKEOFF_ALT
OFFBOARD_FRESH_S = 0.5  # the switch to Offboard needs a setpoint at most this old
OFFBOARD_CLIMB = 0.2  # m above the vehicle, or m/s up: an offboard setpoint that takes off
ORBIT_ACCEL = 1.0  # m/s^2, the orbit speed is limited to sqrt(this * radius)


@dataclass(frozen=True)
class _Setpoint:
    """An offboard setpoint in W (None: ignored by the type_mask), received at t (s)."""
    t: float
    pos: np.ndarray | None
    vel: np.ndarray | None
    acc: np.ndarray | None
    yaw: float | None


@dataclass(frozen=True, eq=False)
class _Mirrored(TimeTrajectory):
    """A trajectory reflected across the line y = y0 (W): a counter-clockwise circle flown clockwise."""
    traj: TimeTrajectory
    y0: float

    @property
    def duration(self) -> float:
        return self.traj.duration

    @property
    def tracking_start(self) -> float:
        return self.traj.tracking_start

    def sample(self, ts) -> FlatSamples:
        s = self.traj.sample(ts)
        d = np.array(s.derivs)
        d[:, :, 1] *= -1.0
        d[:, 0, 1] += 2.0 * self.y0
        return FlatSamples(d, s.yaw)


def _yaw_from_ned(yaw_ned: float) -> float:
    """Paper yaw (rad, from east, counter-clockwise) of a MAVLink heading (rad, from north, clockwise)."""
    return frames.euler_paper_from_ned(0.0, 0.0, yaw_ned)[2]


class Vehicle:
    """Modes, commands and missions of one vehicle; ``step`` at the controller rate.

    ``params`` is read by name at each use, so a parameter set applies at once.
    """

    def __init__(self, stack: FlightStack, params: Mapping[str, float], home: Home = Home()):
        self.stack, self.params = stack, params
        self.origin = home  # W / local NED origin, fixed
        self.home = home
        self.mode = Mode.HOLD
        self._items: list[MissionItem] = []
        self._seq = 0
        self._mission_state = NO_MISSION
        self._jumps: dict[int, int] = {}  # DO_JUMP index -> jumps done
        self._cruise: float | None = None  # DO_CHANGE_SPEED, m/s
        self._setpoint: _Setpoint | None = None
        self._job: Iterator[None] | None = None
        self._t = 0.0
        self._taking_off = False
        self._takeoff_alt = math.nan  # NAV_TAKEOFF's altitude (m AMSL) while disarmed, for the arming
        self._was_armed = False
        self._events: list[tuple[str, object]] = []

    # --- state for telemetry ----------------------------------------------------------------
    @property
    def armed(self) -> bool:
        return self.stack.commander.armed

    @property
    def landed_state(self) -> int:
        c = self.stack.commander
        if c.phase in (Phase.DISARMED, Phase.ARMED) or c.touched_down:
            return ON_GROUND
        if c.phase is Phase.LANDING:
            return LANDING
        return TAKING_OFF if self._taking_off else IN_AIR

    @property
    def mission_seq(self) -> int:
        return self._seq

    @property
    def mission_state(self) -> int:
        return self._mission_state

    def events(self) -> list[tuple[str, object]]:
        """What happened since the last call: ("statustext", (severity, text)), ("reached", seq),
        ("current", seq), ("mode", Mode), ("armed", bool)."""
        out, self._events = self._events, []
        return out

    # --- commands ---------------------------------------------------------------------------
    def arm(self, t: float, force: bool = False) -> tuple[int, str]:
        """ARM_DISARM p1 = 1: needs the estimator ready and, unless forced, the vehicle on the ground."""
        self._t = t
        if self.armed:
            return ACCEPTED, ""
        ok, why = self.stack.arm(t, force)
        if not ok:
            est = self.stack.estimator
            code = TEMPORARILY_REJECTED if est is not None and not est.ready else DENIED
            return code, f"Arming denied: {why}"
        self.home = self._geodetic(self.stack.q[:3])
        self._sync()
        if self.mode is Mode.TAKEOFF:
            self._run(self._takeoff_job(self._takeoff_alt))
        elif self.mode is Mode.MISSION and self._items:
            self._run(self._mission_job())
        elif self.mode is Mode.OFFBOARD and self._fresh_setpoint(t):
            self._run(self._offboard_job())
        else:
            if self.mode not in (Mode.HOLD, Mode.POSITION):
                self._set_mode(Mode.HOLD)
            self._hold()  # a forced arm in the air holds where it is
        return ACCEPTED, ""

    def disarm(self, t: float, force: bool = False) -> tuple[int, str]:
        """ARM_DISARM p1 = 0: on the ground only, unless forced."""
        self._t = t
        if not self.armed:
            return ACCEPTED, ""
        c = self.stack.commander
        if not (force or c.phase is Phase.ARMED or c.touched_down or self.stack.on_ground):
            return DENIED, "Disarming denied: not landed"
        c.disarm()
        self._sync()
        return ACCEPTED, ""

    def takeoff(self, t: float, alt_amsl_m: float = math.nan) -> tuple[int, str]:
        """NAV_TAKEOFF: climb in place to alt_amsl_m (NaN or below home + 1 m: MIS_TAKEOFF_ALT
        above home), then Hold. Disarmed: Takeoff mode, and the climb starts at arming."""
        self._t = t
        if not self.armed:  # as PX4: switch to Takeoff; arming next starts the climb (QGC's order)
            self._takeoff_alt = alt_amsl_m
            self._set_mode(Mode.TAKEOFF)
            return ACCEPTED, ""
        if self.stack.commander.touched_down:
            return TEMPORARILY_REJECTED, "Takeoff denied: landing"
        self._set_mode(Mode.TAKEOFF)
        self._run(self._takeoff_job(alt_amsl_m))
        return ACCEPTED, ""

    def land(self, t: float) -> tuple[int, str]:
        """NAV_LAND: land where the vehicle is, disarm COM_DISARM_LAND s after touchdown."""
        self._t = t
        self._set_mode(Mode.LAND)
        if self.armed:
            self._run(self._land_job())
        return ACCEPTED, ""

    def rtl(self, t: float) -> tuple[int, str]:
        """NAV_RETURN_TO_LAUNCH: climb to RTL_RETURN_ALT above home if lower, fly home, land."""
        self._t = t
        self._set_mode(Mode.RETURN)
        if self.armed:
            self._run(self._rtl_job())
        return ACCEPTED, ""

    def set_mode(self, t: float, mode: Mode) -> tuple[int, str]:
        """DO_SET_MODE to a PX4 custom mode; the same mode again changes nothing."""
        self._t = t
        if mode is self.mode:
            return ACCEPTED, ""
        if mode is Mode.MISSION and not self._items:
            return DENIED, "Mission denied: no mission"
        if mode is Mode.OFFBOARD and not self._fresh_setpoint(t):
            return TEMPORARILY_REJECTED, "Offboard denied: no recent setpoint"
        if mode is Mode.TAKEOFF and self.armed:
            return self.takeoff(t)
        if mode is Mode.LAND:
            return self.land(t)
        if mode is Mode.RETURN:
            return self.rtl(t)
        self._set_mode(mode)
        if not self.armed:
            return ACCEPTED, ""
        if mode is Mode.MISSION:
            self._run(self._mission_job())
        elif mode is Mode.OFFBOARD:
            self._run(self._offboard_job())
        else:
            self._hold()
        return ACCEPTED, ""

    def mission_start(self, t: float, first_seq: int = 0) -> tuple[int, str]:
        """MISSION_START: Mission mode from item first_seq, and arm."""
        self._t = t
        if not self._items:
            return DENIED, "Mission start denied: no mission"
        if not 0 <= first_seq < len(self._items):
            return DENIED, f"Mission start denied: no item {first_seq}"
        self._set_seq(first_seq)
        self._jumps = {}
        self._mission_state = NOT_STARTED
        self._set_mode(Mode.MISSION)
        if not self.armed:
            return self.arm(t)
        self._run(self._mission_job())
        return ACCEPTED, ""

    def reposition(self, t: float, lat_deg: float, lon_deg: float, alt_amsl_m: float,
                   yaw_rad: float = math.nan, speed_mps: float = math.nan) -> tuple[int, str]:
        """DO_REPOSITION (goto): Hold, flying to the point (NaN keeps that coordinate), turning
        to yaw_rad (MAVLink heading; NaN keeps it) at speed_mps (NaN: the cruise speed)."""
        self._t = t
        if not self.armed or not self._take_over():
            return TEMPORARILY_REJECTED, "Reposition denied: not flying"
        target = self._w(lat_deg, lon_deg, alt_amsl_m)
        yaw = _yaw_from_ned(yaw_rad) if math.isfinite(yaw_rad) else None
        speed = speed_mps if math.isfinite(speed_mps) and speed_mps > 0 else None
        self._set_mode(Mode.HOLD)
        self._run(self._goto(target, yaw, speed=speed))
        return ACCEPTED, ""

    def orbit(self, t: float, radius_m: float, speed_mps: float, lat_deg: float, lon_deg: float,
              alt_amsl_m: float) -> tuple[int, str]:
        """DO_ORBIT about the centre (NaN: the current position / altitude), radius > 0
        clockwise, < 0 counter-clockwise, at speed_mps (NaN: the cruise speed; limited to
        sqrt(ORBIT_ACCEL |radius|)). Reported as Position, as PX4's orbit."""
        self._t = t
        if not self.armed or not self._take_over():
            return TEMPORARILY_REJECTED, "Orbit denied: not flying"
        if not math.isfinite(radius_m) or abs(radius_m) < 0.1:
            return DENIED, "Orbit denied: radius must be at least 0.1 m"
        speed = speed_mps if math.isfinite(speed_mps) and speed_mps > 0 else self._p("MPC_XY_CRUISE")
        speed = min(abs(speed), math.sqrt(ORBIT_ACCEL * abs(radius_m)))
        self._set_mode(Mode.POSITION)
        self._run(self._orbit_job(self._w(lat_deg, lon_deg, alt_amsl_m), radius_m, speed))
        return ACCEPTED, ""

    def change_speed(self, t: float, speed_mps: float) -> tuple[int, str]:
        """DO_CHANGE_SPEED: the horizontal speed of the legs that follow (m/s; NaN or < 0: no change)."""
        self._t = t
        if not math.isfinite(speed_mps) or speed_mps < 0:
            return ACCEPTED, ""
        if speed_mps == 0:
            return DENIED, "Speed change denied: speed must be > 0"
        self._cruise = float(speed_mps)
        return ACCEPTED, ""

    def set_home(self, t: float, use_current: bool, lat_deg: float = math.nan, lon_deg: float = math.nan,
                 alt_amsl_m: float = math.nan) -> tuple[int, str]:
        """DO_SET_HOME: here, or the given point (NaN keeps that coordinate of the current home)."""
        self._t = t
        if use_current:
            self.home = self._geodetic(self.stack.q[:3])
        else:
            keep = lambda x, old: float(x) if math.isfinite(x) else old  # noqa: E731
            h = self.home
            self.home = Home(keep(lat_deg, h.lat_deg), keep(lon_deg, h.lon_deg), keep(alt_amsl_m, h.alt_m))
        return ACCEPTED, ""

    def set_mission(self, items: Sequence[MissionItem]) -> None:
        """An accepted mission upload ([] clears). Starts at the item marked current (else 0); a
        running mission goes on with the new one, an empty one leaves Mission for Hold."""
        self._items = list(items)
        self._jumps = {}
        self._cruise = None
        self._set_seq(next((i for i, it in enumerate(self._items) if it.current), 0))
        self._mission_state = NOT_STARTED if self._items else NO_MISSION
        if self.mode is Mode.MISSION:
            if not self._items:
                self._set_mode(Mode.HOLD)
                self._hold()
            elif self.armed:
                self._run(self._mission_job())

    def set_current(self, seq: int) -> bool:
        """MISSION_SET_CURRENT: fly item seq next (at once if the mission runs)."""
        if not 0 <= seq < len(self._items):
            return False
        self._set_seq(seq)
        if self.mode is Mode.MISSION and self.armed:
            self._run(self._mission_job())
        elif self._mission_state == COMPLETE:
            self._mission_state = NOT_STARTED
        return True

    def offboard_setpoint(self, t: float, pos_ned: np.ndarray | None = None, vel_ned: np.ndarray | None = None,
                          acc_ned: np.ndarray | None = None, yaw_rad: float | None = None) -> None:
        """SET_POSITION_TARGET_LOCAL_NED: NED about the origin (m, m/s, m/s^2), MAVLink heading
        (rad); None = ignored by the type_mask."""
        w = lambda v: None if v is None else frames.ned_to_enu(np.asarray(v, dtype=float))  # noqa: E731
        yaw = None if yaw_rad is None or not math.isfinite(yaw_rad) else _yaw_from_ned(yaw_rad)
        self._setpoint = _Setpoint(t, w(pos_ned), w(vel_ned), w(acc_ned), yaw)

    def step(self, t: float) -> np.ndarray:
        """The command [tau_p, tau_r, w1, w2] for the period starting at t."""
        c = self.stack.commander
        c.disarm_after_land_s = self._p("COM_DISARM_LAND")
        c.disarm_preflight_s = self._p("COM_DISARM_PRFLT")
        self._t = t
        self._advance()
        phase = c.phase
        u = self.stack.step(t)
        if phase is not Phase.DISARMED and not c.armed:
            self._say("Disarmed: no takeoff" if phase is Phase.ARMED else "Landed: disarmed", SEVERITY_INFO)
        self._sync()
        return u

    # --- jobs -------------------------------------------------------------------------------
    def _takeoff_job(self, alt_amsl_m: float) -> Iterator[None]:
        yield from self._climb(self._takeoff_z(alt_amsl_m))
        self._set_mode(Mode.HOLD)

    def _land_job(self) -> Iterator[None]:
        """Land here; wait for the touchdown (on the ground already: disarm after COM_DISARM_LAND)."""
        c = self.stack.commander
        if self._take_over():
            self.stack.land(self._t, self._p("MPC_LAND_SPEED"))
        elif c.phase is Phase.ARMED:
            t0 = self._t
            while self._t - t0 < self._p("COM_DISARM_LAND"):
                yield
            c.disarm()
        while self.armed and not c.touched_down:
            yield

    def _rtl_job(self) -> Iterator[None]:
        if self._take_over():
            home = self._w(self.home.lat_deg, self.home.lon_deg, self.home.alt_m)
            z = max(self._ref().pos[2], home[2] + self._p("RTL_RETURN_ALT"))
            yield from self._goto([math.nan, math.nan, z])
            yield from self._goto([home[0], home[1], math.nan])
        yield from self._land_job()

    def _orbit_job(self, center: np.ndarray, radius_m: float, speed: float) -> Iterator[None]:
        here = self._ref()
        c = np.where(np.isnan(center), here.pos, center)
        d = here.pos[:2] - c[:2]
        r = abs(radius_m)
        out = d / np.linalg.norm(d) if np.linalg.norm(d) > 1e-6 else np.array([1.0, 0.0])
        start = np.array([*(c[:2] + r * out), c[2]])
        yield from self._goto(start)
        cw = radius_m > 0
        mirror = lambda p: np.array([p[0], 2 * c[1] - p[1], p[2]]) if cw else p  # noqa: E731
        helix = Helix(center=mirror(c), radius=r, period=2 * math.pi * r / speed, climb_rate=0.0, t_start=self._t,
                      start_pos=mirror(start), yaw=self._ref().yaw, t_end=math.inf)
        self.stack.navigator.replace(self._t, _Mirrored(helix, float(c[1])) if cw else helix)

    def _offboard_job(self) -> Iterator[None]:
        c, nav = self.stack.commander, self.stack.navigator
        self._take_over()
        tracker: SetpointTracker | None = None
        while True:
            sp = self._setpoint
            if sp is None or self._t - sp.t > self._p("COM_OF_LOSS_T"):
                self._say("Offboard setpoints lost: switching to Hold", SEVERITY_WARNING)
                self._set_mode(Mode.HOLD)
                self._hold()
                return
            if c.phase is Phase.ARMED and self._wants_climb(sp):
                c.takeoff()
            if c.phase is Phase.FLYING:
                if tracker is None:
                    tracker = SetpointTracker(self._ref(), self._t, nav.dt or 0.004)
                    nav.replace(self._t, tracker)
                tracker.set_target(sp.pos, sp.vel, sp.acc, sp.yaw, self._p("MPC_XY_VEL_MAX"), *self._speeds()[1:])
            yield

    def _mission_job(self) -> Iterator[None]:
        if self._mission_state == COMPLETE:
            self._set_seq(0)
            self._jumps = {}
        self._mission_state = ACTIVE
        while True:
            nxt = yield from self._mission_item(self._seq, self._items[self._seq])
            if nxt is None:
                return
            if nxt >= len(self._items):
                self._mission_state = COMPLETE
                self._say("Mission finished" + (", loitering" if self.landed_state == IN_AIR else ""),
                          SEVERITY_INFO)
                return
            self._set_seq(nxt)

    def _mission_item(self, i: int, item: MissionItem) -> Iterator[None]:
        """Fly item i; return the index of the next item, or None if the mission hands over."""
        cmd, c = item.command, self.stack.commander
        if cmd == DO_CHANGE_SPEED:
            if item.param2 > 0:
                self._cruise = float(item.param2)
            return i + 1
        if cmd == DO_JUMP:
            target, repeat, done = int(item.param1), int(item.param2), self._jumps.get(i, 0)
            if 0 <= target < len(self._items) and (repeat < 0 or done < repeat):
                self._jumps[i] = done + 1
                return target
            return i + 1
        if cmd not in (NAV_WAYPOINT, NAV_LOITER_TIME, NAV_RTL, NAV_LAND, NAV_TAKEOFF, NAV_DELAY):
            self._say(f"Mission item {i}: command {cmd} not supported, skipped", SEVERITY_WARNING)
            return i + 1
        if cmd == NAV_RTL:
            self._reached(i)
            self._mission_state = COMPLETE
            self._set_mode(Mode.RETURN)
            self._run(self._rtl_job())
            return None
        target = self._item_position(item)
        if target is None:
            self._say(f"Mission item {i}: frame {item.frame} not supported, skipped", SEVERITY_WARNING)
            return i + 1
        if cmd == NAV_TAKEOFF:
            alt = item.z if item.frame in AMSL_FRAMES else self.home.alt_m + item.z
            yield from self._climb(self._takeoff_z(alt))
        elif cmd != NAV_DELAY:
            if c.phase is Phase.ARMED:  # armed on the ground: climb to MIS_TAKEOFF_ALT first, as PX4
                yield from self._climb(self._takeoff_z(math.nan))
            if cmd == NAV_LAND:
                yield from self._goto([target[0], target[1], math.nan])
                yield from self._land_job()
                self._reached(i)
                return len(self._items)
            radius = item.param2 if cmd == NAV_WAYPOINT and item.param2 > 0 else None
            yaw = _yaw_from_ned(math.radians(item.param4)) if cmd == NAV_WAYPOINT and math.isfinite(item.param4) else None
            yield from self._goto(target, yaw, radius)
        t0 = self._t
        while self._t - t0 < max(item.param1, 0.0):  # hold / loiter / delay time
            yield
        self._reached(i)
        return i + 1

    # --- building blocks --------------------------------------------------------------------
    def _climb(self, z: float) -> Iterator[None]:
        """Take off (from the ground) or climb in place to z (m, W)."""
        if self.stack.commander.phase is Phase.ARMED:
            q = self.stack.q
            target = np.array([q[0], q[1], z])
            self._taking_off = True
            self.stack.takeoff(self._t, z - q[2], self._p("MPC_Z_VEL_MAX_UP"))
            while not self._arrived(target, self._p("NAV_ACC_RAD")):
                yield
            self._taking_off = False
        else:
            yield from self._goto([math.nan, math.nan, z])

    def _goto(self, target, yaw: float | None = None, radius: float | None = None,
              speed: float | None = None) -> Iterator[None]:
        """Stop, fly to target (m, W; NaN: keep) and wait until the reference has arrived and the
        vehicle is within radius (m; default NAV_ACC_RAD)."""
        if not self._take_over():
            return
        xy, up, down = self._speeds()
        _, p1 = self.stack.navigator.go(self._t, np.asarray(target, dtype=float), speed or xy, up, down, ACCEL, yaw)
        r = radius if radius is not None else self._p("NAV_ACC_RAD")
        while not self._arrived(p1, r):
            yield

    def _arrived(self, p: np.ndarray, radius: float) -> bool:
        ref = self._ref()
        return (float(np.linalg.norm(ref.pos - p)) < 1e-6 and at_rest(ref)
                and float(np.linalg.norm(self.stack.q[:3] - p)) <= radius)

    def _hold(self) -> None:
        """Stop where the reference is and hover (nothing to do on the ground)."""
        self._job = None
        if self.armed and self._take_over():
            self.stack.navigator.stop(self._t, ACCEL)

    def _take_over(self) -> bool:
        """Flying (a landing that has not touched down is aborted)?"""
        c = self.stack.commander
        c.resume()
        return c.phase is Phase.FLYING

    def _run(self, job: Iterator[None]) -> None:
        self._job = job
        self._advance()

    def _advance(self) -> None:
        job = self._job
        if job is None:
            return
        try:
            next(job)
        except StopIteration:
            if self._job is job:
                self._job = None

    def _sync(self) -> None:
        """Report an arming change; a disarm ends the job."""
        if self.armed == self._was_armed:
            return
        self._was_armed = self.armed
        self._events.append(("armed", self.armed))
        if not self.armed:
            self._job = None
            self._taking_off = False
            if self._mission_state == ACTIVE:
                self._mission_state = PAUSED

    def _set_mode(self, mode: Mode) -> None:
        if mode is self.mode:
            return
        if self.mode is Mode.MISSION and self._mission_state == ACTIVE:
            self._mission_state = PAUSED
        self.mode = mode
        self._events.append(("mode", mode))

    def _set_seq(self, seq: int) -> None:
        if seq != self._seq:
            self._seq = seq
            self._events.append(("current", seq))

    def _reached(self, i: int) -> None:
        self._events.append(("reached", i))

    def _say(self, text: str, severity: int) -> None:
        self._events.append(("statustext", (severity, text)))

    def _p(self, name: str) -> float:
        return float(self.params[name])

    def _speeds(self) -> tuple[float, float, float]:
        """Horizontal (DO_CHANGE_SPEED or MPC_XY_CRUISE), up and down speed limits, m/s."""
        xy = self._cruise if self._cruise is not None else self._p("MPC_XY_CRUISE")
        return xy, self._p("MPC_Z_VEL_MAX_UP"), self._p("MPC_Z_VEL_MAX_DN")

    def _ref(self):
        return self.stack.navigator.reference(self._t)

    def _fresh_setpoint(self, t: float) -> bool:
        return self._setpoint is not None and t - self._setpoint.t <= OFFBOARD_FRESH_S

    def _wants_climb(self, sp: _Setpoint) -> bool:
        z = self.stack.q[2]
        return ((sp.pos is not None and sp.pos[2] > z + OFFBOARD_CLIMB)
                or (sp.pos is None and sp.vel is not None and sp.vel[2] > OFFBOARD_CLIMB)
                or (sp.pos is None and sp.vel is None and sp.acc is not None and sp.acc[2] > OFFBOARD_CLIMB))

    def _takeoff_z(self, alt_amsl_m: float) -> float:
        """W height (m) of a takeoff to alt_amsl_m (NaN or below home + MIN_TAKEOFF_M:
        MIS_TAKEOFF_ALT above home)."""
        h = self.home
        if not math.isfinite(alt_amsl_m) or alt_amsl_m < h.alt_m + MIN_TAKEOFF_M:
            alt_amsl_m = h.alt_m + self._p("MIS_TAKEOFF_ALT")
        return float(self._w(h.lat_deg, h.lon_deg, alt_amsl_m)[2])

    def _item_position(self, item: MissionItem) -> np.ndarray | None:
        """W position (m) of a nav item; NaN where it keeps the current one (lat/lon 0/0, alt
        NaN); None for a frame without a global position."""
        if item.frame in RELATIVE_FRAMES:
            alt = self.home.alt_m + item.z
        elif item.frame in AMSL_FRAMES:
            alt = item.z
        else:
            return None
        here = item.x == 0 and item.y == 0
        return self._w(math.nan if here else item.lat_deg, math.nan if here else item.lon_deg, alt)

    def _w(self, lat_deg: float, lon_deg: float, alt_m: float) -> np.ndarray:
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

    def _geodetic(self, pos_w: np.ndarray) -> Home:
        return Home(*frames.ned_to_geodetic(frames.enu_to_ned(pos_w), self.origin))
