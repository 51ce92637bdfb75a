"""Parameter declarations, as PX4 declares them beside the module that owns them (its per-module
``module.yaml``): a config dataclass names, for each field a user may set from a ground
station, the parameter that sets it (name, type, default, unit, range, description, group).

    @dataclass(frozen=True)
    class LandConfig:
        speed_mps: float = param("MPC_LAND_SPEED", 0.4, 0.05, 1.0, "m/s", "descent speed of a landing")

The field's default *is* the parameter's default (one default per knob). A tuple field takes
one parameter per element (``param_tuple``), and a field holding a config dataclass brings
that config's declarations along. ``declared(cls)`` lists a config's parameters;
``configured(cls_or_config, values)`` builds the config the parameter values describe and
``param_values(config)`` is its inverse. The parameter store (``autopilot.mavlink.params``)
collects the declarations of every owner (its ``PARAM_OWNERS``).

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
from typing import Any, TypeVar, overload

INT32, REAL32 = "INT32", "REAL32"
NAME_LEN = 16  # PARAM_VALUE.param_id, chars
INERT_PREFIX = "INERT: "
PARAM_KEY = "param"  # dataclass field metadata key of a declaration
ELEMENTS_KEY = "params"  # ... of a tuple field's declarations, one per element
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
        x = float(value)
        if math.isnan(x):
            raise ValueError(f"{self.name}: NaN is not a value")
        parsed: Value
        if self.kind == INT32:
            if not x.is_integer():
                raise ValueError(f"{self.name}: needs an integer, not {x:g}")
            parsed = int(x)
            inside = self.min <= parsed <= self.max
        else:
            parsed = x
            inside = f32(self.min) <= f32(x) <= f32(self.max)  # as the float32 on the wire
        if not inside:
            raise ValueError(f"{self.name}: {parsed:g} not in [{self.min:g}, {self.max:g}]")
        return parsed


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


def param_tuple(*defs: ParamDef) -> Any:
    """A tuple field set by one parameter per element, in the field's order (``define`` each);
    the field's default is the tuple of the parameters' defaults."""
    return dataclasses.field(default=tuple(d.default for d in defs), metadata={ELEMENTS_KEY: defs})


def _field_defs(f: dataclasses.Field) -> tuple[ParamDef, ...]:
    return (f.metadata[PARAM_KEY],) if PARAM_KEY in f.metadata else tuple(f.metadata.get(ELEMENTS_KEY, ()))


def _nested(config: type | object, f: dataclasses.Field) -> object | None:
    """The config dataclass instance a field holds (on a class: its default), if it holds one."""
    if not isinstance(config, type):
        value = getattr(config, f.name)
    elif f.default is not dataclasses.MISSING:
        value = f.default
    elif f.default_factory is not dataclasses.MISSING:
        value = f.default_factory()
    else:
        return None
    return value if dataclasses.is_dataclass(value) and not isinstance(value, type) else None


def declared(config: type | object) -> tuple[ParamDef, ...]:
    """The parameters a config dataclass (class or instance) declares, in field order (a
    nested config's in its place)."""
    defs: list[ParamDef] = []
    for f in dataclasses.fields(config):  # type: ignore[arg-type]
        defs += _field_defs(f)
        if (inner := _nested(config, f)) is not None:
            defs += declared(inner)
    return tuple(defs)


def _as_field(current: object, value: Value) -> Any:
    """A parameter value as the type of the field value it replaces (bool for a switch)."""
    return bool(value) if isinstance(current, bool) else type(current)(value)  # type: ignore[call-arg]


@overload
def configured(config: type[C], values: Mapping[str, Value]) -> C: ...
@overload
def configured(config: C, values: Mapping[str, Value]) -> C: ...


def configured(config: Any, values: Mapping[str, Value]) -> Any:
    """The config (a new instance from a class, or a copy of an instance) with every declared
    field set from ``values`` (name -> value), converted to the field's type."""
    base: Any = config() if isinstance(config, type) else config
    changes: dict[str, Any] = {}
    for f in dataclasses.fields(base):
        current = getattr(base, f.name)
        if PARAM_KEY in f.metadata:
            changes[f.name] = _as_field(current, values[f.metadata[PARAM_KEY].name])
        elif ELEMENTS_KEY in f.metadata:
            changes[f.name] = tuple(_as_field(c, values[d.name])
                                    for c, d in zip(current, f.metadata[ELEMENTS_KEY], strict=True))
        elif (inner := _nested(base, f)) is not None and declared(inner):
            changes[f.name] = configured(inner, values)
    return dataclasses.replace(base, **changes)


def param_values(config: object) -> dict[str, Value]:
    """name -> value of every parameter a config instance declares, as the store holds it (a
    switch as 0/1); the inverse of ``configured``. A field outside its range raises ValueError."""
    values: dict[str, Value] = {}
    for f in dataclasses.fields(config):  # type: ignore[arg-type]
        current = getattr(config, f.name)
        if defs := _field_defs(f):
            elements = current if ELEMENTS_KEY in f.metadata else (current,)
            for d, v in zip(defs, elements, strict=True):
                values[d.name] = d.parse(int(v) if isinstance(v, bool) else v)
        elif (inner := _nested(config, f)) is not None:
            values.update(param_values(inner))
    return values


def collect(owners: Iterable[type | object], extra: Iterable[ParamDef] = ()) -> tuple[ParamDef, ...]:
    """Every declaration of ``owners`` (config classes) and ``extra``, sorted by name; a name
    declared twice raises ValueError."""
    defs: dict[str, ParamDef] = {}
    for d in [p for o in owners for p in declared(o)] + list(extra):
        if d.name in defs:
            raise ValueError(f"parameter {d.name} declared twice")
        defs[d.name] = d
    return tuple(sorted(defs.values(), key=lambda d: d.name))
