"""Airframe file (TOML): masses, inertias, offsets, coefficients, actuator limits, contact,
aerodynamics, the battery, and the simulated sensors' rates and error models.

``load_airframe(path)`` validates the file and returns a frozen :class:`Airframe`; a missing
key (other than the few with a default, e.g. ``servo.disarmed``), an unknown key, a wrong
type, a value outside its physical range (masses, lengths, inertias, hinge stops), or
actuators that cannot hold the vehicle (``check_authority``) raise :class:`AirframeError`
naming the key and the file (docs/model.md, "What the loader accepts"). Units are SI (sensor
keys name any other unit: ``_g``, ``_dps``, ``_deg``, ``_gauss``); frames as in ``frames``.
"""
from __future__ import annotations

import dataclasses
import math
import tomllib
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np

from coax_model.dynamics import hover_input

DEFAULT_AIRFRAME = Path(__file__).with_name("airframes") / "paper.toml"


class AirframeError(ValueError):
    """A broken airframe file; the message names the file and the key."""


SEA_LEVEL_AIR_DENSITY = 1.225  # ISA sea-level air density, kg/m^3


@dataclass(frozen=True)
class Environment:
    g: float  # gravitational acceleration, m/s^2
    air_density: float = SEA_LEVEL_AIR_DENSITY  # kg/m^3 (optional key), for [aero]'s body drag


@dataclass(frozen=True)
class RigidBody:
    mass: float  # kg
    inertia: tuple[float, float, float]  # principal moments in the body's own frame, kg m^2
    # The main body's only (optional key of [body]; the other bodies refuse it): where its CoM
    # sits from the point the model puts it at (on the hinge line), m in B (FLU). The plant
    # applies the gravity moment this causes (sitl/plant.py, docs/model.md "CoM offset").
    com_offset: tuple[float, float, float] = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class Geometry:
    d1: float  # s1 CoM (roll hinge) -> motor-assembly CoM, m
    d2: float  # pitch hinge -> s1 CoM, m
    d3: float  # body CoM -> pitch hinge, m


@dataclass(frozen=True)
class Rotor:
    kf: float  # thrust coefficient per rotor, N s^2
    kt: float  # reaction-torque coefficient per rotor, N m s^2
    w_max: float  # rotor speed limit, rad/s
    tau_up: float  # first-order lag time constant while spinning up, s
    tau_down: float  # ... while spinning down, s


SERVO_DISARMED_MODES = ("hold", "free")


@dataclass(frozen=True)
class Servo:
    tau_max: float  # servo torque saturation, N m
    limit_pitch: float  # theta_p hinge stop, rad (symmetric)
    limit_roll: float  # theta_r hinge stop, rad (symmetric)
    stop_stiffness: float  # N m/rad beyond a stop
    stop_damping: float  # N m s/rad beyond a stop
    # What the powered servos do while the vehicle is disarmed (the simulator applies it,
    # sitl/core.py): "hold" = hold the hinge at centre with the servo's own position loop,
    # tau = -disarmed_kp angle - disarmed_kd rate (clipped to tau_max, at the physics rate);
    # "free" = no torque (an unpowered servo). Optional keys; these are the defaults.
    disarmed: str = "hold"
    disarmed_kp: float = 2.0  # N m/rad
    disarmed_kd: float = 0.1  # N m s/rad


@dataclass(frozen=True)
class Contact:
    """Ground contact (sitl/plant.py): the landing points (feet), the body's hull, the mast's
    hinge point (0, 0, d3) and points on the rotor disc's rim, each a spring-damper with friction.
    Touching with anything but a foot, or with a foot faster than crash_speed, is a crash."""
    points: tuple[tuple[float, float, float], ...]  # landing points (feet) in the body frame, m
    hull: tuple[tuple[float, float, float], ...]  # the body's hull (corners) in the body frame, m
    rotor_radius: float  # rotor disc radius, m
    rotor_height: float  # disc centre above the motor-assembly CoM along the motor z axis, m
    rotor_points: int  # contact points evenly spaced on the disc's rim
    crash_speed: float  # a foot touching down faster than this (normal speed) is a crash, m/s
    stiffness: float  # N/m per point
    damping: float  # N s/m per point
    friction: float  # Coulomb coefficient
    slip_speed: float  # regularisation speed of the friction law, m/s


