"""The codec of the simulator link (PX4's simulator protocol, docs/protocol.md): the ONE place
where samples and commands become MAVLink message fields and back. Both processes import it.

Pure functions over pymavlink message objects; no sockets, no clock. Per message:

- ``encode_*(...) -> message``: fields exactly as PX4's ``simulator_mavlink`` reads them. Float
  fields are already rounded to float32, so packing them is exact and a message object equals
  what the peer's parser rebuilds from the bytes.
- ``decode_*(message) -> sample``: the receiving side (a parsed message in, our types out).
- ``quantize_*(x) = decode(encode(x))`` without bytes: what crossing the wire does to a value
  (float32 for HIL_SENSOR floats and normalised controls, integers for HIL_GPS). An in-process
  run that passes its samples through :func:`quantize_samples` and its commands through
  :func:`quantize_command` sees bit-identical values to a split run
  (tests/coax_link/test_wire.py proves it against real packed-and-parsed messages).

Framing of one sensor step (sim -> autopilot), see :func:`encode_step`: optional
HIL_STATE_QUATERNION (ground truth), optional HIL_GPS, optional DEBUG_VECT "SERVO_ENC" (hinge
encoders), optional BATTERY_STATUS, then HIL_SENSOR id 0, which closes the step and carries the
clock (BATTERY_STATUS has no time field: it is the step's). The autopilot
answers each HIL_SENSOR with one HIL_ACTUATOR_CONTROLS stamped with the same time_usec.

Frames and units on the wire: body FRD, NED, WGS84 (coax_model.frames); our samples already
use them (coax_model.samples). Times are simulation time: time_usec = round(t * 1e6).
"""
from __future__ import annotations

import math
import struct
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, TypeAlias, TypeVar

import numpy as np
from numpy.typing import ArrayLike
from pymavlink.dialects.v20 import common as mavlink

from coax_link import fastcodec
from coax_model import frames
from coax_model.airframe import Airframe
from coax_model.frames import Home
from coax_model.samples import BaroSample, BatterySample, GpsSample, ImuSample, MagSample, ServoSample, TruthSample

# --- identities and constants ------------------------------------------------------------
SIM_SYSTEM_ID = 1  # the simulator's MAVLink ids (Gazebo-classic's: 1 / 200)
SIM_COMPONENT_ID = 200
AUTOPILOT_COMPONENT_ID = mavlink.MAV_COMP_ID_AUTOPILOT1  # 1, PX4's and ours; the system id is 1 + instance
TCP_BASE_PORT = 4560  # the simulator listens on 4560 + instance
UDP_DEFAULT_PORT = 14560  # PX4's default simulator UDP port (the autopilot binds it)

MSG_HEARTBEAT = mavlink.MAVLINK_MSG_ID_HEARTBEAT  # 0
MSG_COMMAND_LONG = mavlink.MAVLINK_MSG_ID_COMMAND_LONG  # 76
MSG_PARAM_SET = mavlink.MAVLINK_MSG_ID_PARAM_SET  # 23
MSG_COMMAND_ACK = mavlink.MAVLINK_MSG_ID_COMMAND_ACK  # 77
MSG_HIL_ACTUATOR_CONTROLS = mavlink.MAVLINK_MSG_ID_HIL_ACTUATOR_CONTROLS  # 93
MSG_HIL_SENSOR = mavlink.MAVLINK_MSG_ID_HIL_SENSOR  # 107
MSG_HIL_GPS = mavlink.MAVLINK_MSG_ID_HIL_GPS  # 113
MSG_HIL_STATE_QUATERNION = mavlink.MAVLINK_MSG_ID_HIL_STATE_QUATERNION  # 115
MSG_BATTERY_STATUS = mavlink.MAVLINK_MSG_ID_BATTERY_STATUS  # 147
MSG_STATUSTEXT = mavlink.MAVLINK_MSG_ID_STATUSTEXT  # 253
MSG_DEBUG_VECT = mavlink.MAVLINK_MSG_ID_DEBUG_VECT  # 250
CMD_SET_MESSAGE_INTERVAL = mavlink.MAV_CMD_SET_MESSAGE_INTERVAL  # 511
CMD_INJECT_FAILURE = mavlink.MAV_CMD_INJECT_FAILURE  # 420

# HIL_SENSOR fields_updated: PX4 takes a sensor only when its whole group is set.
FIELDS_ACCEL = (mavlink.HIL_SENSOR_UPDATED_XACC | mavlink.HIL_SENSOR_UPDATED_YACC
                | mavlink.HIL_SENSOR_UPDATED_ZACC)  # 7
FIELDS_GYRO = (mavlink.HIL_SENSOR_UPDATED_XGYRO | mavlink.HIL_SENSOR_UPDATED_YGYRO
               | mavlink.HIL_SENSOR_UPDATED_ZGYRO)  # 56
FIELDS_MAG = (mavlink.HIL_SENSOR_UPDATED_XMAG | mavlink.HIL_SENSOR_UPDATED_YMAG
              | mavlink.HIL_SENSOR_UPDATED_ZMAG)  # 448
FIELDS_BARO = (mavlink.HIL_SENSOR_UPDATED_ABS_PRESSURE | mavlink.HIL_SENSOR_UPDATED_PRESSURE_ALT
               | mavlink.HIL_SENSOR_UPDATED_TEMPERATURE)  # 6656
FIELDS_DIFF_PRESSURE = mavlink.HIL_SENSOR_UPDATED_DIFF_PRESSURE  # 1024

# HIL_ACTUATOR_CONTROLS
MODE_CUSTOM = mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED  # 1 (PX4 always sets it)
MODE_ARMED = mavlink.MAV_MODE_FLAG_SAFETY_ARMED  # 128
FLAG_LOCKSTEP = mavlink.HIL_ACTUATOR_CONTROLS_FLAGS_LOCKSTEP  # 1
N_CONTROLS = 16
# channels of controls[]: rotor speeds in [0, 1] of w_max, servo torques in [-1, 1] of tau_max
CH_ROTOR1, CH_ROTOR2, CH_TAU_P, CH_TAU_R = 0, 1, 2, 3

