"""The autopilot's battery estimate from what the battery monitor measures (BatterySample:
voltage and current), as PX4's ``Battery`` library makes it (parameters BAT_*, group "Battery
Calibration").

- Charge used: the current integrated over the time between samples (mAh).
- Voltage-based state of charge: the cell voltage, corrected for the load drop, placed linearly
  between BAT_V_EMPTY (0) and BAT_V_CHARGED (1). The correction adds BAT_R_INTERNAL x current
  to the pack voltage when BAT_R_INTERNAL > 0, else BAT_V_LOAD_DROP x throttle to the cell
  voltage (PX4's linear throttle model).
- Fused: it starts at the voltage-based value; each sample then subtracts the charge used
  since the last one over BAT_CAPACITY and pulls toward the voltage-based value with the weight
  3e-4 (1 - voltage-based) per 10 ms (PX4's per-update weight at its 100 Hz battery rate; the
  lower the voltage, the more it counts); it never exceeds 1 - used / BAT_CAPACITY.
- Reported: the fused value, or the monitor's own state of charge (a fuel gauge: the sample's
  ``remaining``) where that is lower (the cautious reading; the simulator's SYSTEM_BATTERY WRONG
  makes its gauge read low, docs/failures.md). The fused value goes on underneath, so the
  report comes back up when the gauge does.

The warning level (``BatteryWarning``, PX4's ``battery_status.warning``) is the fused state of
charge against BAT_LOW_THR, BAT_CRIT_THR and BAT_EMERGEN_THR (below each: low, critical,
emergency), as PX4's ``Battery::determineWarning``; the commander's battery failsafe acts on it
(COM_LOW_BAT_ACT, ``autopilot.commander.commander``).

No filtering (PX4 low-passes voltage and current; the simulator's samples are noise-free). A
sample without a current (NaN) counts no charge, and its voltage is corrected by the throttle
model (as PX4 falls back when no current is measured); counting resumes from the next one with a
current. A sample without a voltage (NaN) only counts charge: the voltage-based value is not
pulled towards (a first sample without one starts from a full pack less nothing).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntEnum

from autopilot.parameters import param
from coax_model.samples import BatterySample

GROUP = "Battery Calibration"
_WEIGHT_PER_S = 3e-4 / 0.01  # PX4: 3e-4 per update at 100 Hz


@dataclass(frozen=True)
class BatteryConfig:
    """The pack as the parameters describe it."""
    cells: int = param("BAT_N_CELLS", 3, 1, 16, "", "cells in series", group=GROUP)
    v_charged: float = param("BAT_V_CHARGED", 4.05, 3.0, 5.0, "V", "full cell voltage", group=GROUP)
    v_empty: float = param("BAT_V_EMPTY", 3.5, 2.5, 4.5, "V", "empty cell voltage", group=GROUP)
    v_load_drop: float = param("BAT_V_LOAD_DROP", 0.3, 0.0, 1.0, "V",
                               "cell voltage drop at full throttle; used only when BAT_R_INTERNAL is 0 or "
                               "no current is measured", group=GROUP)
    capacity_mah: float = param("BAT_CAPACITY", 5000.0, 100.0, 100_000.0, "mAh", "battery capacity", group=GROUP)
    # 0.08: the default airframe's simulated pack (3 cells x 0.3 V drop at its 11.4 A hover current)
    r_internal: float = param("BAT_R_INTERNAL", 0.08, 0.0, 1.0, "Ohm",
                              "internal resistance of the whole pack (0: use BAT_V_LOAD_DROP)", group=GROUP)
    # the warning levels of the battery failsafe (COM_LOW_BAT_ACT)
    low_thr: float = param("BAT_LOW_THR", 0.15, 0.12, 0.5, "norm",
                           "low battery threshold, state of charge: a warning", group=GROUP)
    crit_thr: float = param("BAT_CRIT_THR", 0.07, 0.05, 0.1, "norm",
                            "critical battery threshold, state of charge: COM_LOW_BAT_ACT", group=GROUP)
    emergency_thr: float = param("BAT_EMERGEN_THR", 0.05, 0.03, 0.07, "norm",
                                 "emergency battery threshold, state of charge: COM_LOW_BAT_ACT", group=GROUP)

    def problem(self) -> str | None:
        """Why this pack cannot be (None if it can): as the airframe loader refuses it."""
        if self.v_empty >= self.v_charged:
            return f"BAT_V_EMPTY ({self.v_empty:g} V) must be below BAT_V_CHARGED ({self.v_charged:g} V)"
        return None


class BatteryWarning(IntEnum):
    """PX4's battery_status warning levels (BATTERY_WARNING_*)."""
    NONE = 0
    LOW = 1
    CRITICAL = 2
    EMERGENCY = 3


