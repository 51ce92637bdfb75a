"""The vehicle must not fly what it should not, seen from a GCS (in process, packed bytes, sim
time): without position aiding arming, takeoff and the position modes are refused with the
reason (issue 12, reproduction 3); GPS lost or the estimator unhealthy in flight lands the
vehicle with a critical STATUSTEXT; a mission with a waypoint below home is refused at upload
and the stored mission stays (reproduction 4)."""
import dataclasses

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mavlink

from autopilot.commander.modes import Mode
from autopilot.flight.state_estimate import EkfStateSource, ekf_config
from autopilot.mavlink.link import GCS
from coax_model.dynamics import hover_input
from coax_model.samples import GpsSample
from tests.autopilot.flight.ekf_helpers import shift_gps
from tests.autopilot.mavlink.linkloop import AF, LinkLoop
from tests.autopilot.mavlink.test_link import long, upload, waypoint

M = mavlink
REJECTED = M.MAV_RESULT_TEMPORARILY_REJECTED


def texts(loop, since):
    return [(m.severity, m.text) for m in loop.take("STATUSTEXT", since - 1e-9)]


def command(loop, cmd, *p):
    """A COMMAND_LONG from the GCS; (its ACK's result, the STATUSTEXTs that came with it)."""
    n = len(loop.received)
    loop.send(long(loop, cmd, *p))
    replies = [m for _, link, m in loop.received[n:] if link == GCS]
    [ack] = [m for m in replies if m.get_type() == "COMMAND_ACK" and m.command == cmd]
    return ack.result, [m.text for m in replies if m.get_type() == "STATUSTEXT"]


def sys_status(loop):
    return loop.take("SYS_STATUS")[-1].onboard_control_sensors_health