SERVO_ENCODER_NAME = "SERVO_ENC"  # DEBUG_VECT.name of the hinge-encoder message

UINT16_MAX = 65535  # MAVLink's "unknown" in uint16 fields (BATTERY_STATUS.voltages, GPS eph/epv/cog)
INT16_MAX = 32767  # BATTERY_STATUS.temperature: unknown
UNKNOWN = -1  # BATTERY_STATUS current_battery, current_consumed, energy_consumed, battery_remaining

_INT16 = (-32768, 32767)
_INT32 = (-(2**31), 2**31 - 1)

# A parsed message: pymavlink's, or a fastcodec.FastMessage (same fields) from new_mavlink(fast=True).
Message: TypeAlias = mavlink.MAVLink_message | fastcodec.FastMessage
MessageT = TypeVar("MessageT", bound=mavlink.MAVLink_message)


# --- MAVLink framing helpers (encoder instance without a file) ------------------------------
def new_mavlink(src_system: int, src_component: int, fast: bool = False) -> mavlink.MAVLink:
    """A MAVLink 2 encoder/parser without a file: ``pack(mav, msg)`` to encode,
    ``mav.parse_buffer(data)`` on whole received buffers (never byte by byte). Bad bytes
    come back as ``MAVLink_bad_data`` items instead of raising (robust parsing). ``fast``:
    the per-step messages are parsed by ``fastcodec`` (FastMessage tuples, same fields)."""
    cls = fastcodec.FastMAVLink if fast else mavlink.MAVLink
    mav = cls(None, srcSystem=src_system, srcComponent=src_component)
    mav.robust_parsing = True
    return mav


def pack(mav: mavlink.MAVLink, msg: mavlink.MAVLink_message) -> bytes:
    """The bytes of ``msg`` from ``mav`` (sequence number advanced as ``MAVLink.send`` does)."""
    buf = msg.pack(mav)
    mav.seq = (mav.seq + 1) & 255
    return buf


# --- scalar helpers ------------------------------------------------------------------------
def time_usec(t: float) -> int:
    """Simulation time (s) as MAVLink time_usec."""
    return int(round(t * 1e6))


def _t(usec: int) -> float:
    return usec / 1e6


def _f32(x: float) -> float:
    """x rounded to float32, as a Python float (what packing and unpacking a float field does)."""
    return float(np.float32(x))


_F32x2 = struct.Struct("<2f")
_F32x4 = struct.Struct("<4f")
_F32x7 = struct.Struct("<7f")
_F32x12 = struct.Struct("<12f")


def _f32s(st: struct.Struct, *v: float) -> tuple[float, ...]:
    """Floats rounded to float32 (round to nearest even, as packing does); beyond float32's
    range they become +-inf (struct would raise)."""
    try:
        return st.unpack(st.pack(*v))
    except OverflowError:
        with np.errstate(over="ignore"):
            return tuple(np.array(v, dtype=np.float64).astype(np.float32).tolist())


def _f32_array(v: ArrayLike) -> np.ndarray:
    return np.asarray(v, dtype=np.float64).astype(np.float32).astype(np.float64)


def _clip_int(x: float, lo: int, hi: int) -> int:
    """x rounded, within [lo, hi] (+-inf to the ends; x must not be NaN)."""
    return lo if x <= lo else hi if x >= hi else int(round(x))


# --- MAVLink field types: any value fitted to its field ---------------------------------------
UINT8_MAX = 255  # GPS_RAW_INT.satellites_visible: unknown
INT_RANGES = {f"{u}int{bits}_t": (0, 2**bits - 1) if u else (-(2 ** (bits - 1)), 2 ** (bits - 1) - 1)
              for u in ("", "u") for bits in (8, 16, 32, 64)}  # MAVLink integer type -> (min, max)
FLOAT32_MAX = float(np.finfo(np.float32).max)


def saturate(x: float, kind: str, unknown: int | None = None) -> int:
    """x (in the field's unit) as a MAVLink integer of type ``kind`` ("int16_t", "uint32_t", ...):
    rounded and saturated to the type's range (+-inf to its ends). NaN gives ``unknown``, the
    field's invalid value where MAVLink defines one (UINT16_MAX, -1, ...), else 0; a known value
    saturates short of an invalid value at the type's end (a huge eph is not "unknown")."""
    lo, hi = INT_RANGES[kind]
    return _saturate(x, lo, hi, unknown)


def _saturate(x: float, lo: int, hi: int, unknown: int | None) -> int:
    if x != x:
        return 0 if unknown is None else unknown
    if unknown is not None:
        hi, lo = hi - (unknown == hi), lo + (unknown == lo)
    return lo if x <= lo else hi if x >= hi else int(round(x))


def float32(x: float) -> float:
    """x for a float field: beyond float32's range +-inf (packing would raise); NaN stays NaN."""
    return math.copysign(math.inf, x) if abs(x) > FLOAT32_MAX else float(x)


_AS_GIVEN, _FLOAT, _INT = 0, 1, 2


_PLANS: dict[type, tuple[tuple[str, int, int, int, int], ...]] = {}


def _field_plan(cls: type[mavlink.MAVLink_message]) -> tuple[tuple[str, int, int, int, int], ...]:
    """Per field of ``cls``, in its encoder's order: (name, how, min, max, array length)."""
    plan = _PLANS.get(cls)
    if plan is None:
        lengths = dict(zip(cls.ordered_fieldnames, cls.array_lengths, strict=True))  # in wire order
        how = {kind: _FLOAT if kind == "float" else _INT if kind in INT_RANGES else _AS_GIVEN  # char, double
               for kind in cls.fieldtypes}
        plan = _PLANS[cls] = tuple((name, how[kind], *INT_RANGES.get(kind, (0, 0)), lengths[name])
                                   for name, kind in zip(cls.fieldnames, cls.fieldtypes, strict=True))
    return plan


