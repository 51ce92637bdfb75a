"""Parameter declarations, as PX4 declares them beside the module that owns them (its per-module
``module.yaml``): a config dataclass names, for each field a user may set from a ground
station, the parameter that sets it (name, type, default, unit, range, description, group).

    @dataclass(frozen=True)
    class LandConfig:
        speed_mps: float = param("MPC_LAND_SPEED", 0.4, 0.05, 1.0, "m/s", "descent speed of a landing")

The field's default *is* the parameter's default (one default per knob). ``declared(cls)``
lists a config's parameters; ``configured(cls_or_config, values)`` builds the config the
parameter values describe. The parameter store (``autopilot.mavlink.params.ParamStore``)
collects the declarations of every module (``autopilot.app.compose.PARAM_OWNERS``).

A parameter that nothing acts on says so: ``inert=True`` prefixes its description with
``INERT:`` so a ground-station user is never told a knob works when it does not.
"""
from __future__ import annotations

import dataclasses
import math
import numbers
import struct
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any, TypeVar

INT32, REAL32 = "INT32", "REAL32"
NAME_LEN = 16  # PARAM_VALUE.param_id, chars
INERT_PREFIX = "INERT: "
PARAM_KEY = "param"  # dataclass field metadata key of a declaration
# Every int32 in this range keeps its bits through a Python float (a signalling-NaN bit pattern,
# -8388607..-4194305 or 0x7F800001..0x7FBFFFFF, would come back quietened).
INT_SAFE = (-(1 << 22), 0x7F800000)
STRUCT = {INT32: "<i", REAL32: "<f"}

Value = int | float
C = TypeVar("C")


@dataclass(frozen=True)
class ParamDef:
    """One parameter: ``kind`` INT32 or REAL32; value limits [min, max] inclusive, in ``unit``;
    ``group`` as QGroundControl groups parameters."""
    name: str
    kind: str
    default: Value
    min: Value
    max: Value
    unit: str = ""
    description: str = ""
    group: str = ""

    def __post_init__(self) -> None:
        if not (0 < len(self.name) <= NAME_LEN and self.name.isascii()):
            raise ValueError(f"parameter name {self.name!r} must be 1-{NAME_LEN} ASCII characters")
        if self.kind not in STRUCT:
            raise ValueError(f"{self.name}: kind must be {INT32} or {REAL32}, not {self.kind!r}")
        if not (math.isfinite(self.min) and math.isfinite(self.max) and self.min <= self.max):
            raise ValueError(f"{self.name}: bad limits [{self.min}, {self.max}]")
        if self.kind == INT32 and not (INT_SAFE[0] <= self.min and self.max < INT_SAFE[1]):
            raise ValueError(f"{self.name}: limits must lie in [{INT_SAFE[0]}, {INT_SAFE[1]}) (bytewise ints)")
        self.parse(self.default)

    @property
    def inert(self) -> bool:
        """Nothing acts on it (stored and reported only)."""
        return self.description.startswith(INERT_PREFIX)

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
            inside = f32(self.min) <= f32(value) <= f32(self.max)  # as the float32 on the wire
        if not inside:
            raise ValueError(f"{self.name}: {value:g} not in [{self.min:g}, {self.max:g}]")
        return value


def f32(x: float) -> float:
    """x rounded to float32 (as PARAM_VALUE carries it)."""
    return struct.unpack("<f", struct.pack("<f", x))[0] if math.isfinite(x) and abs(x) < 3.4e38 else x


def define(name: str, default: Value, lo: Value, hi: Value, unit: str = "", description: str = "", *,
           kind: str | None = None, group: str = "", inert: bool = False) -> ParamDef:
    """A ParamDef; ``kind`` defaults to INT32 for an int or bool default, else REAL32."""
    kind = kind or (INT32 if isinstance(default, (bool, int)) else REAL32)
    value: Value = int(default) if kind == INT32 else float(default)
    lo, hi = (int(lo), int(hi)) if kind == INT32 else (float(lo), float(hi))
    return ParamDef(name, kind, value, lo, hi, unit, (INERT_PREFIX if inert else "") + description, group)


def param(name: str, default: Any, lo: Value, hi: Value, unit: str = "", description: str = "", *,
          kind: str | None = None, group: str = "", inert: bool = False) -> Any:
    """A dataclass field set by parameter ``name``; the field's default is the parameter's.
    A bool field is an INT32 0/1 parameter."""
    d = define(name, default, lo, hi, unit, description, kind=kind, group=group, inert=inert)
    return dataclasses.field(default=default, metadata={PARAM_KEY: d})


def declared(config: type | object) -> tuple[ParamDef, ...]:
    """The parameters a config dataclass (class or instance) declares, in field order."""
    return tuple(f.metadata[PARAM_KEY] for f in dataclasses.fields(config)  # type: ignore[arg-type]
                 if PARAM_KEY in f.metadata)


def param_fields(config: type | object) -> dict[str, str]:
    """field name -> parameter name of a config dataclass."""
    return {f.name: f.metadata[PARAM_KEY].name for f in dataclasses.fields(config)  # type: ignore[arg-type]
            if PARAM_KEY in f.metadata}


def configured(config: type[C] | C, values: Mapping[str, Value]) -> C:
    """The config (a new instance from a class, or a copy of an instance) with every declared
    field set from ``values`` (name -> value), converted to the field's type."""
    base: Any = config() if isinstance(config, type) else config
    changes = {}
    for f in dataclasses.fields(base):
        if PARAM_KEY in f.metadata:
            v = values[f.metadata[PARAM_KEY].name]
            current = getattr(base, f.name)
            changes[f.name] = bool(v) if isinstance(current, bool) else type(current)(v)
    return dataclasses.replace(base, **changes)


def collect(owners: Iterable[type | object], extra: Iterable[ParamDef] = ()) -> tuple[ParamDef, ...]:
    """Every declaration of ``owners`` (config classes) and ``extra``, sorted by name; a name
    declared twice raises ValueError."""
    defs: dict[str, ParamDef] = {}
    for d in [p for o in owners for p in declared(o)] + list(extra):
        if d.name in defs:
            raise ValueError(f"parameter {d.name} declared twice")
        defs[d.name] = d
    return tuple(sorted(defs.values(), key=lambda d: d.name))