@dataclass(frozen=True)
class BatteryEstimate:
    """What the autopilot reports (BATTERY_STATUS, SYS_STATUS)."""
    voltage_v: float  # pack, as measured, V
    current_a: float  # as measured, A (NaN: not measured)
    used_mah: float  # charge used since the first sample, mAh
    remaining: float  # state of charge, 0..1
    t: float  # sim time of the sample it comes from, s


def _fraction(x: float, lo: float, hi: float) -> float:
    """x placed linearly between lo (0) and hi (1), clamped."""
    if x <= lo:
        return 0.0
    if x >= hi:
        return 1.0
    return (x - lo) / (hi - lo)


class BatteryEstimator:
    """The estimate from the samples so far (``estimate`` is None before the first)."""

    def __init__(self, config: BatteryConfig = BatteryConfig()):
        self.config = config
        self.estimate: BatteryEstimate | None = None
        self._t = math.nan  # time of the last sample, s
        self._counting = False  # the last sample had a current: count the charge from it
        self._soc = math.nan  # the own state of charge (before the monitor's gauge is applied), 0..1

    @property
    def warning(self) -> BatteryWarning:
        """The warning level of the last estimate (NONE before the first sample)."""
        b, c = self.estimate, self.config
        if b is None:
            return BatteryWarning.NONE
        for level, thr in ((BatteryWarning.EMERGENCY, c.emergency_thr), (BatteryWarning.CRITICAL, c.crit_thr),
                           (BatteryWarning.LOW, c.low_thr)):
            if b.remaining < thr:
                return level
        return BatteryWarning.NONE

    def voltage_based(self, voltage_v: float, current_a: float, throttle: float) -> float:
        """State of charge from the load-compensated cell voltage, 0..1."""
        c = self.config
        if c.r_internal > 0.0 and math.isfinite(current_a):
            drop = c.r_internal * current_a / c.cells
        else:
            drop = c.v_load_drop * throttle
        return _fraction(voltage_v / c.cells + drop, c.v_empty, c.v_charged)

    def update(self, s: BatterySample, throttle: float = 0.0) -> BatteryEstimate:
        """Take one sample; ``throttle`` (0..1) is the rotor command's fraction of full speed
        (used only by the BAT_V_LOAD_DROP correction)."""
        c, last = self.config, self.estimate
        soc_v = self.voltage_based(s.voltage_v, s.current_a, throttle)
        measured = math.isfinite(s.current_a)
        dt = max(0.0, s.t - self._t) if last is not None else 0.0
        step_mah = s.current_a * dt / 3.6 if measured and self._counting else 0.0
        self._t, self._counting = s.t, measured
        if last is None:
            used, soc = 0.0, soc_v if math.isfinite(soc_v) else 1.0
        else:
            used = last.used_mah + step_mah
            soc = self._soc - step_mah / c.capacity_mah
            if math.isfinite(soc_v):
                w = min(1.0, _WEIGHT_PER_S * dt) * (1.0 - soc_v)
                soc += w * (soc_v - self._soc)
            soc = max(0.0, soc)
        self._soc = min(soc, max(0.0, 1.0 - used / c.capacity_mah))
        remaining = min(self._soc, s.remaining) if math.isfinite(s.remaining) else self._soc
        self.estimate = BatteryEstimate(s.voltage_v, s.current_a, used, remaining, s.t)
        return self.estimate