def fitted(cls: type[MessageT], *values: Any, unknown: Mapping[str, int] | None = None) -> MessageT:
    """A ``cls`` message (a pymavlink message class) from ``values`` given in its encoder's order,
    each fitted to its field's type: integers by ``saturate`` (``unknown``: field name -> that
    field's invalid value), floats by ``float32``, arrays element by element, text and doubles
    as given. So any state, however diverged (1e300, inf, NaN), makes a message that packs.
    Fields after ``values`` (extensions) keep their defaults."""
    plan = _field_plan(cls)
    if len(values) > len(plan):
        raise TypeError(f"{cls.__name__}: {len(values)} values for {len(plan)} fields")
    out: list[Any] = []
    for (name, how, lo, hi, n), v in zip(plan, values, strict=False):  # extensions may be left out
        if how == _INT:
            bad = unknown.get(name) if unknown else None
            out.append([_saturate(x, lo, hi, bad) for x in v] if n else _saturate(v, lo, hi, bad))
        elif how == _FLOAT:
            out.append([float32(x) for x in v] if n else float32(v))
        else:
            out.append(v)
    return cls(*out)


# --- HIL_SENSOR (#107): IMU every step, mag and baro when due --------------------------------
def encode_hil_sensor(imu: ImuSample, mag: MagSample | None = None,
                      baro: BaroSample | None = None) -> mavlink.MAVLink_hil_sensor_message:
    return mavlink.MAVLink_hil_sensor_message(*_hil_sensor_fields(imu, mag, baro))


def _hil_sensor_fields(imu: ImuSample, mag: MagSample | None, baro: BaroSample | None) -> tuple:
    """HIL_SENSOR id 0 for one sensor tick: accel (m/s^2, specific force) and gyro (rad/s) in
    body FRD; mag (gauss, FRD) and baro (abs_pressure hPa, pressure_alt m, temperature degC)
    only when given, with their whole fields_updated groups (ACCEL 7 | GYRO 56, MAG 448,
    BARO 6656). An accel or gyro vector with a NaN is not updated in this tick (a failed
    sensor, ``sitl.failures.NOT_UPDATED``): its group's bits are cleared. Fields of sensors not
    updated are 0. All samples must share the tick's time.
    """
    usec = time_usec(imu.t)
    fields = 0
    v: list[float] = []
    for vec, group in ((imu.accel_frd, FIELDS_ACCEL), (imu.gyro_frd, FIELDS_GYRO)):
        if _updated(vec):
            v += vec.tolist()
            fields |= group
        else:
            v += (0.0, 0.0, 0.0)
    if mag is not None:
        if time_usec(mag.t) != usec:
            raise ValueError(f"mag sample at t = {mag.t} s in the HIL_SENSOR of t = {imu.t} s")
        v += mag.field_frd_gauss.tolist()
        fields |= FIELDS_MAG
    else:
        v += (0.0, 0.0, 0.0)
    if baro is not None:
        if time_usec(baro.t) != usec:
            raise ValueError(f"baro sample at t = {baro.t} s in the HIL_SENSOR of t = {imu.t} s")
        v += (baro.pressure_pa / 100.0, baro.pressure_alt_m, baro.temperature_c)
        fields |= FIELDS_BARO
    else:
        v += (0.0, 0.0, 0.0)
    f = _f32s(_F32x12, *v)
    return (usec, *f[:10], 0.0, f[10], f[11], fields, 0)


def _updated(vec: np.ndarray) -> bool:
    """An IMU vector carries a value (no NaN: NaN is "not updated in this tick")."""
    return not np.isnan(vec).any()


_NOT_UPDATED = np.full(3, math.nan)  # (3,) an IMU vector not updated


def decode_hil_sensor(msg: Message) -> list:
    """The samples of one HIL_SENSOR in SensorSuite order: ImuSample, then BaroSample and
    MagSample if their whole groups are set (a partial group is ignored, as PX4 does). The
    ImuSample is always there (HIL_SENSOR id 0 is the sensor clock); its accel or gyro is NaN
    when that group is not (wholly) set."""
    t = _t(msg.time_usec)
    f = msg.fields_updated
    accel = np.array([msg.xacc, msg.yacc, msg.zacc]) if f & FIELDS_ACCEL == FIELDS_ACCEL else _NOT_UPDATED.copy()
    gyro = np.array([msg.xgyro, msg.ygyro, msg.zgyro]) if f & FIELDS_GYRO == FIELDS_GYRO else _NOT_UPDATED.copy()
    out: list = [ImuSample(t, accel, gyro)]
    if f & FIELDS_BARO == FIELDS_BARO:
        out.append(BaroSample(t, msg.abs_pressure * 100.0, msg.temperature, msg.pressure_alt))
    if f & FIELDS_MAG == FIELDS_MAG:
        out.append(MagSample(t, np.array([msg.xmag, msg.ymag, msg.zmag])))
    return out


def quantize_imu(s: ImuSample) -> ImuSample:
    """An IMU vector with a NaN arrives as all NaN (its group not updated)."""
    return ImuSample(_t(time_usec(s.t)), _quantize_imu_vector(s.accel_frd), _quantize_imu_vector(s.gyro_frd))


def _quantize_imu_vector(vec: np.ndarray) -> np.ndarray:
    return _f32_array(vec) if _updated(vec) else _NOT_UPDATED.copy()


def quantize_mag(s: MagSample) -> MagSample:
    return MagSample(_t(time_usec(s.t)), _f32_array(s.field_frd_gauss))


def quantize_baro(s: BaroSample) -> BaroSample:
    return BaroSample(_t(time_usec(s.t)), _f32(s.pressure_pa / 100.0) * 100.0, _f32(s.temperature_c),
                      _f32(s.pressure_alt_m))


