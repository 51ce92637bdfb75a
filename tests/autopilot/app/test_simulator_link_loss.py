"""Simulator link loss (no HIL_SENSOR) seen from the ground station: the MAVLink vehicle flying on a
raw simulator over TCP; the simulator goes quiet for longer than the sensor timeout, then comes
back. The GCS is told (STATUSTEXT), gets HEARTBEAT and SYS_STATUS with every sensor unhealthy
while it lasts, and "Simulator link regained" when data comes back; the flight goes on; the ULog
has the texts and the failsafe_flags."""
from __future__ import annotations

import time

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mavlink

from autopilot.app.hil_client import SIM_LOST, SIM_REGAINED
from autopilot.commander.failsafe import FLAG_NAMES
from autopilot.mavlink.telemetry import SENSOR_BITS
from tests.autopilot.app.test_new_flight import Flight, take_off
from tests.sitl.simhelpers import AF

M = mavlink
SENSORS = sum(SENSOR_BITS.values())


@pytest.fixture
def flight(tmp_path):
    f = Flight(tmp_path / "autopilot.ulg")
    yield f
    f.finish()


def after(sent: list, pred) -> list:
    """The messages sent after the first one matching pred."""
    i = next(i for i, m in enumerate(sent) if pred(m))
    return sent[i + 1:]


def test_the_gcs_is_told_of_a_lost_simulator_and_the_flight_resumes(flight):
    sim, gcs, vehicle = flight.sim, flight.gcs, flight.vehicle
    sim.run(0.2)
    take_off(gcs, sim)
    sim.run(3.0)
    assert vehicle.commander.armed
    z = sim.core.plant.q[2]
    t_wall = time.monotonic()
    assert sim.conn.recv(65536) == b""  # the simulator quiet: after the sensor timeout the client drops the link
    assert time.monotonic() - t_wall >= 0.9
    sim.accept()  # it reconnects at once; the simulator takes the connection but stays quiet a little longer
    time.sleep(0.5)
    lost = (M.MAV_SEVERITY_CRITICAL, SIM_LOST)
    assert gcs.texts() == [lost] and vehicle.commander.failsafe_flags.simulator_link_lost
    during = after(gcs.sent, lambda m: m.get_type() == "STATUSTEXT")
    [status] = [m for m in during if m.get_type() == "SYS_STATUS"]
    assert status.onboard_control_sensors_present & SENSORS == SENSORS
    assert not status.onboard_control_sensors_health & SENSORS  # every sensor unhealthy while it lasts
    assert [m.get_type() for m in during].count("HEARTBEAT") == 1
    replies = sim.run(4.0)  # back: the same flight goes on, its climb to MIS_TAKEOFF_ALT (2 m) ends
    assert all(r.armed for r in replies) and abs(sim.core.plant.q[2] - AF.rest_height - 2.0) < 0.05
    assert gcs.texts() == [lost, (M.MAV_SEVERITY_INFO, SIM_REGAINED)]
    assert not vehicle.commander.failsafe_flags.simulator_link_lost
    back = after(gcs.sent, lambda m: m.get_type() == "STATUSTEXT" and m.text == SIM_REGAINED)
    assert [m for m in back if m.get_type() == "SYS_STATUS"][-1].onboard_control_sensors_health & SENSORS == SENSORS
    ulog = flight.finish()
    messages = [(m.timestamp, m.message) for m in ulog.logged_messages]
    assert [text for _, text in messages] == [SIM_LOST, SIM_REGAINED]
    flags = next(d.data for d in ulog.data_list if d.name == "failsafe_flags")
    assert set(FLAG_NAMES) <= set(flags)
    lost_rows = np.flatnonzero(flags["simulator_link_lost"])
    assert len(lost_rows) == 1 and flags["timestamp"][lost_rows[0]] == messages[0][0]  # logged at the loss
    assert flags["simulator_link_lost"][-1] == 0 and z > AF.rest_height + 0.5  # it was climbing when lost
