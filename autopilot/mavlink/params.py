"""Parameters: the table, a persistent store and the MAVLink parameter protocol (no sockets, no clocks).

PX4's names where PX4 has them, with defaults for this small vehicle (about 1.6 kg, hovering at
about 2 m); our own as ``COAX_*``: LQR weights, feedforward/integral switches, estimator switches.
The protocol follows PX4's ``mavlink_parameters.cpp``: ``_HASH_CHECK`` first in a dump, at most
20 PARAM_VALUE per loop, ints bytewise (int32 bits in the float field), typed echo, silence on an
unknown name or a type mismatch.

Index order is alphabetical, as PX4's, so ``ParamStore.hash`` equals the hash QGroundControl
computes over its cache (CRC-32 of each name and its 4 value bytes, no inversion).
"""
from __future__ import annotations

import json
import math
import numbers
import os
import struct
import tempfile
import zlib
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path

from pymavlink.dialects.v20 import common as mavlink

from autopilot.commander.arming import CommanderConfig
from autopilot.flight.control.design import LqrWeights

INT32, REAL32 = "INT32", "REAL32"
HASH_CHECK = "_HASH_CHECK"
NAME_LEN = 16  # PARAM_VALUE.param_id, chars
BURST = 20  # PARAM_VALUE per poll during a dump (PX4 on UDP)
# Every int32 in this range keeps its bits through a Python float (a signalling-NaN bit pattern,
# -8388607..-4194305 or 0x7F800001..0x7FBFFFFF, would come back quietened).
_INT_SAFE = (-(1 << 22), 0x7F800000)
_STRUCT = {INT32: "<i", REAL32: "<f"}
_MAV_TYPE = {INT32: mavlink.MAV_PARAM_TYPE_INT32, REAL32: mavlink.MAV_PARAM_TYPE_REAL32}

Value = int | float


@dataclass(frozen=True)
class ParamDef:
    """One parameter: ``kind`` INT32 or REAL32; value limits [min, max] inclusive, in ``unit``."""
    name: str
    kind: str
    default: Value
    min: Value
    max: Value
    unit: str = ""
    description: str = ""

    def __post_init__(self) -> None:
        if not (0 < len(self.name) <= NAME_LEN and self.name.isascii()):
            raise ValueError(f"parameter name {self.name!r} must be 1-{NAME_LEN} ASCII characters")
        if self.kind not in _STRUCT:
            raise ValueError(f"{self.name}: kind must be {INT32} or {REAL32}, not {self.kind!r}")
        if not (math.isfinite(self.min) and math.isfinite(self.max) and self.min <= self.max):
            raise ValueError(f"{self.name}: bad limits [{self.min}, {self.max}]")
        if self.kind == INT32 and not (_INT_SAFE[0] <= self.min and self.max < _INT_SAFE[1]):
            raise ValueError(f"{self.name}: limits must lie in [{_INT_SAFE[0]}, {_INT_SAFE[1]}) (bytewise ints)")
        self.parse(self.default)

    def parse(self, value: object) -> Value:
        """``value`` as this parameter's type (int or float); ValueError with the reason if invalid."""
        if isinstance(value, bool) or not isinstance(value, numbers.Real):
            raise ValueError(f"{self.name}: {value!r} is not a number")
        if math.isnan(value):
            raise ValueError(f"{self.name}: NaN is not a value")
        if self.kind == INT32:
            if not float(value).is_integer():
                raise ValueError(f"{self.name}: needs an integer, not {value:g}")
            value = int(value)
            inside = self.min <= value <= self.max
        else:
            value = float(value)
            inside = _f32(self.min) <= _f32(value) <= _f32(self.max)  # as the float32 on the wire
        if not inside:
            raise ValueError(f"{self.name}: {value:g} not in [{self.min:g}, {self.max:g}]")
        return value


def _f32(x: float) -> float:
    return struct.unpack("<f", struct.pack("<f", x))[0] if math.isfinite(x) and abs(x) < 3.4e38 else x


def _real(name: str, default: float, lo: float, hi: float, unit: str, description: str) -> ParamDef:
    return ParamDef(name, REAL32, float(default), float(lo), float(hi), unit, description)


def _int(name: str, default: int, lo: int, hi: int, description: str, unit: str = "") -> ParamDef:
    return ParamDef(name, INT32, default, lo, hi, unit, description)


