"""Faults scheduled in sim time (``--fault "t=20:gps:off"``), parsed for ``SimulatorCore.schedule``.

A spec is ``t=SECONDS:UNIT:TYPE``: UNIT one of gyro, accel, mag, baro, gps, battery, motorN,
servoN (N = 1 or 2: motor1 upper / motor2 lower rotor, servo1 pitch / servo2 roll hinge; a bare
motor or servo means both, instance 0); TYPE one of ok, off, stuck, garbage, wrong, slow,
delayed, intermittent. A spec the simulator would not apply raises ValueError (one line).
"""
from __future__ import annotations

import math
import re
from typing import NamedTuple

from coax_link import failures as f
from coax_link.failures import TYPES, UNITS  # the short names

# a fault (or a push) at T acts from the first tick at or after T - this: a tick time summed from
# 4 ms steps may fall a rounding error short of T
TICK_TOL_S = 1e-9
_SPEC = re.compile(r"t=([^:]*):([a-z]+)(\d*):([a-z]*)")


class Fault(NamedTuple):
    t: float  # sim time, s
    unit: int  # FAILURE_UNIT
    type_: int  # FAILURE_TYPE
    instance: int  # 0 = all, else 1-based


def parse_fault(spec: str) -> Fault:
    """One spec as a Fault; ValueError naming the spec and what is wrong."""
    m = _SPEC.fullmatch(spec.strip().lower())
    if m is None:
        raise ValueError(f"fault {spec!r}: expected t=SECONDS:UNIT:TYPE, e.g. t=20:gps:off")
    t_text, unit, number, type_ = m.groups()
    try:
        t = float(t_text)
    except ValueError:
        raise ValueError(f"fault {spec!r}: the time {t_text!r} is not a number of seconds") from None
    if not math.isfinite(t) or t < 0:
        raise ValueError(f"fault {spec!r}: the time must be finite and >= 0 s")
    if unit not in UNITS:
        names = ", ".join(UNITS)
        raise ValueError(f"fault {spec!r}: unknown unit {unit!r} (one of {names}; motor and servo take 1 or 2)")
    if number and unit not in ("motor", "servo"):
        raise ValueError(f"fault {spec!r}: {unit} has no instance number")
    if type_ not in TYPES:
        raise ValueError(f"fault {spec!r}: unknown type {type_!r} (one of {', '.join(TYPES)})")
    fault = Fault(t, UNITS[unit], TYPES[type_], int(number) if number else (1 if unit not in ("motor", "servo") else 0))
    why = f.check(fault.unit, fault.type_, fault.instance)
    if why is not None:
        raise ValueError(f"fault {spec!r}: {why}")
    return fault


def parse_faults(specs) -> list[Fault]:
    """The specs as Faults sorted by time (stable: specs at the same time keep their order)."""
    return sorted((parse_fault(s) for s in specs), key=lambda x: x.t)
