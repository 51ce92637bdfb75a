"""The battery estimate (autopilot/flight/battery.py) against known drains: charge counted from
the current, the voltage-based value with its load compensation, and their fusion."""
import dataclasses
import math

import pytest

from autopilot.flight.battery import BatteryConfig, BatteryEstimator, BatteryWarning
from autopilot.parameters import declared
from coax_model.airframe import load_airframe
from coax_model.dynamics import hover_input
from coax_model.samples import BatterySample
from sitl.battery import BatteryModel
from tests.battery_checks import hover_current_a

AF = load_airframe()
W_HOVER = float(hover_input(AF)[2])
CFG = BatteryConfig()


def fly(model: BatteryModel, estimator: BatteryEstimator, seconds: float, w: float, t0: float = 0.0) -> float:
    """The simulator's pack at rotor speed w for ``seconds`` (250 Hz), sampled at 10 Hz into the
    estimator; the end time."""
    n = round(seconds * 250)
    for k in range(n + 1):
        t = t0 + k / 250
        model.update(t, w, w)
        if k % 25 == 0:
            estimator.update(model.sample(t))
    return t0 + n / 250


def test_remaining_follows_a_known_hover_drain():
    model = BatteryModel(AF.battery, AF.total_mass, W_HOVER)
    model.update(0.0, 0.0, 0.0)
    pack = AF.battery
    hover_a = hover_current_a(AF)
    r_pack = pack.cells * pack.v_load_drop / hover_a  # the simulator's sag as a resistance
    est = BatteryEstimator(dataclasses.replace(CFG, r_internal=r_pack))
    fly(model, est, 300.0, W_HOVER)
    e = est.estimate
    assert e.used_mah == pytest.approx(hover_a * 300.0 / 3.6, rel=1e-3)  # 10 Hz count of a steady current
    assert e.remaining == pytest.approx(model.remaining, abs=2e-3)
    assert e.remaining == pytest.approx(1.0 - e.used_mah / CFG.capacity_mah, abs=2e-3)
    assert e.voltage_v == model.voltage_v and e.current_a == model.current_a


def test_it_starts_from_the_voltage():
    est = BatteryEstimator()
    half = CFG.cells * (CFG.v_empty + 0.5 * (CFG.v_charged - CFG.v_empty))
    assert est.update(BatterySample(5.0, half, 0.0, 2500.0, 0.5)).remaining == pytest.approx(0.5)
    assert est.estimate.used_mah == 0.0  # counted from the first sample, not taken from the pack


def test_load_compensation_by_resistance_or_by_throttle():
    est = BatteryEstimator(dataclasses.replace(CFG, r_internal=0.03))
    assert est.voltage_based(11.1, 10.0, 0.9) == pytest.approx((3.7 + 0.03 * 10.0 / 3 - 3.5) / 0.55)  # R x I, pack
    est.config = dataclasses.replace(CFG, r_internal=0.0)
    assert est.voltage_based(11.1, 10.0, 0.5) == pytest.approx((3.7 + 0.3 * 0.5 - 3.5) / 0.55)  # drop x throttle
    assert est.voltage_based(9.0, 10.0, 0.0) == 0.0 and est.voltage_based(13.5, 0.0, 0.0) == 1.0  # clamped


def test_a_low_voltage_pulls_the_estimate_down_at_px4s_rate():
    est = BatteryEstimator(dataclasses.replace(CFG, r_internal=0.0))
    full, low = CFG.cells * CFG.v_charged, CFG.cells * (CFG.v_empty + 0.2 * (CFG.v_charged - CFG.v_empty))
    est.update(BatterySample(0.0, full, 0.0, 0.0, 1.0))
    for k in range(1, 11):  # 1 s at 10 Hz, no current: only the voltage moves it
        est.update(BatterySample(k / 10, low, 0.0, 0.0, 1.0))
    w = 3e-4 * 10 * (1 - 0.2)  # per 100 ms sample: PX4's 3e-4 per 10 ms update
    assert est.estimate.remaining == pytest.approx(0.2 + 0.8 * (1 - w) ** 10, rel=1e-9)


