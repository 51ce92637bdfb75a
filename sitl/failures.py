"""The failure state of one simulated vehicle: what MAV_CMD_INJECT_FAILURE (or a scheduled fault)
has broken, and how it changes the samples and the command (docs/failures.md). No I/O, no clock.

Units and types are MAVLink's FAILURE_UNIT / FAILURE_TYPE; which ones are applied is
``coax_link.failures``' table (``check``, shared with the autopilot). ``inject`` answers None (applied) or
one line saying why the simulator does not do it (never pretend). ``apply_samples(t, samples)``
maps the list ``SensorSuite.update`` (plus the BatterySample) returns, in its order; with no
failure active it returns the very list it was given (bit-identical flights).
``apply_command(cmd, state)`` maps [tau_p, tau_r, w1, w2] (N m, N m, rad/s) given the plant's
Euler state; a stuck servo is a plant option (``Plant.lock_hinges``), read from ``hinge_locks``.

Sensors (one instance each: instance 0 or 1) and what each type does to a sample:

- OFF: no sample. STUCK: the last sample before the injection, repeated at the sensor's rate.
- GARBAGE: uniform within the sensor's range (the *_RANGE constants), from the rng passed in.
- WRONG: the *_WRONG_* offset or scale below. SLOW: one sample in SLOW_FACTOR is kept.
- DELAYED: each sample comes DELAY_S (sim time) later, at the first tick at or after that.
- INTERMITTENT: each sample dropped with probability INTERMITTENT_DROP (one rng draw each).

Gyro and accel share the ImuSample, which carries the sensor clock (HIL_SENSOR id 0) and is
never dropped: a gyro or accel value that is not delivered is NaN in it (NOT_UPDATED). A sample
that comes late or repeated is stamped with the tick it is delivered at (the HIL_SENSOR of that
tick carries it). Every rng draw happens only while a GARBAGE or INTERMITTENT failure is active.
"""
from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field, replace

import numpy as np

from coax_link.failures import (  # noqa: F401 - the table
    ACCEL,
    ACTUATOR_TYPES,
    BARO,
    BATTERY,
    BATTERY_TYPES,
    DELAYED,
    GARBAGE,
    GPS,
    GYRO,
    INTERMITTENT,
    MAG,
    MOTOR,
    OFF,
    OK,
    SENSOR_TYPES,
    SENSORS,
    SERVO,
    SLOW,
    STUCK,
    WRONG,
    U,
    check,
    type_name,
    unit_name,
)
from coax_model.environment import isa_altitude_m
from coax_model.samples import BaroSample, BatterySample, GpsSample, ImuSample, MagSample, ServoSample

NOT_UPDATED = math.nan  # a gyro or accel value not delivered in this tick's ImuSample

# GARBAGE: the ranges the uniform draws span (gyro and accel: the IMU's configured full scale)
MAG_RANGE_GAUSS = 4.0  # +- per axis (a typical magnetometer's full scale)
BARO_RANGE_PA = (1000.0, 120000.0)  # 10..1200 mbar (MS5611's range); pressure_alt is its ISA altitude
BARO_TEMPERATURE_RANGE_C = (-40.0, 85.0)
GPS_ALT_RANGE_M = (-1000.0, 18000.0)  # AMSL; lat +-90 deg, lon +-180 deg
GPS_SPEED_RANGE_MPS = 515.0  # +- per NED axis (the COCOM limit, 1000 knots)

# WRONG: a fixed offset or scale per sensor
GYRO_WRONG_OFFSET_RADS = 0.1  # added to each axis, rad/s
ACCEL_WRONG_SCALE = 1.2  # multiplies the specific force
MAG_WRONG_OFFSET_GAUSS = 0.3  # added to each axis, gauss
BARO_WRONG_OFFSET_PA = -600.0  # added to the pressure (reads about 50 m high at sea level)
GPS_WRONG_NORTH_M = 100.0  # the fix moved north (lat + this / 6378137 m, in degrees)
# the reported state of charge, 0..1: critical (between PX4's BAT_CRIT_THR 0.07 and
# BAT_EMERGEN_THR 0.05); voltage and current stay true
BATTERY_WRONG_REMAINING = 0.06

SLOW_FACTOR = 4  # SLOW keeps one sample in this many (rate / 4)
DELAY_S = 0.3  # DELAYED: sim seconds
INTERMITTENT_DROP = 0.5  # INTERMITTENT: probability each sample is dropped
_EARTH_RADIUS_M = 6378137.0


