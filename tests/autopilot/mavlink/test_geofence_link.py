"""The geofence through the MAVLink module (in process, packed bytes, sim time): a FENCE upload
reaches the navigator, a mission that leaves it is refused with MISSION_ACK INVALID and a
STATUSTEXT, so is a fence that leaves the stored mission outside, a DO_REPOSITION outside it
is DENIED, and GF_* parameter sets reach it."""
import math

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mavlink

from autopilot.app.compose import build_vehicle
from autopilot.flight.battery import BatteryEstimator
from autopilot.mavlink.link import GCS
from coax_model.frames import ned_to_geodetic
from tests.autopilot.mavlink.linkloop import AF, LinkLoop

M = mavlink
NAN = math.nan
FENCE = M.MAV_MISSION_TYPE_FENCE


@pytest.fixture
def loop():
    lp = LinkLoop()
    lp.run(0.2)
    return lp


def replies(loop, n, name):
    """The messages of a type received on the GCS link since the GCS had received n messages."""
    return [m for _, link, m in loop.received[n:] if m.get_type() == name and link == GCS]


def upload(loop, items, mission_type=M.MAV_MISSION_TYPE_MISSION):
    """The MISSION_ACK of an upload and the STATUSTEXTs that came with it."""
    assert [m.seq for m in items] == list(range(len(items)))
    n = len(loop.received)
    loop.send(loop.gcs.mission_count_encode(1, 1, len(items), mission_type))
    for _ in items:
        loop.send(items[replies(loop, n, "MISSION_REQUEST_INT")[-1].seq])
    (ack,) = replies(loop, n, "MISSION_ACK")
    return ack, [m.text for m in replies(loop, n, "STATUSTEXT")]


def lat_lon_e7(loop, north, east):
    lat, lon, _ = ned_to_geodetic(np.array([north, east, 0.0]), loop.core.home)
    return round(lat * 1e7), round(lon * 1e7)


def waypoint(loop, seq, north, east, alt):
    return loop.gcs.mission_item_int_encode(1, 1, seq, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, M.MAV_CMD_NAV_WAYPOINT,
                                            0, 1, 0, 0.3, 0, NAN, *lat_lon_e7(loop, north, east), alt, 0)


def circle(loop, north, east, radius_m, cmd=M.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION, seq=0):
    return loop.gcs.mission_item_int_encode(1, 1, seq, M.MAV_FRAME_GLOBAL_INT, cmd, 0, 1, radius_m, 0, 0, 0,
                                            *lat_lon_e7(loop, north, east), 0.0, FENCE)


def reposition(loop, north, east, rel_alt):
    """The COMMAND_ACK result of a DO_REPOSITION (COMMAND_INT, relative altitude) and the texts after it."""
    n = len(loop.received)
    loop.send(loop.gcs.command_int_encode(1, 1, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, M.MAV_CMD_DO_REPOSITION, 0, 0,
                                          -1, 1, 0, NAN, *lat_lon_e7(loop, north, east), rel_alt))
    (ack,) = replies(loop, n, "COMMAND_ACK")
    return ack.result, [m.text for m in replies(loop, n, "STATUSTEXT")]


def test_a_mission_leaving_the_uploaded_fence_is_refused(loop):
    ack, texts = upload(loop, [circle(loop, 0.0, 0.0, 5.0)], FENCE)
    assert (ack.type, ack.mission_type, texts) == (M.MAV_MISSION_ACCEPTED, FENCE, [])
    assert [z.kind for z in loop.vehicle.navigator.geofence.zones] == ["circle"]
    ack, texts = upload(loop, [waypoint(loop, 0, 0.0, 0.0, 2.0), waypoint(loop, 1, 8.0, 0.0, 2.0)])
    assert (ack.type, ack.mission_type) == (M.MAV_MISSION_INVALID, M.MAV_MISSION_TYPE_MISSION)
    assert texts == ["Mission rejected: waypoint 2 outside geofence"]
    assert loop.vehicle.navigator.items == []  # the stored mission stays as it was
    ack, _ = upload(loop, [waypoint(loop, 0, 0.0, 0.0, 2.0), waypoint(loop, 1, 4.0, 0.0, 2.0)])
    assert ack.type == M.MAV_MISSION_ACCEPTED


def test_a_fence_leaving_the_stored_mission_or_home_outside_is_refused(loop):
    ack, _ = upload(loop, [waypoint(loop, 0, 0.0, 0.0, 2.0), waypoint(loop, 1, 8.0, 0.0, 2.0)])
    assert ack.type == M.MAV_MISSION_ACCEPTED
    ack, texts = upload(loop, [circle(loop, 0.0, 0.0, 5.0)], FENCE)
    assert (ack.type, ack.mission_type) == (M.MAV_MISSION_INVALID, FENCE)
    assert texts == ["Fence rejected: waypoint 2 outside geofence"]
    no_fly = circle(loop, 0.0, 0.0, 1.0, M.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION, seq=1)
    ack, texts = upload(loop, [circle(loop, 0.0, 0.0, 10.0), no_fly], FENCE)
    assert (ack.type, texts) == (M.MAV_MISSION_INVALID, ["Fence rejected: home outside geofence"])
    assert loop.vehicle.navigator.geofence.zones == ()  # nothing stored


def test_a_reposition_outside_the_fence_is_denied(loop):
    assert upload(loop, [circle(loop, 0.0, 0.0, 5.0)], FENCE)[0].type == M.MAV_MISSION_ACCEPTED
    assert reposition(loop, 8.0, 0.0, 2.0) == (M.MAV_RESULT_DENIED, ["Reposition denied: outside geofence"])
    assert reposition(loop, 3.0, 0.0, 2.0)[0] == M.MAV_RESULT_TEMPORARILY_REJECTED  # inside: only not flying
    assert loop.params.set("GF_ACTION", 1) is None  # warning only: PX4 lets it go
    assert reposition(loop, 8.0, 0.0, 2.0)[0] == M.MAV_RESULT_TEMPORARILY_REJECTED


def test_geofence_parameters_reach_the_fence(loop):
    assert loop.params.set("GF_MAX_HOR_DIST", 3.0) is None
    assert loop.vehicle.navigator.geofence.config.max_hor_dist_m == 3.0
    ack, texts = upload(loop, [waypoint(loop, 0, 0.0, 0.0, 2.0), waypoint(loop, 1, 0.0, 3.5, 2.0)])
    assert (ack.type, texts) == (M.MAV_MISSION_INVALID, ["Mission rejected: waypoint 2 outside geofence"])


def test_a_new_flight_keeps_the_stored_fence(loop):
    """A restarted simulator: the MAVLink module hands the stored fence to the new navigator."""
    assert upload(loop, [circle(loop, 0.0, 0.0, 5.0)], FENCE)[0].type == M.MAV_MISSION_ACCEPTED
    commander, _ = build_vehicle(AF, loop.params, estimator="truth", home=loop.core.home)
    assert commander.navigator.geofence.zones == ()
    loop.module.attach(commander, BatteryEstimator())
    assert [z.radius_m for z in commander.navigator.geofence.zones] == [5.0]
