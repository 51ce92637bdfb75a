"""The wind a ground station sets (SIH_WIND_N / SIH_WIND_E, PX4 SIH's names) is relayed to the
simulator as a PARAM_SET, once per change and never replayed at start."""
from __future__ import annotations

import pytest
from pymavlink.dialects.v20 import common as mavlink

from autopilot.app.compose import Vehicle
from autopilot.app.hil_client import HilClient, ScenarioPilot
from autopilot.flight.stack import FlightStack
from autopilot.mavlink.params import ParamStore
from coax_link import wire
from tests.sitl.simhelpers import AF


def test_a_wind_parameter_set_is_taken_once_for_the_simulator_and_a_stored_one_is_not_replayed(tmp_path):
    path = tmp_path / "params.json"
    vehicle = Vehicle(AF, ParamStore(path=path), estimator="truth")
    assert vehicle.take_sim_params() == []
    assert vehicle.params.set("SIH_WIND_N", 5.0) is None and vehicle.params.set("SIH_WIND_E", -2.5) is None
    assert vehicle.params.set("MPC_LAND_SPEED", 0.5) is None  # not the simulator's
    assert vehicle.take_sim_params() == [("SIH_WIND_N", 5.0), ("SIH_WIND_E", -2.5)]
    assert vehicle.take_sim_params() == []
    assert vehicle.params.set("SIH_WIND_N", 99.0) is not None and vehicle.take_sim_params() == []  # out of range
    restarted = Vehicle(AF, ParamStore(path=path), estimator="truth")
    assert restarted.params["SIH_WIND_N"] == 5.0 and restarted.take_sim_params() == []


@pytest.mark.parametrize("name, value", [("SIH_WIND_N", 5.0), ("SIH_WIND_E", -2.5)])
def test_the_relay_is_a_param_set_to_the_simulator(name, value):
    client = HilClient(ScenarioPilot(lambda: (FlightStack(AF), None)), host="127.0.0.1", port=1,
                       say=lambda *a, **k: None)
    frames = client._relay(3.0, [], [(name, value)])
    parser = mavlink.MAVLink(None)
    (msg,) = [m for m in parser.parse_buffer(frames) or []]
    assert msg.get_msgId() == mavlink.MAVLINK_MSG_ID_PARAM_SET
    assert (msg.target_system, msg.target_component) == (wire.SIM_SYSTEM_ID, wire.SIM_COMPONENT_ID)
    assert wire.decode_sim_param(msg) == (name, value) and msg.param_type == mavlink.MAV_PARAM_TYPE_REAL32
