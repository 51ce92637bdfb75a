"""Parameters: the persistent store and the MAVLink parameter protocol (no sockets, no clocks).

Each module declares its parameters beside its config's fields (``autopilot.parameters``);
``PARAM_OWNERS`` lists those configs and the store's table (``PARAM_DEFS``) is what they
declare. The list lives here, not in the composition root (``autopilot.app.compose``), because
the store's default table is the collected one and the composition root imports the store.

PX4's names where PX4 has them, with defaults for this small vehicle (about 1.6 kg, hovering at
about 2 m); our own as ``COAX_*``. The protocol follows PX4's ``mavlink_parameters.cpp``:
``_HASH_CHECK`` first in a dump, at most 20 PARAM_VALUE per loop, ints bytewise (int32 bits in
the float field), typed echo, silence on an unknown name or a type mismatch.

Index order is alphabetical, as PX4's, so ``ParamStore.hash`` equals the hash QGroundControl
computes over its cache (CRC-32 of each name and its 4 value bytes, no inversion).
"""
from __future__ import annotations

import json
import os
import struct
import tempfile
import zlib
from collections.abc import Callable, Iterable, Iterator, Mapping
from pathlib import Path

from pymavlink.dialects.v20 import common as mavlink

from autopilot.app.sim_params import SimulatorWindConfig
from autopilot.commander.actuator_check import ActuatorCheckConfig
from autopilot.commander.config import CommanderConfig
from autopilot.flight.battery import BatteryConfig
from autopilot.flight.control.design import CONTROLLER_PRESETS, ControllerConfig
from autopilot.flight.state_estimate import AidingConfig
from autopilot.mavlink.config import MavlinkConfig, QgcSetupConfig
from autopilot.navigator.config import NavigatorConfig
from autopilot.navigator.geofence import GeofenceConfig
from autopilot.parameters import INT32, REAL32, STRUCT, ParamDef, Value, collect
from coax_link import wire

HASH_CHECK = "_HASH_CHECK"
BURST = 20  # PARAM_VALUE per poll during a dump (PX4 on UDP)
_MAV_TYPE = {INT32: mavlink.MAV_PARAM_TYPE_INT32, REAL32: mavlink.MAV_PARAM_TYPE_REAL32}

# The configs whose declared parameters make up the table.
PARAM_OWNERS: tuple[type, ...] = (ControllerConfig, AidingConfig, CommanderConfig, ActuatorCheckConfig, NavigatorConfig,
                                   GeofenceConfig, BatteryConfig, MavlinkConfig, QgcSetupConfig, SimulatorWindConfig)
PARAM_DEFS: tuple[ParamDef, ...] = collect(PARAM_OWNERS)


def default_params_path(instance: int) -> Path:
    """Parameter file of SITL instance ``instance``: ``$COAX_SITL_DATA/params-<i>.json``, else under
    ``$XDG_DATA_HOME/coax-sitl`` (default ``~/.local/share/coax-sitl``)."""
    data = os.environ.get("COAX_SITL_DATA")
    share = Path(os.environ.get("XDG_DATA_HOME") or Path.home() / ".local" / "share")
    return (Path(data) if data else share / "coax-sitl") / f"params-{instance}.json"


# (name, candidate values with the change applied) -> None to accept, or the reason to refuse.
Validator = Callable[[str, Mapping[str, Value]], str | None]


