"""Which failures (MAVLink's FAILURE_UNIT x FAILURE_TYPE, MAV_CMD_INJECT_FAILURE) the simulator
applies, and the names they are told by: the one table both processes use. The autopilot
answers MAV_CMD_INJECT_FAILURE UNSUPPORTED with ``check``'s reason before it relays anything;
the simulator (``sitl.failures``) refuses the same ones with the same reason. Pure, no state.
"""
from __future__ import annotations

from pymavlink.dialects.v20 import common as mavlink

U = mavlink  # the enums' namespace
GYRO, ACCEL, MAG, BARO, GPS = (U.FAILURE_UNIT_SENSOR_GYRO, U.FAILURE_UNIT_SENSOR_ACCEL,
                               U.FAILURE_UNIT_SENSOR_MAG, U.FAILURE_UNIT_SENSOR_BARO,
                               U.FAILURE_UNIT_SENSOR_GPS)
BATTERY, MOTOR, SERVO = U.FAILURE_UNIT_SYSTEM_BATTERY, U.FAILURE_UNIT_SYSTEM_MOTOR, U.FAILURE_UNIT_SYSTEM_SERVO
OK, OFF, STUCK, GARBAGE, WRONG, SLOW, DELAYED, INTERMITTENT = (
    U.FAILURE_TYPE_OK, U.FAILURE_TYPE_OFF, U.FAILURE_TYPE_STUCK, U.FAILURE_TYPE_GARBAGE,
    U.FAILURE_TYPE_WRONG, U.FAILURE_TYPE_SLOW, U.FAILURE_TYPE_DELAYED, U.FAILURE_TYPE_INTERMITTENT)
SENSORS = (GYRO, ACCEL, MAG, BARO, GPS)
SENSOR_TYPES = (OK, OFF, STUCK, GARBAGE, WRONG, SLOW, DELAYED, INTERMITTENT)
ACTUATOR_TYPES = (OK, OFF, STUCK)
BATTERY_TYPES = (OK, OFF, WRONG)

# the short names of ``--fault`` specs (sitl.fault_schedule) and of the texts ("gps off")
UNITS = {"gyro": GYRO, "accel": ACCEL, "mag": MAG, "baro": BARO, "gps": GPS, "battery": BATTERY,
         "motor": MOTOR, "servo": SERVO}
TYPES = {"ok": OK, "off": OFF, "stuck": STUCK, "garbage": GARBAGE, "wrong": WRONG, "slow": SLOW,
         "delayed": DELAYED, "intermittent": INTERMITTENT}
_SHORT_UNIT = {v: k for k, v in UNITS.items()}
_SHORT_TYPE = {v: k for k, v in TYPES.items()}

_TYPE_NAMES = {v: e.name.removeprefix("FAILURE_TYPE_") for v, e in mavlink.enums["FAILURE_TYPE"].items()}
_UNIT_NAMES = {v: e.name.removeprefix("FAILURE_UNIT_") for v, e in mavlink.enums["FAILURE_UNIT"].items()}
_NO_SUCH_SENSOR = {U.FAILURE_UNIT_SENSOR_OPTICAL_FLOW: "optical flow sensor",
                   U.FAILURE_UNIT_SENSOR_VIO: "visual-inertial odometry",
                   U.FAILURE_UNIT_SENSOR_DISTANCE_SENSOR: "distance sensor",
                   U.FAILURE_UNIT_SENSOR_AIRSPEED: "airspeed sensor"}
_LINKS = (U.FAILURE_UNIT_SYSTEM_RC_SIGNAL, U.FAILURE_UNIT_SYSTEM_MAVLINK_SIGNAL)


def unit_name(unit: int) -> str:
    return _UNIT_NAMES.get(unit, f"unit {unit}")


def type_name(type_: int) -> str:
    return _TYPE_NAMES.get(type_, f"type {type_}")


def describe(unit: int, type_: int, instance: int) -> str:
    """The short text of a failure, as a ``--fault`` spec names it: "gps off", "motor2 off",
    "servo stuck" (instance 0 of a motor or servo: both)."""
    u = _SHORT_UNIT.get(unit, unit_name(unit).lower())
    if unit in (MOTOR, SERVO) and instance:
        u += str(instance)
    return f"{u} {_SHORT_TYPE.get(type_, type_name(type_).lower())}"


def check(unit: int, type_: int, instance: int) -> str | None:
    """None if the simulator applies (unit, type, instance), else why not (one line)."""
    if type_ not in SENSOR_TYPES:
        return f"failure type {type_} is not a FAILURE_TYPE"
    if unit in _NO_SUCH_SENSOR:
        return f"{unit_name(unit)}: the vehicle has no {_NO_SUCH_SENSOR[unit]}"
    if unit in _LINKS:
        return f"{unit_name(unit)}: a link failure is the autopilot's side, not the simulator's"
    types: tuple[int, ...]
    if unit in SENSORS:
        types, count = SENSOR_TYPES, 1
    elif unit in (MOTOR, SERVO):
        types, count = ACTUATOR_TYPES, 2
    elif unit == BATTERY:
        types, count = BATTERY_TYPES, 1
    else:
        return f"{unit_name(unit)} is not simulated"
    if type_ not in types:
        allowed = ", ".join(type_name(t) for t in types)
        return f"{unit_name(unit)} {type_name(type_)} is not simulated (only {allowed})"
    if not 0 <= instance <= count:
        return f"{unit_name(unit)} has no instance {instance} (0 = all, 1..{count})"
    return None