@dataclass(frozen=True)
class Aero:
    """Aerodynamic forces on the airspeed v_a = v - air velocity (sitl/plant.py; RotorPy's
    multirotor model, docs/model.md "Aerodynamics"). Optional table: all zero without it (no
    aerodynamic force, the plant as before)."""
    body_cd_area: tuple[float, float, float] = (0.0, 0.0, 0.0)  # C_d A per body axis, m^2:
    # F_i = -1/2 rho C_dA_i |v_a| v_a,i in B, at the body CoM
    rotor_drag: float = 0.0  # k_d per rotor, N s^2/m: H = -k_d w v_a (in the disc plane), at the hub
    induced_k_z: float = 0.0  # k_z per rotor, N s^2/m: thrust kf w^2 - k_z w v_a (disc normal)


@dataclass(frozen=True)
class Wind:
    """The air the simulator flies this airframe in when no wind flag is given (sitl/wind.py,
    docs/model.md "Wind"). Optional table: still air without it. The autopilot ignores it."""
    steady_ned: tuple[float, float, float] = (0.0, 0.0, 0.0)  # the air's velocity, m/s NED (--wind)
    turbulence: str = ""  # "" (none), light, moderate or severe (--turbulence)

    @property
    def still(self) -> bool:
        return self.steady_ned == (0.0, 0.0, 0.0) and not self.turbulence


WIND_MAX_MPS = 40.0  # per axis, as --wind
TURBULENCE = ("light", "moderate", "severe")  # MIL-F-8785C's severities (sitl/wind.py gives each its W20)


@dataclass(frozen=True)
class Physics:
    rate_hz: float  # fixed integration rate, Hz


@dataclass(frozen=True)
class Battery:
    """The LiPo pack and the power drawn from it (the simulator's model, sitl/battery.py)."""
    cells: int  # in series
    capacity_mah: float
    v_charged: float  # open-circuit cell voltage when full, V
    v_empty: float  # open-circuit cell voltage when empty, V
    v_load_drop: float  # cell voltage drop at hover current (proportional to the current), V
    avionics_w: float  # power drawn with the rotors stopped, W
    hover_w_per_kg: float  # rotor power at hover per kg of vehicle, W/kg


@dataclass(frozen=True)
class NoiseModel:
    """Error model of one three-axis sensor, in the sensor's unit u (Gazebo's IMU model)."""
    noise_density: float  # white noise, u/sqrt(Hz); per-sample std = noise_density * sqrt(rate)
    random_walk: float  # bias driving noise, u/s/sqrt(Hz), of a first-order Gauss-Markov bias
    bias_tau: float  # correlation time of that bias, s
    turn_on_sigma: float  # constant bias drawn once at start, u (1-sigma per axis)


@dataclass(frozen=True)
class ImuSensor:
    rate_hz: float  # accel + gyro rate; also the sensor clock the other rates are scheduled on
    accel_range_g: float  # full scale, standard g (9.80665 m/s^2)
    gyro_range_dps: float  # full scale, deg/s
    adc_bits: int  # signed output word: step = full scale / 2**(adc_bits - 1)
    accel: NoiseModel  # m/s^2
    gyro: NoiseModel  # rad/s


@dataclass(frozen=True)
class BaroSensor:
    rate_hz: float
    noise_pa: float  # white noise on the pressure, Pa (1-sigma)
    drift_pa_per_s: float  # linear drift of the pressure reading, Pa/s


@dataclass(frozen=True)
class MagSensor:
    rate_hz: float
    declination_deg: float  # Earth field at home: east of true north, deg
    inclination_deg: float  # below the horizontal (positive down), deg
    strength_gauss: float  # total intensity, gauss
    noise: NoiseModel  # gauss


@dataclass(frozen=True)
class GpsSensor:
    rate_hz: float
    delay_s: float  # latency: a fix delivered at t is the position at t - delay_s
    pos_noise_h_m: float  # white position noise per horizontal axis (N, E), m (1-sigma)
    pos_noise_v_m: float  # white position noise, vertical, m
    vel_noise_mps: float  # white velocity noise per NED axis, m/s
    correlated_sigma_h_m: float  # Gauss-Markov position error per horizontal axis, m (steady std)
    correlated_sigma_v_m: float  # ... vertical, m
    correlated_tau_s: float  # its correlation time, s
    satellites: int