class ParamStore(Mapping[str, Value]):
    """Values of ``defs``, in alphabetical index order (a read-only mapping name -> value; ``set``
    changes one). With ``path``, the values that differ from the defaults are loaded from that
    JSON file at start and saved to it (atomically) on every change.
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

    def __iter__(self) -> Iterator[str]:
        return iter(self.names)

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
                self._save(self.path, candidate)
            except OSError as e:
                return f"{name}: cannot save {self.path}: {e.strerror or e}"
        self._values = candidate
        for callback in self._subscribers:
            callback(name, value)
        return None

    def _value_bytes(self, name: str) -> bytes:
        """The 4 bytes of a value as PX4 holds it (little-endian int32 or float32)."""
        return struct.pack(STRUCT[self._defs[name].kind], self._values[name])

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

    def _save(self, path: Path, values: Mapping[str, Value]) -> None:
        changed = {n: v for n, v in values.items() if v != self._defs[n].default}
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


def apply_preset(store: ParamStore, name: str) -> str:
    """Set the parameters of controller preset ``name`` (``CONTROLLER_PRESETS``) in ``store``,
    each as a PARAM_SET would (stored): every parameter some preset sets takes this preset's
    value, else its default ("default" thus undoes "paper"). Returns what it set, in a line;
    ValueError if the store refuses one."""
    names = sorted({k for values in CONTROLLER_PRESETS.values() for k in values})
    chosen = CONTROLLER_PRESETS[name]
    for k in names:
        if (why := store.set(k, chosen.get(k, store.definition(k).default))) is not None:
            raise ValueError(f"--controller {name}: {why}")
    return f"controller preset {name}: " + ", ".join(f"{k}={store[k]:g}" for k in names)


def _crc32part(data: bytes, crc: int) -> int:
    """PX4's ``crc32part`` / ``QGC::crc32``: reflected CRC-32 without initial or final inversion."""
    return zlib.crc32(data, crc ^ 0xFFFFFFFF) ^ 0xFFFFFFFF


def encode_value(kind: str, value: Value) -> float:
    """PARAM_VALUE/PARAM_SET ``param_value``: a float as is, an int32 bytewise (its bits)."""
    return struct.unpack("<f", struct.pack(STRUCT[kind], value))[0]


def decode_value(kind: str, param_value: float) -> Value:
    """Inverse of ``encode_value``."""
    return struct.unpack(STRUCT[kind], struct.pack("<f", param_value))[0]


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

    def handle(self, msg: mavlink.MAVLink_message) -> list[mavlink.MAVLink_message]:
        handler = self._handlers.get(msg.get_type())
        if handler is None or msg.target_system not in (0, self.mav.srcSystem) \
                or msg.target_component not in (0, self.mav.srcComponent):
            return []
        return handler(msg)

    def poll(self) -> list[mavlink.MAVLink_message]:
        """Up to BURST messages of a running dump."""
        out: list[mavlink.MAVLink_message] = []
        while self._next is not None and len(out) < BURST:
            out.append(self._hash_value() if self._next < 0 else self._value(self.store.names[self._next]))
            self._next += 1
            if self._next >= len(self.store):
                self._next = None
        return out

    def _request_list(self, msg: mavlink.MAVLink_message) -> list[mavlink.MAVLink_message]:
        self._next = 0 if self.dumping else -1  # as PX4: a restart during a dump skips the hash
        return []

    def _request_read(self, msg: mavlink.MAVLink_message) -> list[mavlink.MAVLink_message]:
        if msg.param_index >= 0:
            return [self._value(self.store.names[msg.param_index])] if msg.param_index < len(self.store) else []
        if msg.param_id == HASH_CHECK:
            return [self._hash_value()]
        return [self._value(msg.param_id)] if msg.param_id in self.store else []

    def _set(self, msg: mavlink.MAVLink_message) -> list[mavlink.MAVLink_message]:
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
        return [self._value(name), wire.encode_statustext(mavlink.MAV_SEVERITY_WARNING, reason)]

    def _value(self, name: str) -> mavlink.MAVLink_param_value_message:
        kind = self.store.definition(name).kind
        return self.mav.param_value_encode(name.encode("ascii"), encode_value(kind, self.store[name]),
                                           _MAV_TYPE[kind], len(self.store), self.store.index(name))

    def _hash_value(self) -> mavlink.MAVLink_param_value_message:
        # A hash with a signalling-NaN bit pattern (about 0.2 %) arrives quietened: QGC then
        # misses its cache and downloads every parameter, which is harmless.
        value = struct.unpack("<f", struct.pack("<I", self.store.hash()))[0]
        return self.mav.param_value_encode(HASH_CHECK.encode("ascii"), value, mavlink.MAV_PARAM_TYPE_UINT32,
                                           len(self.store), 0xFFFF)  # index -1 as uint16
