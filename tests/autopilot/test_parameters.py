"""Declaring parameters beside a config's fields: the declarations, a config built from values
and back, tuples of parameters and nested configs."""
from dataclasses import dataclass, field

import pytest

from autopilot.parameters import INT32, REAL32, collect, configured, declared, define, param, param_tuple, param_values


@dataclass(frozen=True)
class Inner:
    gains: tuple[float, ...] = param_tuple(define("T_GAIN_A", 1.5, 0.0, 10.0, "1/s", "gain a", group="T"),
                                           define("T_GAIN_B", 2.5, 0.0, 10.0, "1/s", "gain b", group="T"))


@dataclass(frozen=True)
class Outer:
    rate_hz: float = 100.0  # not a parameter
    inner: Inner = field(default_factory=Inner)
    on: bool = param("T_ON", True, 0, 1, "", "switch", group="T")
    count: int = param("T_COUNT", 3, 1, 9, "", "how many", group="T", inert=True)


def test_declarations_in_field_order_with_types_and_the_inert_prefix():
    defs = declared(Outer)
    assert [d.name for d in defs] == ["T_GAIN_A", "T_GAIN_B", "T_ON", "T_COUNT"]
    a, _, on, count = defs
    assert (a.kind, a.default, a.unit) == (REAL32, 1.5, "1/s")
    assert (on.kind, on.default, on.min, on.max) == (INT32, 1, 0, 1)  # a switch is an INT32 0/1
    assert count.inert and count.description == "INERT: how many" and not on.inert
    assert Inner().gains == (1.5, 2.5) and declared(Outer()) == defs


def test_configured_sets_declared_fields_only_and_param_values_is_its_inverse():
    values = {"T_GAIN_A": 4.0, "T_GAIN_B": 0.5, "T_ON": 0, "T_COUNT": 7}
    c = configured(Outer(rate_hz=50.0), values)
    assert c == Outer(rate_hz=50.0, inner=Inner(gains=(4.0, 0.5)), on=False, count=7)
    assert c.on is False and isinstance(c.count, int)
    assert param_values(c) == values
    assert param_values(Outer()) == {d.name: d.default for d in declared(Outer)}


def test_a_value_outside_its_range_or_a_name_declared_twice_raises():
    with pytest.raises(ValueError, match=r"T_COUNT: 12 not in \[1, 9\]"):
        param_values(Outer(count=12))
    with pytest.raises(ValueError, match="T_ON declared twice"):
        collect([Outer], [define("T_ON", 0, 0, 1, "", "again", group="T")])
    assert [d.name for d in collect([Outer])] == ["T_COUNT", "T_GAIN_A", "T_GAIN_B", "T_ON"]  # index order