def test_never_above_what_the_count_leaves():
    est = BatteryEstimator()
    for k in range(11):  # a pack that claims to be full while 50 A flow for 1 s
        est.update(BatterySample(k / 10, CFG.cells * CFG.v_charged + 5.0, 50.0, 0.0, 1.0))
    assert est.estimate.used_mah == pytest.approx(50.0 / 3.6)
    assert est.estimate.remaining == pytest.approx(1.0 - est.estimate.used_mah / CFG.capacity_mah)


def test_a_sample_without_current_counts_nothing_across_the_gap():
    est = BatteryEstimator()
    v = CFG.cells * CFG.v_charged
    est.update(BatterySample(0.0, v, 10.0, 0.0, 1.0))
    est.update(BatterySample(0.1, v, 10.0, 0.0, 1.0))
    est.update(BatterySample(0.2, v, math.nan, 0.0, 1.0))
    est.update(BatterySample(5.0, v, 10.0, 0.0, 1.0))  # counting restarts here
    est.update(BatterySample(5.1, v, 10.0, 0.0, 1.0))
    assert est.estimate.used_mah == pytest.approx(2 * 10.0 * 0.1 / 3.6)


def test_a_sample_without_voltage_keeps_the_estimate():
    """MAVLink's unknown voltage (NaN after decoding) must not read as an empty pack."""
    est = BatteryEstimator()
    v = CFG.cells * CFG.v_charged
    est.update(BatterySample(0.0, v, 10.0, 0.0, 1.0))
    est.update(BatterySample(0.1, math.nan, 10.0, 0.0, 1.0))
    est.update(BatterySample(0.2, v, 10.0, 0.0, 1.0))
    assert est.estimate.remaining == pytest.approx(1.0 - 2 * 10.0 * 0.1 / 3.6 / CFG.capacity_mah, abs=1e-3)
    first = BatteryEstimator()
    first.update(BatterySample(0.0, math.nan, 10.0, 0.0, 1.0))
    assert first.estimate.remaining == 1.0


def test_without_a_current_the_throttle_model_corrects_the_voltage():
    est = BatteryEstimator()  # BAT_R_INTERNAL > 0, but no current to use it with
    sagged = CFG.cells * (CFG.v_charged - CFG.v_load_drop)
    assert est.voltage_based(sagged, math.nan, 1.0) == pytest.approx(1.0)
    assert est.voltage_based(sagged, math.nan, 0.0) < 0.5


def test_parameters_are_px4s_battery_calibration():
    defs = {d.name: d for d in declared(BatteryConfig)}
    assert set(defs) == {"BAT_N_CELLS", "BAT_V_CHARGED", "BAT_V_EMPTY", "BAT_V_LOAD_DROP", "BAT_CAPACITY",
                         "BAT_R_INTERNAL", "BAT_LOW_THR", "BAT_CRIT_THR", "BAT_EMERGEN_THR"}
    assert {d.group for d in defs.values()} == {"Battery Calibration"}
    assert not any(d.inert for d in defs.values())  # the thresholds drive the battery failsafe
    assert [defs[n].default for n in ("BAT_LOW_THR", "BAT_CRIT_THR", "BAT_EMERGEN_THR")] == [0.15, 0.07, 0.05]  # PX4's
    assert [defs[n].default for n in ("BAT_N_CELLS", "BAT_CAPACITY", "BAT_R_INTERNAL")] == [3, 5000.0, 0.08]


@pytest.mark.parametrize("remaining, level", [(0.5, BatteryWarning.NONE), (0.14, BatteryWarning.LOW),
                                              (0.06, BatteryWarning.CRITICAL), (0.04, BatteryWarning.EMERGENCY)])
def test_the_warning_level_is_the_state_of_charge_below_px4s_thresholds(remaining, level):
    """BAT_LOW_THR 0.15, BAT_CRIT_THR 0.07, BAT_EMERGEN_THR 0.05 (PX4's Battery::determineWarning)."""
    est = BatteryEstimator()
    assert est.warning is BatteryWarning.NONE  # no sample yet
    est.estimate = dataclasses.replace(est.update(BatterySample(0.0, 12.0, 1.0, 0.0, 1.0)), remaining=remaining)
    assert est.warning is level