# --- HIL_GPS (#113) --------------------------------------------------------------------------
def _u16_cm(x_m: float) -> int:
    if not math.isfinite(x_m):
        return UINT16_MAX
    return _clip_int(x_m * 100.0, 0, UINT16_MAX - 1)


def encode_hil_gps(s: GpsSample) -> mavlink.MAVLink_hil_gps_message:
    return mavlink.MAVLink_hil_gps_message(*_hil_gps_fields(s))


def _hil_gps_fields(s: GpsSample) -> tuple:
    """HIL_GPS as PX4 reads it: lat/lon degE7, alt mm (AMSL), eph/epv cm (PX4 reads them as
    cm, the spec says DOP x 100), vel (ground speed) cm/s, vn/ve/vd cm/s NED, cog cdeg
    [0, 36000) or 65535 when not moving, fix_type, satellites_visible; time_usec = the
    delivery time (sim time; Gazebo sends UTC here, PX4 only logs it). id 0, yaw 0 (none)."""
    v = s.vel_ned
    vn, ve, vd = (_saturate(x * 100.0, *_INT16, None) for x in (v[0], v[1], v[2]))
    speed = _saturate(math.hypot(v[0], v[1]) * 100.0, 0, UINT16_MAX - 1, None)
    cog = UINT16_MAX if speed == 0 else int(round(math.degrees(math.atan2(v[1], v[0])) * 100.0)) % 36000
    return (time_usec(s.t), int(s.fix_type), _saturate(s.lat_deg * 1e7, *_INT32, None),
            _saturate(s.lon_deg * 1e7, *_INT32, None), _saturate(s.alt_m * 1000.0, *_INT32, None),
            _u16_cm(s.eph_m), _u16_cm(s.epv_m), speed, vn, ve, vd, cog,
            min(int(s.satellites), 255), 0, 0)


def decode_hil_gps(msg: Message) -> GpsSample:
    def m(u16: int) -> float:
        return math.nan if u16 == UINT16_MAX else u16 / 100.0
    return GpsSample(_t(msg.time_usec), msg.lat / 1e7, msg.lon / 1e7, msg.alt / 1000.0,
                     np.array([msg.vn, msg.ve, msg.vd]) / 100.0, msg.fix_type, m(msg.eph), m(msg.epv),
                     msg.satellites_visible)


def quantize_gps(s: GpsSample) -> GpsSample:
    return decode_hil_gps(encode_hil_gps(s))  # integer fields: the object equals the parsed bytes


# --- hinge encoders: DEBUG_VECT (#250) "SERVO_ENC" --------------------------------------------
def encode_servo(s: ServoSample) -> mavlink.MAVLink_debug_vect_message:
    return mavlink.MAVLink_debug_vect_message(*_servo_fields(s))


_SERVO_NAME = SERVO_ENCODER_NAME.encode()


def _servo_fields(s: ServoSample) -> tuple:
    """DEBUG_VECT name "SERVO_ENC": x = theta_p, y = theta_r (rad, float32), z = 0, time_usec
    the sample's sim time. PX4's simulator protocol has no message for the hinge angles."""
    x, y = _f32s(_F32x2, *s.angles.tolist())
    return (_SERVO_NAME, time_usec(s.t), x, y, 0.0)


def decode_servo(msg: Message) -> ServoSample | None:
    """The encoder sample of a DEBUG_VECT "SERVO_ENC"; None for any other DEBUG_VECT."""
    if msg.name != SERVO_ENCODER_NAME:
        return None
    return ServoSample(_t(msg.time_usec), np.array([msg.x, msg.y]))


def quantize_servo(s: ServoSample) -> ServoSample:
    return ServoSample(_t(time_usec(s.t)), _f32_array(s.angles))


# --- BATTERY_STATUS (#147): the battery monitor ------------------------------------------------
_CELLS = 10  # BATTERY_STATUS.voltages
_CELL_MAX_MV = UINT16_MAX - 1


def encode_battery(s: BatterySample) -> mavlink.MAVLink_battery_status_message:
    return mavlink.MAVLink_battery_status_message(*battery_fields(s))


def known(x: float, scale: float, hi: int, unknown: int = UNKNOWN) -> int:
    """x * scale rounded and clamped to [0, hi]; ``unknown`` (MAVLink's -1 by default) if x is
    not finite."""
    return _clip_int(x * scale, 0, hi) if math.isfinite(x) else unknown


def battery_fields(s: BatterySample) -> tuple:
    """BATTERY_STATUS id 0, function ALL, type LIPO, temperature INT16_MAX (unknown); the pack
    voltage in voltages[0], mV (cell voltages unknown: the other cells UINT16_MAX; above
    65534 mV the rest goes to voltages[1], as the spec says); current_battery cA,
    current_consumed mAh, battery_remaining %; energy_consumed -1 (unknown); time_remaining,
    charge_state, voltages_ext, mode, fault_bitmask 0 (not provided). A NaN is sent as the
    field's unknown value."""
    cells = [UINT16_MAX] * _CELLS
    if math.isfinite(s.voltage_v):
        mv = _clip_int(s.voltage_v * 1000.0, 0, 2 * _CELL_MAX_MV)
        cells[0] = min(mv, _CELL_MAX_MV)
        if mv > _CELL_MAX_MV:
            cells[1] = mv - _CELL_MAX_MV
    return (0, mavlink.MAV_BATTERY_FUNCTION_ALL, mavlink.MAV_BATTERY_TYPE_LIPO, INT16_MAX, cells,
            known(s.current_a, 100.0, _INT16[1]), known(s.used_mah, 1.0, 2**31 - 1), UNKNOWN,
            known(s.remaining, 100.0, 100), 0, 0, [0, 0, 0, 0], 0, 0)