def hovering(**params) -> LinkLoop:
    """An EKF vehicle hovering at MIS_TAKEOFF_ALT after a takeoff from the GCS."""
    loop = LinkLoop(estimator="ekf", seed=4)
    for name, value in params.items():
        assert loop.params.set(name, value) is None
    loop.run(3.0)
    assert command(loop, M.MAV_CMD_NAV_TAKEOFF) == (M.MAV_RESULT_ACCEPTED, [])
    assert command(loop, M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == (M.MAV_RESULT_ACCEPTED, [])
    assert loop.run(15.0, until=lambda lp: lp.vehicle.mode is Mode.HOLD)
    return loop


def test_without_gps_aiding_arming_takeoff_and_position_modes_are_refused_with_the_reason():
    loop = LinkLoop(estimator="ekf", seed=4)
    assert loop.params.set("COAX_EKF_GPS", 0) is None  # as a PARAM_SET from the GCS
    loop.run(4.0)
    assert loop.vehicle.stack.estimator.ready  # aligned; the GPS left the preflight sensors
    assert command(loop, M.MAV_CMD_NAV_TAKEOFF) == (REJECTED, ["Takeoff denied: no valid global position"])
    assert command(loop, M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == (REJECTED, ["Arming denied: no valid global position"])
    assert command(loop, M.MAV_CMD_DO_SET_MODE, 1, 3, 0) == (REJECTED, ["Position denied: no valid global position"])
    assert command(loop, M.MAV_CMD_NAV_RETURN_TO_LAUNCH) == (REJECTED, ["Return denied: no valid global position"])
    loop.run(1.0)
    health = sys_status(loop)
    assert not health & M.MAV_SYS_STATUS_PREARM_CHECK and not health & M.MAV_SYS_STATUS_SENSOR_GPS
    assert not loop.vehicle.armed and loop.vehicle.mode is Mode.HOLD
    assert loop.params.set("COAX_EKF_GPS", 1) is None  # aided again: after PX4's 1 s probation, it flies
    loop.run(2.0)
    assert sys_status(loop) & M.MAV_SYS_STATUS_PREARM_CHECK
    assert command(loop, M.MAV_CMD_NAV_TAKEOFF) == (M.MAV_RESULT_ACCEPTED, [])
    assert command(loop, M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == (M.MAV_RESULT_ACCEPTED, [])
    assert loop.run(15.0, until=lambda lp: lp.vehicle.mode is Mode.HOLD)


def test_gps_lost_in_flight_lands_after_ekf2_noaid_tout():
    loop = hovering(EKF2_NOAID_TOUT=1_000_000)
    xy = loop.pos()[:2]
    assert loop.params.set("COAX_EKF_GPS", 0) is None
    t_off = loop.t
    assert loop.run(3.0, until=lambda lp: lp.vehicle.mode is Mode.LAND)
    # EKF2_NOAID_TOUT after the last fusion: valid time 0.12 s before the sample, samples at 5 Hz
    assert 1.0 - 0.12 - 0.2 < loop.t - t_off <= 1.0 - 0.12 + 0.01
    assert texts(loop, t_off) == [(M.MAV_SEVERITY_CRITICAL, "Failsafe: no valid global position: landing")]
    assert command(loop, M.MAV_CMD_DO_SET_MODE, 1, 4, 3) == (REJECTED, ["Hold denied: no valid global position"])
    assert command(loop, M.MAV_CMD_DO_REPOSITION, -1, 1) == (REJECTED, ["Reposition denied: no valid global position"])
    assert loop.vehicle.stack.arming.phase.value == "landing"  # the landing goes on
    assert loop.run(20.0, until=lambda lp: not lp.vehicle.armed)
    # Descend: level, ignoring the horizontal estimate; it drifts under 1 m in the 6 s without GPS
    assert abs(loop.pos()[2] - AF.rest_height) < 0.05 and np.linalg.norm(loop.pos()[:2] - xy) < 2.0
    assert (M.MAV_SEVERITY_INFO, "Landed: disarmed") in texts(loop, t_off)


def test_gps_rejected_for_two_seconds_is_dropped_not_followed_and_the_vehicle_descends():
    """A GPS 50 m off: its fixes fail their gate, it is declared FAILED after 2 s (not an EKF
    fault: the filter dead-reckons), the position goes invalid EKF2_NOAID_TOUT after the last
    fused fix, and the vehicle descends where it is, never towards the false fix."""
    loop = hovering()
    xy = loop.pos()[:2]
    stack = loop.vehicle.stack
    handle = stack.handle
    stack.handle = lambda s: handle(shift_gps(s, np.array([50.0, 0.0, 0.0])) if isinstance(s, GpsSample) else s)
    t_jump = loop.t
    assert loop.run(7.0, until=lambda lp: lp.vehicle.mode is Mode.LAND)
    assert stack.estimator_fault is None and "gps" in stack.estimator.sensor_failures
    # EKF2_NOAID_TOUT (5 s) after the last fused fix's valid time (0.12 s before it came; fixes at 5 Hz)
    assert 5.0 - 0.12 - 0.2 - 0.01 <= loop.t - t_jump <= 5.0 - 0.12 + 0.01
    assert texts(loop, t_jump)[-1] == (M.MAV_SEVERITY_CRITICAL, "Failsafe: no valid global position: landing")
    assert loop.run(30.0, until=lambda lp: not lp.vehicle.armed)
    assert abs(loop.pos()[2] - AF.rest_height) < 0.05 and np.linalg.norm(loop.pos()[:2] - xy) < 2.0


def test_an_unhealthy_estimator_fails_the_preflight_check():
    loop = LinkLoop(estimator="ekf", seed=4)
    stack = loop.vehicle.stack
    design = stack.controller.design
    config = dataclasses.replace(ekf_config(AF), vel_var_max=1e-4)  # below the alignment's 0.1 m/s sigma
    stack.estimator = EkfStateSource(AF, design.A, design.B, loop.core.home, config)
    loop.run(3.0)
    assert stack.estimator.ready
    assert command(loop, M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == (
        REJECTED, ["Arming denied: EKF velocity variance too large"])
    assert not sys_status(loop) & M.MAV_SYS_STATUS_PREARM_CHECK and not loop.vehicle.armed


def test_a_non_finite_estimate_in_flight_descends_disarms_and_a_new_filter_aligns():
    """An estimator that returns NaN: the stack stops using it, the guarded descent flies (no
    NaN command), the commander reports Land and the disarm; on the ground the EKF is reset."""
    loop = hovering()
    stack = loop.vehicle.stack
    old = stack.estimator.ekf
    nan = np.full(8, np.nan)
    stack.estimator.state = lambda: (nan, nan)
    t0 = loop.t
    commands = []
    step = loop.vehicle.step
    loop.vehicle.step = lambda t: commands.append(step(t)) or commands[-1]
    assert loop.run(10.0, until=lambda lp: not lp.vehicle.armed)
    assert np.isfinite(commands).all()
    w_hover = hover_input(AF)[2]
    descent = commands[1]
    assert descent[0] == descent[1] == 0.0 and 0.9 * w_hover < descent[2] == descent[3] < w_hover
    assert [text for _, text in texts(loop, t0)] == ["Failsafe: estimate not finite: descending",
                                                      "Failsafe: estimate not finite: disarmed"]
    assert loop.vehicle.mode is Mode.LAND
    assert loop.pos()[2] < AF.rest_height + 0.3  # it came down
    del stack.estimator.state
    loop.step()
    assert stack.estimator.ekf is not old and not stack.estimator.ekf.aligned  # given up: a new filter
    assert loop.run(3.0, until=lambda lp: lp.vehicle.stack.estimator.ready)


@pytest.fixture
def truth_loop():
    lp = LinkLoop()
    lp.run(1.0)
    return lp


@pytest.mark.parametrize("amsl", [False, True])
def test_a_waypoint_below_home_is_refused_at_upload_and_the_mission_stays(truth_loop, amsl):
    """-100 m relative (reproduction 4), or 1 m below home's altitude AMSL."""
    loop = truth_loop
    good = [waypoint(loop, 0, 0, 0, 2.0), waypoint(loop, 1, 2, 0, 2.0)]
    assert upload(loop, good).type == M.MAV_MISSION_ACCEPTED
    bad = [waypoint(loop, 0, 0, 0, 2.0), waypoint(loop, 1, 2, 0, 2.0)]
    if amsl:
        bad[1].frame, bad[1].z = M.MAV_FRAME_GLOBAL_INT, loop.vehicle.navigator.home.alt_m - 1.0
    else:
        bad[1].z = -100.0
    t0 = loop.t
    ack = upload(loop, bad)
    assert (ack.type, ack.mission_type) == (M.MAV_MISSION_INVALID_PARAM7, M.MAV_MISSION_TYPE_MISSION)
    assert "Mission rejected: waypoint 2 below home" in [text for _, text in texts(loop, t0)]
    loop.send(loop.gcs.mission_request_list_encode(1, 1, 0))
    assert loop.take("MISSION_COUNT")[-1].count == 2
    for seq, sent in enumerate(good):
        loop.send(loop.gcs.mission_request_int_encode(1, 1, seq, 0))
        item = loop.take("MISSION_ITEM_INT")[-1]
        assert (item.seq, item.frame, item.x, item.y, item.z) == (seq, sent.frame, sent.x, sent.y, sent.z)
    assert [it.z for it in loop.vehicle.navigator.items] == [2.0, 2.0]