@dataclass(frozen=True)
class ServoEncoderSensor:
    rate_hz: float
    noise_rad: float  # white noise on each hinge angle, rad (1-sigma)
    resolution_bits: int  # counts per full turn = 2**resolution_bits


@dataclass(frozen=True)
class Sensors:
    imu: ImuSensor
    baro: BaroSensor
    mag: MagSensor
    gps: GpsSensor
    servo: ServoEncoderSensor


@dataclass(frozen=True)
class Airframe:
    name: str
    environment: Environment
    body: RigidBody
    arm_s2: RigidBody
    arm_s1: RigidBody
    motor: RigidBody
    geometry: Geometry
    rotor: Rotor
    servo: Servo
    contact: Contact
    physics: Physics
    battery: Battery
    sensors: Sensors
    aero: Aero = Aero()
    wind: Wind = Wind()
    source: str = "<built-in>"

    @property
    def total_mass(self) -> float:
        """Sum of the four bodies' masses, kg."""
        return self.body.mass + self.arm_s2.mass + self.arm_s1.mass + self.motor.mass

    @property
    def hub_height(self) -> float:
        """The rotor hub (disc centre, where the aerodynamic rotor forces act) from the roll hinge
        along the motor z axis, m: d1 + contact.rotor_height."""
        return self.geometry.d1 + self.contact.rotor_height

    @property
    def rest_height(self) -> float:
        """Body-CoM height (m) at which the level vehicle rests in static equilibrium on its
        lowest landing points (servos centred, rotors off)."""
        c = self.contact
        lowest = min(pt[2] for pt in c.points)
        n = sum(1 for pt in c.points if pt[2] == lowest)
        return -lowest - self.total_mass * self.environment.g / (n * c.stiffness)

    def dynamics_params(self) -> np.ndarray:
        """Parameter vector in the order of ``_generated.PARAM_NAMES``."""
        b = [self.body, self.arm_s2, self.arm_s1, self.motor]
        g = self.geometry
        return np.array([self.environment.g, *(x.mass for x in b), *(i for x in b for i in x.inertia),
                         g.d1, g.d2, g.d3, self.rotor.kf, self.rotor.kt], dtype=float)

    def replace(self, **sections: Any) -> Airframe:
        """A copy with whole sections replaced (e.g. ``body=RigidBody(...)``)."""
        return dataclasses.replace(self, **sections)

    def scaled(self, mass: float = 1.0, inertia: float = 1.0) -> Airframe:
        """A copy with every body's mass and inertia scaled (model-error studies)."""
        def sc(rb: RigidBody) -> RigidBody:
            ixx, iyy, izz = rb.inertia
            return dataclasses.replace(rb, mass=rb.mass * mass, inertia=(ixx * inertia, iyy * inertia, izz * inertia))
        return self.replace(body=sc(self.body), arm_s2=sc(self.arm_s2), arm_s1=sc(self.arm_s1),
                            motor=sc(self.motor), name=f"{self.name}*m{mass:g}*I{inertia:g}")

    def com_shifted(self, dx: float, dy: float, dz: float = 0.0) -> Airframe:
        """A copy whose main body's CoM sits (dx, dy, dz) m (B, FLU) farther from where the
        file puts it (``body.com_offset``; model-error studies). ValueError, one line, if a
        component is not finite or the result exceeds COM_OFFSET_MAX_M."""
        x, y, z = self.body.com_offset
        offset = (x + dx, y + dy, z + dz)
        if not all(math.isfinite(x) and abs(x) <= COM_OFFSET_MAX_M for x in offset):
            raise ValueError(f"a body CoM offset is finite and at most {COM_OFFSET_MAX_M:g} m per axis "
                             f"(got {list(offset)!r} m)")
        return self.replace(body=dataclasses.replace(self.body, com_offset=offset),
                            name=f"{self.name}+com({dx:g},{dy:g},{dz:g})")


_POSITIVE = {"g", "w_max", "tau_up", "tau_down", "tau_max", "stiffness", "rate_hz", "slip_speed",
             "rotor_radius", "rotor_points", "crash_speed",
             "bias_tau", "accel_range_g", "gyro_range_dps", "adc_bits", "strength_gauss",
             "correlated_tau_s", "satellites", "resolution_bits", "cells", "capacity_mah", "v_charged",
             "v_empty", "hover_w_per_kg", "air_density"}
