"""A push: a horizontal force on the vehicle for a while, the disturbance-rejection test of
``coax-sim fly --push F,T`` (docs/control.md, "Disturbance rejection").

The force acts at the body CoM (``Plant.external_force_w``) along +x of W (east), signed, during
[start_s, start_s + duration_s); ``SimulatorCore.schedule_push`` applies it at the ticks it
steps, as it applies scheduled faults.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sitl.fault_schedule import TICK_TOL_S  # a tick at t is inside the push if start - this <= t < end - this

MAX_PUSH_N = 100.0  # |force_n| above this is refused (about 13 g on the paper's 0.75 kg vehicle)


@dataclass(frozen=True)
class Push:
    """A force of force_n (N, signed, along +x of W = east) from start_s for duration_s (s)."""
    force_n: float
    duration_s: float
    start_s: float

    def __post_init__(self) -> None:
        """ValueError (one line) unless |force_n| <= MAX_PUSH_N, duration_s > 0 and start_s >= 0,
        all finite."""
        if not math.isfinite(self.force_n) or abs(self.force_n) > MAX_PUSH_N:
            raise ValueError(f"push force {self.force_n!r} N: must be finite and within +-{MAX_PUSH_N:g} N")
        if not math.isfinite(self.duration_s) or self.duration_s <= 0.0:
            raise ValueError(f"push duration {self.duration_s!r} s: must be finite and > 0")
        if not math.isfinite(self.start_s) or self.start_s < 0.0:
            raise ValueError(f"push start {self.start_s!r} s: must be finite and >= 0")

    def force_w(self, t: float) -> np.ndarray:
        """The force at sim time t (s): [force_n, 0, 0] inside the push, else zeros (N, W)."""
        on = self.start_s - TICK_TOL_S <= t < self.start_s + self.duration_s - TICK_TOL_S
        return np.array([self.force_n if on else 0.0, 0.0, 0.0])


def parse_push(spec: str, start_s: float) -> Push:
    """``F,T`` (newtons towards +x, seconds) as a Push starting at start_s (s); ValueError naming
    the spec and what is wrong."""
    parts = spec.split(",")
    if len(parts) != 2:
        raise ValueError(f"--push {spec!r}: expected F,T (newtons towards +x east, seconds), e.g. 0.3,5")
    try:
        force, duration = (float(p) for p in parts)
    except ValueError:
        raise ValueError(f"--push {spec!r}: F and T must be numbers (newtons, seconds), e.g. 0.3,5") from None
    try:
        return Push(force, duration, start_s)
    except ValueError as e:
        raise ValueError(f"--push {spec!r}: {e}") from None