@dataclass
class _Active:
    """One failed sensor channel."""
    type_: int
    stuck: object = None  # STUCK: the value repeated
    count: int = 0  # SLOW: samples seen since the injection
    queue: deque = field(default_factory=deque)  # DELAYED: (due time, value)


class Failures:
    """The failure state of one vehicle. ``rng`` (numpy Generator) feeds GARBAGE and
    INTERMITTENT; ``gyro_range_rads`` and ``accel_range_mps2`` are the IMU's full scales."""

    def __init__(self, rng: np.random.Generator, gyro_range_rads: float, accel_range_mps2: float):
        self._rng = rng
        self._range = {GYRO: gyro_range_rads, ACCEL: accel_range_mps2}
        self._sensors: dict[int, _Active] = {}
        self._last: dict[int, object] = {}  # the last value each sensor channel produced
        self._motors: dict[int, int] = {}  # rotor index 0/1 -> OFF or STUCK
        self._motor_hold: dict[int, float] = {}  # STUCK: rad/s (taken at the first command)
        self._servos: dict[int, int] = {}  # hinge index 0 pitch / 1 roll -> OFF or STUCK
        self._battery: int | None = None
        self.history: list[tuple[int, int, int]] = []  # (unit, type, instance) as applied

    # --- state ---------------------------------------------------------------------------
    def inject(self, unit: int, type_: int, instance: int) -> str | None:
        """Apply a failure (instance 0 = every instance); None, or why it is not simulated."""
        why = check(unit, type_, instance)
        if why is not None:
            return why
        self.history.append((unit, type_, instance))
        if unit in SENSORS:
            if type_ == OK:
                self._sensors.pop(unit, None)
            else:
                self._sensors[unit] = _Active(type_, stuck=self._last.get(unit))
        elif unit == BATTERY:
            self._battery = None if type_ == OK else type_
        else:
            table = self._motors if unit == MOTOR else self._servos
            for i in ((0, 1) if instance == 0 else (instance - 1,)):
                if unit == MOTOR:
                    self._motor_hold.pop(i, None)
                if type_ == OK:
                    table.pop(i, None)
                else:
                    table[i] = type_
        return None

    @property
    def any_active(self) -> bool:
        return bool(self._sensors or self._motors or self._servos or self._battery is not None)

    def active(self) -> list[str]:
        """The active failures, e.g. ["SENSOR_GPS OFF", "SYSTEM_MOTOR 2 OFF"] (for logs)."""
        out = [f"{unit_name(u)} {type_name(a.type_)}" for u, a in sorted(self._sensors.items())]
        out += [f"{unit_name(MOTOR)} {i + 1} {type_name(t)}" for i, t in sorted(self._motors.items())]
        out += [f"{unit_name(SERVO)} {i + 1} {type_name(t)}" for i, t in sorted(self._servos.items())]
        if self._battery is not None:
            out.append(f"{unit_name(BATTERY)} {type_name(self._battery)}")
        return out

    @property
    def hinge_locks(self) -> tuple[bool, bool]:
        """(pitch, roll) hinges locked by a stuck servo (``Plant.lock_hinges``)."""
        return self._servos.get(0) == STUCK, self._servos.get(1) == STUCK

    # --- commands ------------------------------------------------------------------------
    def apply_command(self, cmd: np.ndarray, state: np.ndarray) -> np.ndarray:
        """The command [tau_p, tau_r, w1, w2] the plant gets (``cmd`` itself when nothing is
        active, else modified in place): a rotor OFF is commanded 0 rad/s (the plant's lag spins
        it down), a rotor STUCK is commanded the speed state[16 + i] it had at the first command
        after the injection; a servo OFF or STUCK gives no torque (stuck: the hinge is locked)."""
        for i, t in self._motors.items():
            if t == OFF:
                cmd[2 + i] = 0.0
            else:
                cmd[2 + i] = self._motor_hold.setdefault(i, float(state[16 + i]))
        for i in self._servos:
            cmd[i] = 0.0
        return cmd

    # --- samples -------------------------------------------------------------------------
    def apply_samples(self, t: float, samples: list) -> list:
        """The samples of the tick at sim time t as the failures leave them, in the same order
        (IMU, servo, baro, mag, GPS, battery). Nothing active: ``samples`` itself."""
        last = self._last
        for s in samples:
            if isinstance(s, ImuSample):
                last[GYRO], last[ACCEL] = s.gyro_frd, s.accel_frd
            elif isinstance(s, BaroSample):
                last[BARO] = s
            elif isinstance(s, MagSample):
                last[MAG] = s
            elif isinstance(s, GpsSample):
                last[GPS] = s
        if not self.any_active:
            return samples
        by_kind = {type(s): s for s in samples}
        out: list = []
        imu = by_kind.get(ImuSample)
        if imu is not None:
            out.append(ImuSample(imu.t, self._value(t, ACCEL, imu.accel_frd), self._value(t, GYRO, imu.gyro_frd)))
        if ServoSample in by_kind:  # the hinge encoders: no failure reaches them
            out.append(by_kind[ServoSample])
        for cls, unit in ((BaroSample, BARO), (MagSample, MAG), (GpsSample, GPS)):
            s = self._value(t, unit, by_kind.get(cls))
            if s is not None:
                out.append(s)
        battery = by_kind.get(BatterySample)
        if battery is not None and self._battery != OFF:
            out.append(replace(battery, remaining=BATTERY_WRONG_REMAINING) if self._battery == WRONG else battery)
        return out

    def _value(self, t: float, unit: int, v):
        """What the channel delivers at t given the fresh value v (None: none due); the IMU's
        vectors never go missing: NaN instead."""
        a = self._sensors.get(unit)
        if a is not None:
            v = self._fail(t, unit, a, v)
        if v is None and unit in (GYRO, ACCEL):
            return np.full(3, NOT_UPDATED)
        return v

    def _fail(self, t: float, unit: int, a: _Active, v):
        type_ = a.type_
        if type_ == DELAYED:
            if v is not None:
                a.queue.append((t + DELAY_S, v))
            out = None
            while a.queue and a.queue[0][0] <= t + 1e-9:
                out = a.queue.popleft()[1]
            return _stamp(out, t)
        if v is None:
            return None
        if type_ == OFF:
            return None
        if type_ == STUCK:
            if a.stuck is None:
                a.stuck = v
            return _stamp(a.stuck, t)
        if type_ == GARBAGE:
            return self._garbage(unit, v)
        if type_ == WRONG:
            return _wrong(unit, v)
        if type_ == SLOW:
            a.count += 1
            return v if (a.count - 1) % SLOW_FACTOR == 0 else None
        # INTERMITTENT
        return None if self._rng.random() < INTERMITTENT_DROP else v

    def _garbage(self, unit: int, v):
        u = self._rng.uniform
        if unit in (GYRO, ACCEL):
            r = self._range[unit]
            return u(-r, r, 3)
        if unit == MAG:
            return MagSample(v.t, u(-MAG_RANGE_GAUSS, MAG_RANGE_GAUSS, 3))
        if unit == BARO:
            p = float(u(*BARO_RANGE_PA))
            return BaroSample(v.t, p, float(u(*BARO_TEMPERATURE_RANGE_C)), isa_altitude_m(p))
        return replace(v, lat_deg=float(u(-90.0, 90.0)), lon_deg=float(u(-180.0, 180.0)),
                       alt_m=float(u(*GPS_ALT_RANGE_M)),
                       vel_ned=u(-GPS_SPEED_RANGE_MPS, GPS_SPEED_RANGE_MPS, 3))


def _wrong(unit: int, v):
    if unit == GYRO:
        return v + GYRO_WRONG_OFFSET_RADS
    if unit == ACCEL:
        return v * ACCEL_WRONG_SCALE
    if unit == MAG:
        return MagSample(v.t, v.field_frd_gauss + MAG_WRONG_OFFSET_GAUSS)
    if unit == BARO:
        p = v.pressure_pa + BARO_WRONG_OFFSET_PA
        return replace(v, pressure_pa=p, pressure_alt_m=isa_altitude_m(p))
    return replace(v, lat_deg=v.lat_deg + math.degrees(GPS_WRONG_NORTH_M / _EARTH_RADIUS_M))


def _stamp(v, t: float):
    """v delivered at t: a sample gets t as its time; an IMU vector is what it is."""
    if v is None or isinstance(v, np.ndarray):
        return v
    return replace(v, t=t)