def decode_battery(msg: Message, step_usec: int) -> BatterySample:
    """The BatterySample of a BATTERY_STATUS sent in the step of ``step_usec`` (the message
    has no time of its own); unknown fields become NaN."""
    def known(x: int, scale: float) -> float:
        return math.nan if x == UNKNOWN else x / scale
    v0, v1 = msg.voltages[0], msg.voltages[1]
    mv = math.nan if v0 == UINT16_MAX else v0 + (v1 if v0 == _CELL_MAX_MV and v1 != UINT16_MAX else 0)
    return BatterySample(_t(step_usec), mv / 1000.0, known(msg.current_battery, 100.0),
                         known(msg.current_consumed, 1.0), known(msg.battery_remaining, 100.0))


def quantize_battery(s: BatterySample) -> BatterySample:
    return decode_battery(encode_battery(s), time_usec(s.t))  # integer fields


# --- one sensor step --------------------------------------------------------------------------
SAMPLE_ORDER = (ImuSample, ServoSample, BaroSample, MagSample, GpsSample, BatterySample)  # SimulatorCore's
_RANK = {cls: i for i, cls in enumerate(SAMPLE_ORDER)}


def encode_step(samples: list) -> list[mavlink.MAVLink_message]:
    """The messages of one sensor tick's samples (``SimulatorCore.sensor_step``'s list), in wire
    order: HIL_GPS (if a fix is due), DEBUG_VECT SERVO_ENC (if due), BATTERY_STATUS (if due),
    then HIL_SENSOR id 0, which closes the step. The tick must have an ImuSample (the IMU sets
    the sensor clock); a BatterySample must have the tick's time."""
    return [mavlink.mavlink_map[mid](*fields) for mid, fields in _step_fields(samples)]


def step_frames(mav: mavlink.MAVLink, samples: list, truth: TruthSample | None = None,
                home: Home = Home()) -> bytes:
    """The bytes of one sensor step from ``mav``: HIL_STATE_QUATERNION of ``truth`` if given,
    then ``encode_step(samples)``; the same bytes as packing those messages with ``pack``, built
    by ``fastcodec`` without message objects."""
    frames_ = ([fastcodec.pack(mav, MSG_HIL_STATE_QUATERNION, _ground_truth_fields(truth, home))]
               if truth is not None else [])
    frames_ += [fastcodec.pack(mav, mid, fields) for mid, fields in _step_fields(samples)]
    return b"".join(frames_)


def _step_fields(samples: list) -> list[tuple[int, tuple]]:
    """(message id, constructor fields) of encode_step's messages, in wire order."""
    imu = mag = baro = None
    gps, servo, battery = [], [], []
    for s in samples:
        if isinstance(s, ImuSample):
            imu = s
        elif isinstance(s, MagSample):
            mag = s
        elif isinstance(s, BaroSample):
            baro = s
        elif isinstance(s, GpsSample):
            gps.append((MSG_HIL_GPS, _hil_gps_fields(s)))
        elif isinstance(s, ServoSample):
            servo.append((MSG_DEBUG_VECT, _servo_fields(s)))
        elif isinstance(s, BatterySample):
            battery.append(s)
        else:
            raise TypeError(f"not a sensor sample: {s!r}")
    if imu is None:
        raise ValueError("a sensor step needs an ImuSample (HIL_SENSOR carries the clock)")
    for b in battery:
        if time_usec(b.t) != time_usec(imu.t):
            raise ValueError(f"battery sample at t = {b.t} s in the step of t = {imu.t} s")
    return (gps + servo + [(MSG_BATTERY_STATUS, battery_fields(b)) for b in battery]
            + [(MSG_HIL_SENSOR, _hil_sensor_fields(imu, mag, baro))])


def decode_message(msg: Message, step_usec: int | None = None) -> list:
    """Sensor samples carried by one message ([] for a message that carries none); a
    BATTERY_STATUS needs the ``step_usec`` of its step.

    Message ids come from ``msg.get_msgId()``: HIL_SENSOR and HIL_GPS have a field named
    ``id`` (the sensor instance) that shadows pymavlink's class attribute ``id``."""
    mid = msg.get_msgId()
    if mid == MSG_HIL_SENSOR:
        return decode_hil_sensor(msg)
    if mid == MSG_HIL_GPS:
        return [decode_hil_gps(msg)]
    if mid == MSG_DEBUG_VECT:
        s = decode_servo(msg)
        return [] if s is None else [s]
    if mid == MSG_BATTERY_STATUS:
        if step_usec is None:
            raise ValueError("BATTERY_STATUS has no time: pass the time_usec of its step")
        return [decode_battery(msg, step_usec)]
    return []


def sort_samples(samples: list) -> list:
    """Samples in SimulatorCore order (IMU, servo, baro, mag, GPS, battery); stable."""
    return sorted(samples, key=lambda s: _RANK[type(s)])


def decode_step(msgs: Sequence[Message]) -> list:
    """All sensor samples of one step's messages (closed by its HIL_SENSOR), in SimulatorCore
    order (so a flight stack fed from the wire handles them in the same order as in process)."""
    usec = next((m.time_usec for m in msgs if m.get_msgId() == MSG_HIL_SENSOR), None)
    return sort_samples([s for m in msgs for s in decode_message(m, usec)])


_STEP_MESSAGES = (MSG_HIL_GPS, MSG_DEBUG_VECT, MSG_BATTERY_STATUS)  # before the closing HIL_SENSOR


class StepAssembler:
    """Receiver-side framing: ``feed(msg)`` buffers HIL_GPS, SERVO_ENC and BATTERY_STATUS and
    returns the step's samples (SimulatorCore order) when the closing HIL_SENSOR id 0 arrives,
    else None. Other messages are ignored (handle HIL_STATE_QUATERNION, COMMAND_ACK ... yourself)."""

    def __init__(self) -> None:
        self._pending: list[Message] = []  # the step's messages before its HIL_SENSOR
        self.time_usec = -1  # of the last closed step (-1: none yet): stamp the reply with it

    def feed(self, msg: Message) -> list | None:
        mid = msg.get_msgId()
        if mid == MSG_HIL_SENSOR:
            if msg.id != 0:  # HIL_SENSOR's own ``id`` field: the sensor instance
                return None
            usec = msg.time_usec
            samples = [s for m in self._pending for s in decode_message(m, usec)]
            samples = sort_samples(samples + decode_hil_sensor(msg))
            self._pending = []
            self.time_usec = usec
            return samples
        if mid in _STEP_MESSAGES:
            self._pending.append(msg)
        return None