_NON_NEGATIVE = {"disarmed_kp", "disarmed_kd", "stop_stiffness", "stop_damping", "damping", "friction",
                 "noise_density", "random_walk", "turn_on_sigma", "noise_pa", "delay_s",
                 "pos_noise_h_m", "pos_noise_v_m", "vel_noise_mps", "correlated_sigma_h_m",
                 "correlated_sigma_v_m", "noise_rad", "v_load_drop", "avionics_w"}
# Physical plausibility (docs/model.md, "What the loader accepts").
SIZE_MAX_M = 5.0  # every body lies within this distance of its own CoM, and every offset is shorter, m
DENSITY_MAX = 22_590.0  # osmium, the densest element: no body is denser, kg/m^3
AUTHORITY_MARGIN = 1.5  # an actuator must deliver this multiple of the static load it holds
COM_OFFSET_MAX_M = 0.05  # |each component| of body.com_offset, m
_RANGES = {"mass": (1e-3, 1e3, "kg"),  # per body
           **{d: (1e-3, SIZE_MAX_M, "m") for d in ("d1", "d2", "d3")},  # d3 = 0: thrust has no lever arm
           **{lim: (1e-3, math.pi / 2, "rad") for lim in ("limit_pitch", "limit_roll")},
           # from a 40 mm micro-drone propeller (kf 3e-8, kt 7e-10) to beyond a 2 m heavy-lift rotor (kf 0.1)
           "kf": (1e-9, 10.0, "N s^2"), "kt": (1e-12, 10.0, "N m s^2"),
           # zero (off) up to a drag area of SIZE_MAX_M^2 at C_d = 1, and rotor coefficients as large as kf's bound
           "body_cd_area": (0.0, SIZE_MAX_M**2, "m^2"),
           **{k: (0.0, 10.0, "N s^2/m") for k in ("rotor_drag", "induced_k_z")},
           # a few centimetres: the model has no CoM off the hinge line, only its gravity moment
           "com_offset": (-COM_OFFSET_MAX_M, COM_OFFSET_MAX_M, "m")}


def _convert(value: Any, typ: Any, key: str, src: str) -> Any:
    def fail(why: str) -> AirframeError:
        return AirframeError(f"{src}: key '{key}': {why} (got {value!r})")
    if typ is float or typ is int:
        if typ is int and (isinstance(value, bool) or not isinstance(value, int)):
            raise fail("expected an integer")
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise fail("expected a finite number")
        leaf = key.rsplit(".", 1)[-1].split("[", 1)[0]  # body_cd_area[0] is checked as body_cd_area
        if leaf in _POSITIVE and value <= 0:
            raise fail("must be positive")
        if leaf in _NON_NEGATIVE and value < 0:
            raise fail("must not be negative")
        if leaf in _RANGES and not _RANGES[leaf][0] <= value <= _RANGES[leaf][1]:
            lo, hi, unit = _RANGES[leaf]
            raise fail(f"must lie in [{lo:g}, {hi:g}] {unit}")
        return typ(value)
    if typ is str:
        if not isinstance(value, str):
            raise fail("expected a string")
        return value
    if typ == tuple[float, float, float]:
        if not isinstance(value, list) or len(value) != 3:
            raise fail("expected a list of 3 numbers")
        out = tuple(_convert(v, float, f"{key}[{i}]", src) for i, v in enumerate(value))
        if key.endswith("inertia") and min(out) <= 0:
            raise fail("moments of inertia must be positive")
        return out
    if typ == tuple[tuple[float, float, float], ...]:
        if not isinstance(value, list) or not value:
            raise fail("expected a non-empty list of [x, y, z] points")
        return tuple(_convert(v, tuple[float, float, float], f"{key}[{i}]", src) for i, v in enumerate(value))
    raise TypeError(typ)