# --- our own parameters: each list below is the one place its names come from ---------------
_Q_STATES = (("X", "x position"), ("Y", "y position"), ("Z", "z position"), ("PHI", "roll phi"),
             ("THE", "pitch theta"), ("PSI", "yaw psi"), ("THP", "servo pitch theta_p"),
             ("THR", "servo roll theta_r"))
# LqrWeights field -> (parameter name, what it weighs), in the field's order.
LQR_WEIGHT_PARAMS: dict[str, tuple[tuple[str, str], ...]] = {
    "q": tuple((f"COAX_LQR_Q_{s}", what) for s, what in _Q_STATES)
    + tuple((f"COAX_LQR_Q_D{s}", f"rate of {what}") for s, what in _Q_STATES),
    "r": tuple((f"COAX_LQR_R_{s}", what) for s, what in (("TP", "servo torque tau_p"), ("TR", "servo torque tau_r"),
                                                         ("W1", "rotor speed command 1"),
                                                         ("W2", "rotor speed command 2"))),
    "q_int": tuple((f"COAX_LQR_I_{a}", f"integral of the {a.lower()} position error") for a in "XYZ"),
    "q_rotor": tuple((f"COAX_LQR_W_{i}", f"rotor {i} speed state") for i in (1, 2)),
}
_WEIGHT_LIMITS = {"q": (0.0, 1e6), "r": (1e-6, 1e6), "q_int": (0.0, 1e6), "q_rotor": (0.0, 1e6)}
# ControllerConfig field -> parameter; estimator switch -> parameter.
CONTROLLER_SWITCH_PARAMS = {"feedforward": "COAX_FF_EN", "integral": "COAX_INT_EN"}
EKF_SWITCH_PARAMS = {s: f"COAX_EKF_{s.upper()}" for s in ("gps", "baro", "mag")}
# Changing any of these needs a new LQR design.
CONTROLLER_PARAMS = frozenset([n for group in LQR_WEIGHT_PARAMS.values() for n, _ in group]
                              + list(CONTROLLER_SWITCH_PARAMS.values()))


def _coax_defs() -> list[ParamDef]:
    w0 = LqrWeights()
    defs = [_real(name, default, *_WEIGHT_LIMITS[field], "", f"LQR weight ({field}) on the {what}, SI^-2")
            for field, group in LQR_WEIGHT_PARAMS.items()
            for (name, what), default in zip(group, getattr(w0, field), strict=True)]
    defs += [_int(name, 1, 0, 1, f"controller {field} on (1) or off (0)")
             for field, name in CONTROLLER_SWITCH_PARAMS.items()]
    defs += [_int(name, 1, 0, 1, f"EKF fuses the {sensor} (1) or ignores it (0)")
             for sensor, name in EKF_SWITCH_PARAMS.items()]
    return defs