def quantize_sample(s: object) -> object:
    """One sample as it arrives on the other side of the wire."""
    if isinstance(s, ImuSample):
        return quantize_imu(s)
    if isinstance(s, ServoSample):
        return quantize_servo(s)
    if isinstance(s, BaroSample):
        return quantize_baro(s)
    if isinstance(s, MagSample):
        return quantize_mag(s)
    if isinstance(s, GpsSample):
        return quantize_gps(s)
    if isinstance(s, BatterySample):
        return quantize_battery(s)
    raise TypeError(f"not a sensor sample: {s!r}")


def quantize_samples(samples: list) -> list:
    """Samples as the autopilot receives them over the wire (order kept): apply this in process
    to fly bit-identically to a split run."""
    return [quantize_sample(s) for s in samples]


# --- HIL_STATE_QUATERNION (#115): ground truth ------------------------------------------------
@dataclass(frozen=True)
class GroundTruth:
    """The vehicle's true state in MAVLink frames, as HIL_STATE_QUATERNION carries it."""
    t: float  # s
    quat_ned_frd: np.ndarray  # [w, x, y, z], body FRD -> NED
    rates_frd: np.ndarray  # body rates, rad/s
    lat_deg: float
    lon_deg: float
    alt_m: float  # AMSL (WGS84 height, as frames.Home)
    vel_ned: np.ndarray  # m/s
    acc_frd: np.ndarray  # body CoM acceleration in body FRD, m/s^2 (gravity not included)


def _quat_wxyz(m: list[list[float]]) -> list[float]:
    """frames.quat_from_R on a nested-list 3x3 rotation, in scalar math (w >= 0)."""
    tr = m[0][0] + m[1][1] + m[2][2]
    if tr > 0.0:
        r = 2.0 * math.sqrt(1.0 + tr)
        q = [0.25 * r, (m[2][1] - m[1][2]) / r, (m[0][2] - m[2][0]) / r, (m[1][0] - m[0][1]) / r]
    else:
        d = (m[0][0], m[1][1], m[2][2])
        i = d.index(max(d))
        j, k = (i + 1) % 3, (i + 2) % 3
        r = 2.0 * math.sqrt(1.0 + m[i][i] - m[j][j] - m[k][k])
        q = [0.0] * 4
        q[0] = (m[k][j] - m[j][k]) / r
        q[1 + i] = 0.25 * r
        q[1 + j] = (m[j][i] + m[i][j]) / r
        q[1 + k] = (m[k][i] + m[i][k]) / r
    return q if q[0] >= 0.0 else [-x for x in q]


def _truth_scalars(truth: TruthSample, home: Home
                   ) -> tuple[list[float], list[float], float, float, float, list[float], list[float]]:
    """(quat[4], rates[3], lat, lon, alt, vel_ned[3], acc_frd[3]) as Python floats: the maps of
    coax_model.frames (ENU -> NED, FLU -> FRD, R_ned_frd_from_R_wb, quat_from_R), written out
    on scalars because this runs every sensor step (tests/sitl/ checks them against frames)."""
    x, y, z = truth.pos_w.tolist()
    vx, vy, vz = truth.vel_w.tolist()
    wx, wy, wz = truth.omega_b.tolist()
    ax, ay, az = truth.acc_w.tolist()
    R = truth.R_wb.tolist()
    # R_ned_frd = ENU_TO_NED @ R_wb @ FLU_TO_FRD: rows (y, x, -z) of W, columns (x, -y, -z) of B
    M = [[R[1][0], -R[1][1], -R[1][2]], [R[0][0], -R[0][1], -R[0][2]], [-R[2][0], R[2][1], R[2][2]]]
    # body acceleration R_wb^T acc_w (FLU), then FLU -> FRD
    bx = R[0][0] * ax + R[1][0] * ay + R[2][0] * az
    by = R[0][1] * ax + R[1][1] * ay + R[2][1] * az
    bz = R[0][2] * ax + R[1][2] * ay + R[2][2] * az
    lat, lon, alt = frames.geodetic_map(home)(y, x, -z)
    return _quat_wxyz(M), [wx, -wy, -wz], lat, lon, alt, [vy, vx, -vz], [bx, -by, -bz]


def ground_truth(truth: TruthSample, home: Home = Home()) -> GroundTruth:
    """A TruthSample (paper frames: W ENU, body FLU) in MAVLink frames, unquantised."""
    q, w, lat, lon, alt, v, a = _truth_scalars(truth, home)
    return GroundTruth(truth.t, np.array(q), np.array(w), lat, lon, alt, np.array(v), np.array(a))


def encode_ground_truth(gt: GroundTruth | TruthSample, home: Home = Home()
                        ) -> mavlink.MAVLink_hil_state_quaternion_message:
    return mavlink.MAVLink_hil_state_quaternion_message(*_ground_truth_fields(gt, home))