def _build(cls: type, data: Any, prefix: str, src: str) -> Any:
    if not isinstance(data, dict):
        raise AirframeError(f"{src}: key '{prefix}': expected a table")
    names = {f.name for f in fields(cls) if f.name != "source"}
    unknown = sorted(set(data) - names)
    if unknown:
        raise AirframeError(f"{src}: unknown key '{prefix}{unknown[0]}'")
    kwargs = {}
    for f in fields(cls):
        if f.name == "source":
            continue
        key = f"{prefix}{f.name}"
        if f.name not in data:
            if f.default is not dataclasses.MISSING:  # an optional key
                continue
            raise AirframeError(f"{src}: missing key '{key}'")
        annotation = str(f.type)  # annotations are strings (postponed evaluation)
        sub = _SECTIONS.get(annotation)
        kwargs[f.name] = (_build(sub, data[f.name], key + ".", src) if sub
                          else _convert(data[f.name], _TYPES[annotation], key, src))
    return cls(**kwargs)


_SECTIONS = {cls.__name__: cls for cls in [
    Environment, RigidBody, Geometry, Rotor, Servo, Contact, Aero, Wind, Physics, Battery, NoiseModel, ImuSensor,
    BaroSensor, MagSensor, GpsSensor, ServoEncoderSensor, Sensors]}
_TYPES = {"float": float, "int": int, "str": str, "tuple[float, float, float]": tuple[float, float, float],
          "tuple[tuple[float, float, float], ...]": tuple[tuple[float, float, float], ...]}


def _check_sensors(s: Sensors, src: str) -> None:
    """Checks across keys: rates on the IMU's sensor clock, GPS delay a whole number of ticks."""
    def fail(key: str, value: float, why: str) -> AirframeError:
        return AirframeError(f"{src}: key 'sensors.{key}': {why} (got {value!r})")
    clock = s.imu.rate_hz
    for name in ("imu", "baro", "mag", "gps", "servo"):
        rate = getattr(s, name).rate_hz
        if not rate.is_integer():
            raise fail(f"{name}.rate_hz", rate, "must be a whole number of Hz")
        if rate > clock:
            raise fail(f"{name}.rate_hz", rate, f"must not exceed the IMU rate ({clock:g} Hz)")
    ticks = s.gps.delay_s * clock
    if abs(ticks - round(ticks)) > 1e-9:
        raise fail("gps.delay_s", s.gps.delay_s, f"must be a multiple of the IMU period 1/{clock:g} s")
    if abs(s.mag.inclination_deg) > 90.0:
        raise fail("mag.inclination_deg", s.mag.inclination_deg, "must lie in [-90, 90]")
    if abs(s.mag.declination_deg) > 180.0:
        raise fail("mag.declination_deg", s.mag.declination_deg, "must lie in [-180, 180]")


def _check_servo(s: Servo, src: str) -> None:
    if s.disarmed not in SERVO_DISARMED_MODES:
        raise AirframeError(f"{src}: key 'servo.disarmed': expected one of "
                            f"{', '.join(repr(m) for m in SERVO_DISARMED_MODES)} (got {s.disarmed!r})")


def _check_battery(b: Battery, src: str) -> None:
    if b.v_empty >= b.v_charged:
        raise AirframeError(f"{src}: key 'battery.v_empty': must be below battery.v_charged "
                            f"({b.v_charged:g} V) (got {b.v_empty!r})")


def _check_inertia(name: str, body: RigidBody, src: str) -> None:
    """Principal moments a rigid body can have: each at most the sum of the other two (triangle
    inequality), and their sum 2 ∫ r² dm between that of a ball of the body's mass at the
    density of osmium and 2 m SIZE_MAX_M² (all the mass SIZE_MAX_M from the CoM)."""
    m, moments = body.mass, sorted(body.inertia)
    trace = sum(moments)

    def fail(why: str) -> AirframeError:
        return AirframeError(f"{src}: key '{name}.inertia': {why} (got {list(body.inertia)!r})")
    if moments[2] > (moments[0] + moments[1]) * (1 + 1e-9):
        raise fail(f"no rigid body has these moments: the largest, {moments[2]:g} kg m^2, exceeds the sum of the "
                   f"other two, {moments[0] + moments[1]:g}")
    radius = (3 * m / (4 * math.pi * DENSITY_MAX)) ** (1 / 3)  # the densest ball of mass m
    lo, hi = 1.2 * m * radius**2, 2 * m * SIZE_MAX_M**2
    if trace < lo:
        raise fail(f"too small for {m:g} kg: Ixx + Iyy + Izz = {trace:g} kg m^2 is below {lo:.3g}, a ball "
                   f"of that mass at the density of osmium")
    if trace > hi:
        raise fail(f"too large for {m:g} kg: Ixx + Iyy + Izz = {trace:g} kg m^2 is above {hi:.3g}, all of "
                   f"it {SIZE_MAX_M:g} m from the CoM")


