"""The battery as the vehicle reports it: the simulator's BatterySample (as over the simulator
link) -> the estimate (autopilot/flight/battery.py) -> BATTERY_STATUS / SYS_STATUS to the GCS;
unknown before any battery data; snapshots read the estimate without changing it."""
import dataclasses
import math

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mavlink

from autopilot.commander.modes import Mode
from tests.autopilot.mavlink.linkloop import LinkLoop
from tests.battery_checks import hover_current_a

M = mavlink


def command(loop, cmd, *p):
    t0 = loop.t
    loop.send(loop.gcs.command_long_encode(1, 1, cmd, 0, *(list(p) + [math.nan] * (7 - len(p)))))
    return [m for m in loop.take("COMMAND_ACK", t0 - 1e-9) if m.command == cmd][-1]


def same_snapshot(a, b) -> bool:
    for f in dataclasses.fields(a):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if isinstance(x, np.ndarray):
            if not np.array_equal(x, y, equal_nan=True):
                return False
        elif not (x == y or (isinstance(x, float) and math.isnan(x) and math.isnan(y))):
            return False
    return True


def test_battery_drained_while_hovering_as_the_gcs_sees_it():
    loop = LinkLoop()
    loop.run(1.0)
    assert command(loop, M.MAV_CMD_COMPONENT_ARM_DISARM, 1).result == M.MAV_RESULT_ACCEPTED
    assert command(loop, M.MAV_CMD_NAV_TAKEOFF).result == M.MAV_RESULT_ACCEPTED
    assert loop.run(20.0, until=lambda lp: lp.vehicle.mode is Mode.HOLD and lp.t > 3.0)
    t0 = loop.t
    loop.run(10.0)
    af, sim = loop.core.plant.airframe, loop.core.battery
    hover_a = hover_current_a(af)
    st = loop.take("SYS_STATUS", t0)[-1]
    assert st.current_battery / 100 == pytest.approx(hover_a, rel=0.03)  # cA
    assert st.voltage_battery / 1000 == pytest.approx(sim.voltage_v, abs=0.05)  # mV, under load
    bs = loop.take("BATTERY_STATUS", t0)
    first, last = bs[0], bs[-1]
    dt = (len(bs) - 1) / 0.5  # the GCS stream runs at 0.5 Hz
    assert last.current_consumed - first.current_consumed == pytest.approx(hover_a * dt / 3.6, abs=2)  # mAh
    assert loop.module.battery.estimate.used_mah == pytest.approx(sim.used_mah, rel=0.01)
    assert last.battery_remaining < first.battery_remaining <= 100
    assert last.battery_remaining <= 100 * (1 - last.current_consumed / loop.params["BAT_CAPACITY"]) + 0.5
    # the default BAT_* parameters describe the default airframe's pack: the estimate under load
    # is the true state of charge (a BAT_R_INTERNAL of 0.02 Ohm read ~15 points low here)
    assert last.battery_remaining == pytest.approx(100 * sim.remaining, abs=1.5)


def test_without_battery_data_it_is_reported_unknown():
    loop = LinkLoop()  # no step yet: no BatterySample has arrived (as from an older simulator)
    assert loop.module.battery.estimate is None
    assert command(loop, M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_BATTERY_STATUS).result == M.MAV_RESULT_ACCEPTED
    assert command(loop, M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_SYS_STATUS).result == M.MAV_RESULT_ACCEPTED
    (b,) = loop.take("BATTERY_STATUS")
    assert b.voltages == [65535] * 10 and (b.current_battery, b.current_consumed, b.battery_remaining) == (-1, -1, -1)
    (st,) = loop.take("SYS_STATUS")
    assert (st.voltage_battery, st.current_battery, st.battery_remaining) == (65535, -1, -1)
    loop.step()  # the simulator's first step carries a BatterySample
    command(loop, M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_BATTERY_STATUS)
    b = loop.take("BATTERY_STATUS")[-1]
    assert b.voltages[0] == pytest.approx(1000 * loop.core.battery.voltage_v, abs=1) and b.battery_remaining > 95


def test_a_snapshot_reads_the_battery_without_changing_it():
    loop = LinkLoop()
    loop.run(0.5)
    m = loop.module
    before = dict(vars(m.battery))
    a, b = m.snapshot(loop.t), m.snapshot(loop.t)
    assert same_snapshot(a, b)
    assert vars(m.battery) == before
    assert a.battery_v == m.battery.estimate.voltage_v and a.battery_remaining == m.battery.estimate.remaining


def test_bat_parameters_reconfigure_the_estimate():
    loop = LinkLoop()
    loop.run(0.5)
    assert loop.params.set("BAT_CAPACITY", 2500.0) is None
    assert loop.params.set("BAT_N_CELLS", 4) is None
    est = loop.module.battery
    assert (est.config.capacity_mah, est.config.cells) == (2500.0, 4)
    assert est.voltage_based(loop.core.battery.voltage_v, 0.0, 0.0) == 0.0  # a full 3S pack read as 4 cells: empty
    # an impossible pack is refused, as the airframe loader refuses it, and nothing changes
    reason = loop.params.set("BAT_V_EMPTY", 4.2)
    assert reason is not None and "BAT_V_CHARGED" in reason
    assert loop.params["BAT_V_EMPTY"] == 3.5 and est.config.v_empty == 3.5