def _ground_truth_fields(gt: GroundTruth | TruthSample, home: Home) -> tuple:
    """HIL_STATE_QUATERNION as Gazebo-classic fills it: quaternion FRD -> NED, rates FRD rad/s,
    lat/lon degE7, alt mm, vx/vy/vz cm/s NED, ind/true airspeed cm/s (= ground speed, no
    wind), x/y/zacc = body-FRD acceleration (gravity not included) in m/s^2 * 1000 (the spec
    says mG; PX4 divides by 1000 and takes m/s^2). int16 fields saturate."""
    if isinstance(gt, TruthSample):
        t = gt.t
        q, w, lat, lon, alt, v, a = _truth_scalars(gt, home)
    else:
        t, lat, lon, alt = gt.t, gt.lat_deg, gt.lon_deg, gt.alt_m
        q, w, v, a = gt.quat_ned_frd.tolist(), gt.rates_frd.tolist(), gt.vel_ned.tolist(), gt.acc_frd.tolist()
    f = _f32s(_F32x7, *q, *w)
    speed = _saturate(math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]) * 100.0, 0, UINT16_MAX, None)
    i = [_saturate(x, *_INT16, None) for x in
         (v[0] * 100.0, v[1] * 100.0, v[2] * 100.0, a[0] * 1000.0, a[1] * 1000.0, a[2] * 1000.0)]
    return (time_usec(t), list(f[:4]), f[4], f[5], f[6], _saturate(lat * 1e7, *_INT32, None),
            _saturate(lon * 1e7, *_INT32, None), _saturate(alt * 1000.0, *_INT32, None), i[0], i[1], i[2], speed,
            speed, i[3], i[4], i[5])


def decode_ground_truth(msg: Message) -> GroundTruth:
    return GroundTruth(_t(msg.time_usec), np.array(msg.attitude_quaternion, dtype=float),
                       np.array([msg.rollspeed, msg.pitchspeed, msg.yawspeed]), msg.lat / 1e7,
                       msg.lon / 1e7, msg.alt / 1000.0, np.array([msg.vx, msg.vy, msg.vz]) / 100.0,
                       np.array([msg.xacc, msg.yacc, msg.zacc]) / 1000.0)


def quantize_ground_truth(gt: GroundTruth | TruthSample, home: Home = Home()) -> GroundTruth:
    return decode_ground_truth(encode_ground_truth(gt, home))


# --- HIL_ACTUATOR_CONTROLS (#93): autopilot -> simulator ----------------------------------------
@dataclass(frozen=True)
class ActuatorScaling:
    """The actuator mapping, from the airframe file: controls[0], [1] = rotor 1, 2 speed in
    [0, 1] of ``w_max``; controls[2], [3] = tau_p, tau_r in [-1, 1] of ``tau_max``."""
    w_max: float  # rad/s (rotor.w_max)
    tau_max: float  # N m (servo.tau_max)

    @classmethod
    def from_airframe(cls, airframe: Airframe) -> ActuatorScaling:
        return cls(float(airframe.rotor.w_max), float(airframe.servo.tau_max))


@dataclass(frozen=True)
class ActuatorCommand:
    """A decoded HIL_ACTUATOR_CONTROLS."""
    time_usec: int  # the autopilot's time: the time_usec of the HIL_SENSOR it answers
    cmd: np.ndarray  # [tau_p, tau_r, w1, w2] (N m, N m, rad/s), after clipping
    armed: bool  # mode bit 128
    lockstep: bool  # flags bit 0
    clipped: int  # how many of the 4 used controls were out of range and clipped

    @property
    def t(self) -> float:
        return _t(self.time_usec)


def _fractions(cmd: Iterable[float], scaling: ActuatorScaling, armed: bool) -> tuple[float, ...]:
    """controls[0..3] of a command: w1/w_max, w2/w_max, tau_p/tau_max, tau_r/tau_max as float32
    (not clipped: the simulator clips and counts); all 0 while disarmed (as PX4)."""
    if not armed:
        return (0.0, 0.0, 0.0, 0.0)
    tp, tr, w1, w2 = (float(x) for x in cmd)
    return _f32s(_F32x4, w1 / scaling.w_max, w2 / scaling.w_max, tp / scaling.tau_max, tr / scaling.tau_max)


def _command(c: Sequence[float], scaling: ActuatorScaling) -> tuple[np.ndarray, int]:
    """(command, clipped) from controls[0..3]: rotor fractions clipped to [0, 1], torque
    fractions to [-1, 1] (each clip counted; +-inf clips too). A NaN stays NaN: the plant
    refuses a non-finite command (``sitl.plant.Plant.fault``)."""
    r1, r2, tp, tr = c[0], c[1], c[2], c[3]
    clipped = 0
    if r1 < 0.0 or r1 > 1.0:
        r1, clipped = min(max(r1, 0.0), 1.0), clipped + 1
    if r2 < 0.0 or r2 > 1.0:
        r2, clipped = min(max(r2, 0.0), 1.0), clipped + 1
    if tp < -1.0 or tp > 1.0:
        tp, clipped = min(max(tp, -1.0), 1.0), clipped + 1
    if tr < -1.0 or tr > 1.0:
        tr, clipped = min(max(tr, -1.0), 1.0), clipped + 1
    return np.array([tp * scaling.tau_max, tr * scaling.tau_max, r1 * scaling.w_max, r2 * scaling.w_max]), clipped


def encode_actuator_controls(t_usec: int, cmd: Iterable[float], scaling: ActuatorScaling, armed: bool,
                             lockstep: bool = True) -> mavlink.MAVLink_hil_actuator_controls_message:
    """HIL_ACTUATOR_CONTROLS from a command [tau_p, tau_r, w1, w2]: controls[0..3] as
    ``_fractions``, the rest 0. mode = 1 | 128 if armed; flags = 1 (lockstep). ``t_usec`` = the
    time_usec of the HIL_SENSOR being answered."""
    return mavlink.MAVLink_hil_actuator_controls_message(*_actuator_fields(t_usec, cmd, scaling, armed, lockstep))


def actuator_controls_frame(mav: mavlink.MAVLink, t_usec: int, cmd: Iterable[float], scaling: ActuatorScaling,
                            armed: bool, lockstep: bool = True) -> bytes:
    """``pack(mav, encode_actuator_controls(...))`` without the message object (fastcodec)."""
    return fastcodec.pack(mav, MSG_HIL_ACTUATOR_CONTROLS, _actuator_fields(t_usec, cmd, scaling, armed, lockstep))