def check_authority(af: Airframe) -> None:
    """Actuators that can hold the vehicle, each with AUTHORITY_MARGIN: the rotors' thrust at
    w_max against the weight (thrust-to-weight (w_max / w_hover)^2), each servo's tau_max
    against the gravity torque of the assembly it swings, held at its stop with the body level
    (pitch: s1 and the motor assembly; roll: the motor assembly). Raises AirframeError naming
    the key and ``af.source``."""
    src, w_max = af.source, af.rotor.w_max
    w_hover = float(hover_input(af)[2])
    w_need = w_hover * math.sqrt(AUTHORITY_MARGIN)
    if w_max < w_need:
        why = (f"cannot hover: hover needs {w_hover:.1f} rad/s" if w_max <= w_hover else
               f"gives a thrust-to-weight ratio of {(w_max / w_hover) ** 2:.2f} (hover needs {w_hover:.1f} rad/s)")
        raise AirframeError(f"{src}: key 'rotor.w_max': rotor.w_max = {w_max:g} rad/s {why}; a thrust-to-weight "
                            f"ratio of {AUTHORITY_MARGIN:g} needs {w_need:.1f} rad/s")
    g, geo, s = af.environment.g, af.geometry, af.servo
    first_moments = {"pitch": (s.limit_pitch, af.arm_s1.mass * geo.d2 + af.motor.mass * (geo.d2 + geo.d1)),
                     "roll": (s.limit_roll, af.motor.mass * geo.d1)}  # kg m about the hinge
    for hinge, (limit, first_moment) in first_moments.items():
        hold = g * first_moment * math.sin(limit)
        if s.tau_max < AUTHORITY_MARGIN * hold:
            raise AirframeError(f"{src}: key 'servo.tau_max': servo.tau_max = {s.tau_max:g} N m cannot move the "
                                f"pendulum: holding it at its {hinge} stop ({math.degrees(limit):.0f} deg) takes "
                                f"{hold:.3g} N m, and a margin of {AUTHORITY_MARGIN:g} needs "
                                f"{AUTHORITY_MARGIN * hold:.3g} N m")


def parse_airframe(data: dict, source: str = "<dict>") -> Airframe:
    """Validate a parsed TOML document and build the airframe."""
    for name in ("arm_s2", "arm_s1", "motor"):  # RigidBody's com_offset is the main body's alone
        if isinstance(data.get(name), dict) and "com_offset" in data[name]:
            raise AirframeError(f"{source}: unknown key '{name}.com_offset' (a CoM offset is the main "
                                f"body's: body.com_offset)")
    af = dataclasses.replace(_build(Airframe, data, "", source), source=source)
    for name in ("body", "arm_s2", "arm_s1", "motor"):
        _check_inertia(name, getattr(af, name), source)
    _check_servo(af.servo, source)
    _check_battery(af.battery, source)
    _check_sensors(af.sensors, source)
    _check_wind(af.wind, source)
    check_authority(af)
    return af


def _check_wind(w: Wind, src: str) -> None:
    for i, v in enumerate(w.steady_ned):
        if not (math.isfinite(v) and abs(v) <= WIND_MAX_MPS):
            raise AirframeError(f"{src}: key 'wind.steady_ned[{i}]': must lie in [-{WIND_MAX_MPS:g}, "
                                f"{WIND_MAX_MPS:g}] m/s (got {v!r})")
    if w.turbulence not in ("", *TURBULENCE):
        raise AirframeError(f"{src}: key 'wind.turbulence': choose from {', '.join(TURBULENCE)} or \"\" "
                            f"(got {w.turbulence!r})")


def load_airframe(path: str | Path | None = None) -> Airframe:
    """Load and validate an airframe file; ``None`` loads the paper's default airframe."""
    path = Path(path) if path is not None else DEFAULT_AIRFRAME
    try:
        text = path.read_text()
    except OSError as e:
        raise AirframeError(f"{path}: cannot read airframe file: {e.strerror}") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise AirframeError(f"{path}: not valid TOML: {e}") from None
    return parse_airframe(data, str(path))
