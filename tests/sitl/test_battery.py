"""The simulator's battery (sitl/battery.py in SimulatorCore): the current from the rotor speeds
the plant has, the charge drawn, the voltage under load, the report rate, and no feedback."""
import dataclasses

import numpy as np
import pytest

from coax_model.airframe import load_airframe
from coax_model.dynamics import hover_input
from coax_model.samples import BatterySample
from sitl.core import SimulatorCore
from tests.battery_checks import hover_current_a

AF = load_airframe()
PACK = AF.battery
HOVER = hover_input(AF)


def run(core, seconds, cmd=HOVER, armed=True) -> list[BatterySample]:
    out = []
    for _ in range(round(seconds / core.period)):
        samples, _ = core.sensor_step(want_truth=False)
        out += [s for s in samples if isinstance(s, BatterySample)]
        core.apply(cmd, armed)
        core.advance()
    return out


def test_hover_current_is_plausible_for_the_airframes_mass():
    core = SimulatorCore(AF, sensors=False)
    run(core, 1.0)  # the rotors reach hover speed
    hover_a = hover_current_a(AF)
    assert core.battery.current_a == pytest.approx(hover_a, rel=1e-3)
    assert 100.0 < (core.battery.current_a * PACK.cells * PACK.v_charged - PACK.avionics_w) / AF.total_mass < 250.0
    assert 10.0 < PACK.capacity_mah / 1000.0 / hover_a * 60.0 < 40.0  # minutes of hover on a full pack


def test_the_current_follows_the_rotor_states_not_the_command():
    core = SimulatorCore(AF, sensors=False)
    run(core, 0.1, armed=False)
    run(core, core.period)  # hover commanded for one period: the rotors lag (tau_up 12.5 ms)
    core.sensor_step(want_truth=False)
    w = core.state[16:18]
    assert w.max() < 0.5 * HOVER[2]
    assert core.battery.current_a < 0.2 * hover_current_a(AF)
    b = PACK
    p = b.avionics_w + b.hover_w_per_kg * AF.total_mass * 0.5 * float(np.sum((w / HOVER[2]) ** 3))
    assert core.battery.current_a == pytest.approx(p / (b.cells * b.v_charged), rel=1e-12)


def test_charge_drawn_and_voltage_under_load():
    core = SimulatorCore(AF, sensors=False)
    run(core, 1.0)
    used0 = core.battery.used_mah
    samples = run(core, 10.0)
    hover_a = hover_current_a(AF)
    assert core.battery.used_mah - used0 == pytest.approx(hover_a * 10.0 / 3.6, rel=1e-3)
    s = samples[-1]
    soc = 1.0 - s.used_mah / PACK.capacity_mah
    assert s.remaining == pytest.approx(soc)
    loaded = PACK.cells * (PACK.v_empty + (PACK.v_charged - PACK.v_empty) * soc - PACK.v_load_drop)
    assert s.voltage_v == pytest.approx(loaded, abs=0.01)  # v_load_drop per cell at hover current
    run(core, 1.0, armed=False)  # rotors stopped: the voltage recovers to the avionics' small drop
    assert core.battery.voltage_v > s.voltage_v + 0.8 * PACK.cells * PACK.v_load_drop


def test_reported_every_25th_step_from_step_0_at_its_time():
    core = SimulatorCore(AF, seed=1)
    ticks = []
    for k in range(251):
        samples, _ = core.sensor_step()
        b = [s for s in samples if isinstance(s, BatterySample)]
        if b:
            ticks.append(k)
            assert b[0].t == core.t and samples[-1] is b[0]  # after the sensors' samples
        core.apply(np.zeros(4), False)
        core.advance()
    assert ticks == list(range(0, 251, 25))  # 10 Hz on the 250 Hz clock


def test_an_empty_pack_flies_on_and_changes_nothing_else():
    """The battery draws no random numbers and feeds nothing back: a drained pack leaves every
    sensor sample and plant state as they were."""
    full, empty = SimulatorCore(AF, seed=4), SimulatorCore(AF, seed=4)
    empty.battery.used_mah = 2 * PACK.capacity_mah
    for k in range(300):
        (a, _), (b, _) = full.sensor_step(), empty.sensor_step()
        assert repr([s for s in a if not isinstance(s, BatterySample)]) == repr(
            [s for s in b if not isinstance(s, BatterySample)])
        cmd = HOVER if k > 20 else np.zeros(4)
        for core in (full, empty):
            core.apply(cmd, k > 20)
            core.advance()
        assert np.array_equal(full.state, empty.state)
    assert empty.battery.remaining == 0.0
    drop = PACK.v_load_drop * empty.battery.current_a / hover_current_a(AF)
    assert empty.battery.voltage_v == pytest.approx(PACK.cells * (PACK.v_empty - drop))


def test_the_pack_comes_from_the_airframe():
    af = AF.replace(battery=dataclasses.replace(PACK, cells=4, capacity_mah=2000.0))
    core = SimulatorCore(af, sensors=False)
    run(core, 1.0)
    assert core.battery.current_a == pytest.approx(hover_current_a(af), rel=1e-3)
    assert core.battery.voltage_v == pytest.approx(4 * (PACK.v_charged - PACK.v_load_drop), abs=0.05)