_ZERO_CONTROLS = (0.0,) * (N_CONTROLS - 4)


def _actuator_fields(t_usec: int, cmd: Iterable[float], scaling: ActuatorScaling, armed: bool, lockstep: bool) -> tuple:
    controls = [*_fractions(cmd, scaling, armed), *_ZERO_CONTROLS]
    return (int(t_usec), controls, MODE_CUSTOM | (MODE_ARMED if armed else 0), FLAG_LOCKSTEP if lockstep else 0)


def decode_actuator_controls(msg: Message, scaling: ActuatorScaling) -> ActuatorCommand:
    """The command of a HIL_ACTUATOR_CONTROLS (see ``_command``: a NaN in controls[0..3] stays
    NaN); controls[4..15] are ignored."""
    cmd, clipped = _command(msg.controls, scaling)
    return ActuatorCommand(msg.time_usec, cmd, bool(msg.mode & MODE_ARMED), bool(msg.flags & FLAG_LOCKSTEP),
                           clipped)


def quantize_command(cmd: Iterable[float], scaling: ActuatorScaling, armed: bool = True,
                     sim_scaling: ActuatorScaling | None = None) -> np.ndarray:
    """[tau_p, tau_r, w1, w2] as the simulator applies it after the wire (float32 fractions,
    clipped), without building a message: use it in process for bit-identity with a split run.
    ``sim_scaling``: the simulator's mapping if its airframe differs. NaN stays NaN."""
    return _command(_fractions(cmd, scaling, armed), sim_scaling or scaling)[0]


# --- other small messages ---------------------------------------------------------------------
def encode_heartbeat_autopilot(armed: bool = False) -> mavlink.MAVLink_heartbeat_message:
    """The HEARTBEAT PX4 sends once after connecting (type 0, autopilot PX4 12, base_mode
    0 / 128 armed): it makes the simulator start."""
    return mavlink.MAVLink_heartbeat_message(mavlink.MAV_TYPE_GENERIC, mavlink.MAV_AUTOPILOT_PX4,
                                             MODE_ARMED if armed else 0, 0, 0, 3)


def encode_heartbeat_simulator() -> mavlink.MAVLink_heartbeat_message:
    """The simulator's HEARTBEAT, sent only as the UDP-mode probe (the autopilot side binds
    the port and waits for a first datagram, as PX4's ``simulator_mavlink -u``)."""
    return mavlink.MAVLink_heartbeat_message(mavlink.MAV_TYPE_GENERIC, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0, 3)


def encode_set_message_interval(msg_id: int, interval_us: float, target_system: int = SIM_SYSTEM_ID,
                                target_component: int = SIM_COMPONENT_ID) -> mavlink.MAVLink_command_long_message:
    """COMMAND_LONG SET_MESSAGE_INTERVAL: p1 message id, p2 interval us (-1 off, 0 default)."""
    return mavlink.MAVLink_command_long_message(target_system, target_component, CMD_SET_MESSAGE_INTERVAL, 0,
                                                float(msg_id), float(interval_us), 0, 0, 0, 0, 0)


def encode_inject_failure(unit: int, type_: int, instance: int, target_system: int = SIM_SYSTEM_ID,
                          target_component: int = SIM_COMPONENT_ID) -> mavlink.MAVLink_command_long_message:
    """COMMAND_LONG MAV_CMD_INJECT_FAILURE (420): p1 FAILURE_UNIT, p2 FAILURE_TYPE, p3 instance
    (0 = all, else 1-based): the autopilot relays an accepted injection to the simulator with it."""
    return mavlink.MAVLink_command_long_message(target_system, target_component, CMD_INJECT_FAILURE, 0,
                                                float(unit), float(type_), float(instance), 0, 0, 0, 0)


def encode_sim_param(name: str, value: float, target_system: int = SIM_SYSTEM_ID,
                     target_component: int = SIM_COMPONENT_ID) -> mavlink.MAVLink_param_set_message:
    """PARAM_SET of a simulator parameter (REAL32): the autopilot relays a ground station's
    change of one (``autopilot.app.sim_params``: SIH_WIND_N, SIH_WIND_E) to the simulator."""
    return mavlink.MAVLink_param_set_message(target_system, target_component, name.encode("ascii"), float(value),
                                             mavlink.MAV_PARAM_TYPE_REAL32)


def decode_sim_param(msg: Message) -> tuple[str, float]:
    """(name, value) of a PARAM_SET (the name's NUL padding stripped)."""
    name = msg.param_id.decode("ascii", "replace") if isinstance(msg.param_id, bytes) else str(msg.param_id)
    return name.rstrip("\x00"), float(msg.param_value)


def decode_inject_failure(msg: Message) -> tuple[int, int, int]:
    """(unit, type, instance) of a COMMAND_LONG 420; a NaN or unset parameter is 0."""
    def whole(x: float) -> int:
        return int(round(x)) if math.isfinite(x) else 0
    return whole(msg.param1), whole(msg.param2), whole(msg.param3)


def encode_command_ack(command: int, result: int, target_system: int = 0, target_component: int = 0
                       ) -> mavlink.MAVLink_command_ack_message:
    return mavlink.MAVLink_command_ack_message(command, result, 0, 0, target_system, target_component)


STATUSTEXT_LEN = 50  # bytes of STATUSTEXT.text (UTF-8)


def encode_statustext(severity: int, text: str) -> mavlink.MAVLink_statustext_message:
    """STATUSTEXT (#253), severity MAV_SEVERITY_*, the text cut to the field's 50 bytes (never
    inside a character; one chunk, id 0): the simulator's crash or fault on the simulator link,
    and every text the autopilot sends its ground stations."""
    cut = text.encode()[:STATUSTEXT_LEN].decode(errors="ignore").encode()
    return mavlink.MAVLink_statustext_message(severity, cut, 0, 0)