def _px4_defs() -> list[ParamDef]:
    cmd = CommanderConfig()
    return [
        # mission, navigation, position control
        _real("MIS_TAKEOFF_ALT", 2.0, 0.2, 20.0, "m", "takeoff height above home"),
        _real("RTL_RETURN_ALT", 3.0, 0.5, 30.0, "m", "return height above home"),
        _real("MPC_XY_CRUISE", 0.5, 0.05, 3.0, "m/s", "horizontal cruise speed in missions"),
        _real("MPC_XY_VEL_MAX", 2.0, 0.1, 5.0, "m/s", "horizontal speed limit (offboard)"),
        _real("MPC_Z_VEL_MAX_UP", 0.5, 0.05, 2.0, "m/s", "maximum climb speed"),
        _real("MPC_Z_VEL_MAX_DN", 0.4, 0.05, 2.0, "m/s", "maximum descent speed"),
        _real("MPC_LAND_SPEED", cmd.land_speed, 0.05, 1.0, "m/s", "descent speed of a landing"),
        _real("NAV_ACC_RAD", 0.3, 0.05, 10.0, "m", "waypoint acceptance radius"),
        # commander
        _real("COM_DISARM_LAND", cmd.disarm_after_land_s, -1.0, 20.0, "s", "disarm after landing (-1: never)"),
        _real("COM_DISARM_PRFLT", 10.0, -1.0, 20.0, "s", "disarm if no takeoff after arming (-1: never)"),
        _real("COM_OF_LOSS_T", 1.0, 0.0, 60.0, "s", "offboard setpoint loss timeout"),
        _int("COM_OBL_RC_ACT", 0, 0, 7, "offboard loss action (0 Position, 3 Return, 4 Land, 5 Hold)"),
        _int("NAV_DLL_ACT", 0, 0, 6, "data link loss action (0 disabled, 1 Hold, 2 Return, 3 Land)"),
        _int("COM_DL_LOSS_T", 10, 1, 300, "data link loss timeout", "s"),
        _int("COM_RC_IN_MODE", 4, 0, 4, "manual control input (4: none, no RC)"),
        # system
        _int("MAV_SYS_ID", 1, 1, 250, "MAVLink system id"),
        _int("SYS_AUTOSTART", 4001, 0, 9_999_999, "airframe id; nonzero tells QGC the airframe is set up"),
        # battery (also what a simple battery model uses)
        _int("BAT_N_CELLS", 3, 1, 16, "cells in series"),
        _real("BAT_V_CHARGED", 4.05, 3.0, 5.0, "V", "full cell voltage"),
        _real("BAT_V_EMPTY", 3.5, 2.5, 4.5, "V", "empty cell voltage"),
        _real("BAT_V_LOAD_DROP", 0.3, 0.0, 1.0, "V", "cell voltage drop under load"),
        _real("BAT_CAPACITY", 5000.0, 100.0, 100_000.0, "mAh", "battery capacity"),
        _real("BAT_R_INTERNAL", 0.02, 0.0, 1.0, "Ohm", "internal resistance of the pack"),
        _real("BAT_LOW_THR", 0.15, 0.12, 0.5, "norm", "low battery threshold, fraction of capacity"),
        _real("BAT_CRIT_THR", 0.07, 0.05, 0.1, "norm", "critical battery threshold"),
        _real("BAT_EMERGEN_THR", 0.05, 0.03, 0.07, "norm", "emergency battery threshold"),
        # sensors: nonzero device ids (PX4 SITL's) mark them calibrated for QGC
        _int("CAL_ACC0_ID", 1310988, 0, (1 << 24) - 1, "accelerometer 0 device id"),
        _int("CAL_GYRO0_ID", 1310988, 0, (1 << 24) - 1, "gyroscope 0 device id"),
        *[_int(f"CAL_MAG{i}_ID", 197388 if i == 0 else 0, 0, (1 << 24) - 1, f"magnetometer {i} device id")
          for i in range(4)],
        *[_int(f"CAL_MAG{i}_ROT", -1, -1, 40, f"magnetometer {i} rotation (-1: internal)") for i in range(4)],
        _int("SENS_BOARD_ROT", 0, 0, 40, "board rotation"),
        *[_real(f"SENS_BOARD_{a}_OFF", 0.0, -180.0, 180.0, "deg", f"board {a.lower()} rotation offset")
          for a in "XYZ"],
        _real("SENS_DPRES_OFF", 0.0, -1000.0, 1000.0, "Pa", "differential pressure offset (no sensor)"),
        _int("TRIG_MODE", 0, 0, 4, "camera trigger mode (0: disabled)"),
        _int("UAVCAN_ENABLE", 0, 0, 3, "UAVCAN (0: disabled)"),
    ]


PARAM_DEFS: tuple[ParamDef, ...] = tuple(sorted(_px4_defs() + _coax_defs(), key=lambda d: d.name))


def weights_from(values: Mapping[str, Value]) -> LqrWeights:
    """The LQR weights of a store (or any name -> value mapping)."""
    return LqrWeights(**{field: tuple(float(values[name]) for name, _ in group)
                         for field, group in LQR_WEIGHT_PARAMS.items()})


def controller_switches(values: Mapping[str, Value]) -> dict[str, bool]:
    """ControllerConfig fields set by parameters: ``replace(config, weights=..., **switches)``."""
    return {field: bool(values[name]) for field, name in CONTROLLER_SWITCH_PARAMS.items()}


def estimator_switches(values: Mapping[str, Value]) -> dict[str, bool]:
    """Which sensors the EKF fuses: {"gps", "baro", "mag"} -> on."""
    return {sensor: bool(values[name]) for sensor, name in EKF_SWITCH_PARAMS.items()}


def default_params_path(instance: int) -> Path:
    """Parameter file of SITL instance ``instance``: ``$COAX_SITL_DATA/params-<i>.json``, else under
    ``$XDG_DATA_HOME/coax-sitl`` (default ``~/.local/share/coax-sitl``)."""
    data = os.environ.get("COAX_SITL_DATA")
    if not data:
        data = Path(os.environ.get("XDG_DATA_HOME") or Path.home() / ".local" / "share") / "coax-sitl"
    return Path(data) / f"params-{instance}.json"


# (name, candidate values with the change applied) -> None to accept, or the reason to refuse.
Validator = Callable[[str, Mapping[str, Value]], str | None]


class ParamStore:
    """Values of ``defs``, in alphabetical index order. With ``path``, the values that differ from
    the defaults are loaded from that JSON file at start and saved to it (atomically) on every change.
    A file that cannot be read or holds an invalid entry raises ValueError and is left untouched."""

    def __init__(self, defs: Iterable[ParamDef] = PARAM_DEFS, path: Path | None = None):
        ordered = sorted(defs, key=lambda d: d.name)
        self._defs = {d.name: d for d in ordered}
        if len(self._defs) != len(ordered):
            raise ValueError("duplicate parameter names")
        self.names: tuple[str, ...] = tuple(self._defs)
        self._index = {name: i for i, name in enumerate(self.names)}
        self._values: dict[str, Value] = {name: d.default for name, d in self._defs.items()}
        self._subscribers: list[Callable[[str, Value], None]] = []
        self._validators: list[Validator] = []
        self.path = path
        if path is not None:
            self._values.update(self._load(path))

    def __getitem__(self, name: str) -> Value:
        return self._values[name]

    def __contains__(self, name: object) -> bool:
        return name in self._values

    def __len__(self) -> int:
        return len(self.names)

    def definition(self, name: str) -> ParamDef:
        return self._defs[name]

    def index(self, name: str) -> int:
        return self._index[name]

    def subscribe(self, callback: Callable[[str, Value], None]) -> None:
        """``callback(name, value)`` after every successful change."""
        self._subscribers.append(callback)

    def add_validator(self, validator: Validator) -> None:
        """A further check before a change is stored, e.g. that the LQR design still succeeds."""
        self._validators.append(validator)

    def set(self, name: str, value: object) -> str | None:
        """Change a parameter: None if accepted (or unchanged), else why not (nothing changes then)."""
        if name not in self._defs:
            return f"unknown parameter {name!r}"
        try:
            value = self._defs[name].parse(value)
        except ValueError as e:
            return str(e)
        if value == self._values[name]:
            return None
        candidate = {**self._values, name: value}
        for validator in self._validators:
            if (reason := validator(name, candidate)) is not None:
                return f"{name}: {reason}"
        if self.path is not None:
            try:
                self._save(candidate)
            except OSError as e:
                return f"{name}: cannot save {self.path}: {e.strerror or e}"
        self._values = candidate
        for callback in self._subscribers:
            callback(name, value)
        return None

    def _value_bytes(self, name: str) -> bytes:
        """The 4 bytes of a value as PX4 holds it (little-endian int32 or float32)."""
        return struct.pack(_STRUCT[self._defs[name].kind], self._values[name])

    def hash(self) -> int:
        """PX4's _HASH_CHECK: CRC-32 (no inversion) over each name and its value bytes, in index order."""
        crc = 0
        for name in self.names:
            crc = _crc32part(name.encode("ascii") + self._value_bytes(name), crc)
        return crc

    def _load(self, path: Path) -> dict[str, Value]:
        try:
            text = path.read_text(encoding="utf-8")
        except FileNotFoundError:
            return {}
        except (OSError, UnicodeDecodeError) as e:
            raise ValueError(f"parameter file {path}: cannot read it: {e}") from e
        try:
            data = json.loads(text)
        except json.JSONDecodeError as e:
            raise ValueError(f"parameter file {path}: not valid JSON ({e})") from e
        if not isinstance(data, dict):
            raise ValueError(f"parameter file {path}: expected a JSON object of NAME: value")
        values = {}
        for key, raw in data.items():
            if key not in self._defs:
                raise ValueError(f"parameter file {path}: unknown parameter {key!r}")
            try:
                values[key] = self._defs[key].parse(raw)
            except ValueError as e:
                raise ValueError(f"parameter file {path}: bad value for {key!r}: {e}") from None
        return values

    def _save(self, values: Mapping[str, Value]) -> None:
        changed = {n: v for n, v in values.items() if v != self._defs[n].default}
        path = self.path
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
        try:
            with os.fdopen(fd, "w", encoding="utf-8") as f:
                json.dump(changed, f, indent=1, sort_keys=True)
                f.write("\n")
                f.flush()
                os.fsync(f.fileno())
            os.replace(tmp, path)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise


def _crc32part(data: bytes, crc: int) -> int:
    """PX4's ``crc32part`` / ``QGC::crc32``: reflected CRC-32 without initial or final inversion."""
    return zlib.crc32(data, crc ^ 0xFFFFFFFF) ^ 0xFFFFFFFF


def encode_value(kind: str, value: Value) -> float:
    """PARAM_VALUE/PARAM_SET ``param_value``: a float as is, an int32 bytewise (its bits)."""
    return struct.unpack("<f", struct.pack(_STRUCT[kind], value))[0]


def decode_value(kind: str, param_value: float) -> Value:
    """Inverse of ``encode_value``."""
    return struct.unpack(_STRUCT[kind], struct.pack("<f", param_value))[0]


class ParamProtocol:
    """The parameter microservice of one vehicle: ``handle`` a received message, ``poll`` once per
    loop; both return the messages to send. ``mav`` only builds messages (its srcSystem and
    srcComponent are the vehicle's)."""

    def __init__(self, store: ParamStore, mav: mavlink.MAVLink):
        self.store = store
        self.mav = mav
        self._next: int | None = None  # next index of a running dump; -1: the hash; None: no dump
        self._handlers = {"PARAM_REQUEST_LIST": self._request_list, "PARAM_REQUEST_READ": self._request_read,
                          "PARAM_SET": self._set}

    @property
    def dumping(self) -> bool:
        return self._next is not None

    def handle(self, msg) -> list:
        handler = self._handlers.get(msg.get_type())
        if handler is None or msg.target_system not in (0, self.mav.srcSystem) \
                or msg.target_component not in (0, self.mav.srcComponent):
            return []
        return handler(msg)

    def poll(self) -> list:
        """Up to BURST messages of a running dump."""
        out = []
        while self._next is not None and len(out) < BURST:
            out.append(self._hash_value() if self._next < 0 else self._value(self.store.names[self._next]))
            self._next += 1
            if self._next >= len(self.store):
                self._next = None
        return out

    def _request_list(self, msg) -> list:
        self._next = 0 if self.dumping else -1  # as PX4: a restart during a dump skips the hash
        return []

    def _request_read(self, msg) -> list:
        if msg.param_index >= 0:
            return [self._value(self.store.names[msg.param_index])] if msg.param_index < len(self.store) else []
        if msg.param_id == HASH_CHECK:
            return [self._hash_value()]
        return [self._value(msg.param_id)] if msg.param_id in self.store else []

    def _set(self, msg) -> list:
        name = msg.param_id
        if name == HASH_CHECK:  # the GCS has our parameters cached: stop the dump
            self._next = None
            return []
        if name not in self.store:
            return []
        kind = self.store.definition(name).kind
        if msg.param_type != _MAV_TYPE[kind]:
            return []
        reason = self.store.set(name, decode_value(kind, msg.param_value))
        if reason is None:
            return [self._value(name)]
        text = reason.encode("ascii", errors="replace")[:50]
        return [self._value(name), self.mav.statustext_encode(mavlink.MAV_SEVERITY_WARNING, text)]

    def _value(self, name: str):
        kind = self.store.definition(name).kind
        return self.mav.param_value_encode(name.encode("ascii"), encode_value(kind, self.store[name]),
                                           _MAV_TYPE[kind], len(self.store), self.store.index(name))

    def _hash_value(self):
        # A hash with a signalling-NaN bit pattern (about 0.2 %) arrives quietened: QGC then
        # misses its cache and downloads every parameter, which is harmless.
        value = struct.unpack("<f", struct.pack("<I", self.store.hash()))[0]
        return self.mav.param_value_encode(HASH_CHECK.encode("ascii"), value, mavlink.MAV_PARAM_TYPE_UINT32,
                                           len(self.store), 0xFFFF)  # index -1 as uint16
