"""The commander's failsafes flown through the MAVLink module in process (LinkLoop, sim time), as
PX4's failsafe CI and ArduPilot's GCSFailsafe test them: the data link lost (no GCS HEARTBEAT
for COM_DL_LOSS_T) with each NAV_DLL_ACT, COM_FAIL_ACT_T's Hold first, the link regained; what
the ground station sees (STATUSTEXT, HEARTBEAT mode and system_status, SYS_STATUS)."""
import math

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mavlink

from autopilot.commander.modes import Mode
from coax_model.dynamics import hover_input
from coax_model.frames import enu_to_ned, ned_to_geodetic
from tests.autopilot.mavlink.linkloop import AF, LinkLoop
from tests.autopilot.mavlink.test_link import long, upload, waypoint

M = mavlink
NAN = math.nan
LOSS_S = 2  # COM_DL_LOSS_T in these tests (PX4: 10 s)
FAST = dict(MPC_XY_CRUISE=1.0, MPC_Z_VEL_MAX_UP=1.0, MPC_LAND_SPEED=0.8, RTL_RETURN_ALT=2.0,
            COM_DL_LOSS_T=LOSS_S, COM_FAIL_ACT_T=0.0)
LOST = "GCS connection lost"


def texts(loop, since):
    return [(m.severity, m.text) for m in loop.take("STATUSTEXT", since - 1e-9)]


def command(loop, cmd, *p):
    loop.send(long(loop, cmd, *p))
    return [m for m in loop.take("COMMAND_ACK", loop.t - 1e-9) if m.command == cmd][-1].result


def reposition(loop, north, east, rel_alt):
    lat, lon, _ = ned_to_geodetic(np.array([north, east, 0.0]), loop.core.home)
    loop.send(loop.gcs.command_int_encode(1, 1, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, M.MAV_CMD_DO_REPOSITION, 0, 0,
                                          -1, 1, 0, NAN, round(lat * 1e7), round(lon * 1e7), rel_alt))


def flying(away=(0.0, 3.0), heartbeat_hz=1.0, **params) -> LinkLoop:
    """A true-state vehicle, GCS heartbeats at heartbeat_hz, taken off to 2 m and, with ``away``
    (north, east m from home), flown there in Hold."""
    loop = LinkLoop(heartbeat_hz=heartbeat_hz)
    for name, value in {**FAST, **params}.items():
        assert loop.params.set(name, value) is None
    loop.run(1.0)
    assert command(loop, M.MAV_CMD_NAV_TAKEOFF) == M.MAV_RESULT_ACCEPTED
    assert command(loop, M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == M.MAV_RESULT_ACCEPTED
    assert loop.run(15.0, until=lambda lp: lp.vehicle.mode is Mode.HOLD)
    if away is not None:
        reposition(loop, *away, 2.0)
        target = np.array([*away, -(AF.rest_height + 2.0)])
        assert loop.run(15.0, until=lambda lp: np.linalg.norm(enu_to_ned(lp.pos()) - target) < 0.05)
    return loop


def heartbeat(loop):
    return loop.take("HEARTBEAT")[-1]


def lose_link(loop) -> float:
    """The GCS stops its heartbeats; the sim time of the last one sent."""
    loop.heartbeat_hz = 0.0
    return loop.last_heartbeat


def test_data_link_lost_returns_and_lands_at_home_disarmed():
    """PX4's CI: data link lost -> RTL, landed within 2 m of home, disarmed; ArduPilot's
    GCSFailsafe: the mode changes within COM_DL_LOSS_T + 3 s of the last heartbeat."""
    loop = flying(NAV_DLL_ACT=2)
    t_last = lose_link(loop)
    assert loop.run(LOSS_S + 3.0, until=lambda lp: lp.vehicle.mode is Mode.RETURN)
    assert LOSS_S < loop.t - t_last <= LOSS_S + 0.01  # COM_DL_LOSS_T after the last heartbeat, not before
    loop.step()
    assert texts(loop, t_last) == [(M.MAV_SEVERITY_CRITICAL, f"Failsafe: {LOST}: returning")]
    hb = heartbeat(loop)
    assert hb.custom_mode == Mode.RETURN.custom_mode and hb.system_status == M.MAV_STATE_CRITICAL
    assert loop.run(30.0, until=lambda lp: not lp.vehicle.armed)
    assert np.linalg.norm(loop.pos()[:2]) < 2.0 and abs(loop.pos()[2] - AF.rest_height) < 0.05
    assert np.linalg.norm(loop.pos()[:2]) < 0.05  # true state: where home is
    loop.run(1.1)
    assert heartbeat(loop).system_status == M.MAV_STATE_STANDBY


def test_hold_first_for_com_fail_act_t_then_return_and_the_link_regained_keeps_the_mode():
    loop = flying(NAV_DLL_ACT=2, COM_FAIL_ACT_T=1.5)
    t_last = lose_link(loop)
    assert loop.run(LOSS_S + 3.0, until=lambda lp: lp.vehicle.system_status == M.MAV_STATE_CRITICAL)
    t_hold = loop.t
    assert LOSS_S < t_hold - t_last <= LOSS_S + 0.01 and loop.vehicle.mode is Mode.HOLD
    assert loop.run(3.0, until=lambda lp: lp.vehicle.mode is Mode.RETURN)
    assert loop.t - t_hold == pytest.approx(1.5, abs=0.01)  # COM_FAIL_ACT_T of Hold
    loop.step()
    assert texts(loop, t_last) == [(M.MAV_SEVERITY_CRITICAL, f"Failsafe: {LOST}: returning in 1.5 s"),
                                   (M.MAV_SEVERITY_CRITICAL, f"Failsafe: {LOST}: returning")]
    t_back = loop.t
    loop.heartbeat_hz = 1.0
    loop.run(1.0)
    assert texts(loop, t_back) == [(M.MAV_SEVERITY_INFO, "GCS connection regained")]
    assert loop.vehicle.mode is Mode.RETURN  # PX4: the failsafe mode stays until the user changes it
    assert loop.run(30.0, until=lambda lp: not lp.vehicle.armed)
    assert np.linalg.norm(loop.pos()[:2]) < 0.05


def test_the_user_takes_over_during_the_hold_and_the_failsafe_does_not_come_back():
    loop = flying(NAV_DLL_ACT=3, COM_FAIL_ACT_T=3.0)
    lose_link(loop)
    assert loop.run(LOSS_S + 3.0, until=lambda lp: lp.vehicle.system_status == M.MAV_STATE_CRITICAL)
    assert command(loop, M.MAV_CMD_DO_SET_MODE, 1, 3, 0) == M.MAV_RESULT_ACCEPTED  # Position: the user takes over
    loop.run(5.0)
    assert loop.vehicle.mode is Mode.POSITION and loop.vehicle.armed  # the Land was dropped; still lost, not again
    assert loop.vehicle.system_status == M.MAV_STATE_ACTIVE


@pytest.mark.parametrize("action, mode", [(1, Mode.HOLD), (2, Mode.RETURN), (3, Mode.LAND)])
def test_each_mode_action_of_nav_dll_act(action, mode):
    loop = flying(away=None, NAV_DLL_ACT=action)
    assert command(loop, M.MAV_CMD_DO_SET_MODE, 1, 3, 0) == M.MAV_RESULT_ACCEPTED  # Position
    loop.run(0.5)
    t_last = lose_link(loop)
    assert loop.run(LOSS_S + 3.0, until=lambda lp: lp.vehicle.mode is mode)
    assert LOSS_S < loop.t - t_last <= LOSS_S + 0.01
    loop.step()
    verb = {1: "holding", 2: "returning", 3: "landing"}[action]
    assert texts(loop, t_last) == [(M.MAV_SEVERITY_CRITICAL, f"Failsafe: {LOST}: {verb}")]
    assert heartbeat(loop).custom_mode == mode.custom_mode


def test_nav_dll_act_0_only_warns():
    loop = flying(away=None, NAV_DLL_ACT=0)
    t_last = lose_link(loop)
    loop.run(LOSS_S + 3.0)
    assert loop.vehicle.mode is Mode.HOLD and loop.vehicle.armed
    assert texts(loop, t_last) == [(M.MAV_SEVERITY_WARNING, "GCS connection lost")]
    assert heartbeat(loop).system_status == M.MAV_STATE_ACTIVE


def test_terminate_stops_the_motors_the_vehicle_falls_and_cannot_arm_again():
    loop = flying(away=None, NAV_DLL_ACT=5, COM_FAIL_ACT_T=5.0)  # no Hold first for a termination
    t_last = lose_link(loop)
    assert loop.run(LOSS_S + 3.0, until=lambda lp: not lp.vehicle.armed)
    assert LOSS_S < loop.t - t_last <= LOSS_S + 0.01
    loop.run(2.0)
    assert abs(loop.pos()[2] - AF.rest_height) < 0.05  # it fell from 2 m
    assert np.all(loop.core.plant.qd[:3] == pytest.approx(0.0, abs=0.05))
    assert (M.MAV_SEVERITY_CRITICAL, f"Failsafe: {LOST}: flight terminated") in texts(loop, t_last)
    assert heartbeat(loop).system_status == M.MAV_STATE_FLIGHT_TERMINATION
    loop.heartbeat_hz = 1.0
    loop.run(1.0)
    assert command(loop, M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == M.MAV_RESULT_DENIED
    assert texts(loop, loop.t)[-1] == (M.MAV_SEVERITY_WARNING, "Arming denied: flight terminated")
    assert heartbeat(loop).system_status == M.MAV_STATE_FLIGHT_TERMINATION  # until a new flight


def test_lockdown_disarms_and_the_vehicle_may_be_armed_again():
    loop = flying(away=None, NAV_DLL_ACT=6)
    t_last = lose_link(loop)
    assert loop.run(LOSS_S + 3.0, until=lambda lp: not lp.vehicle.armed)
    assert LOSS_S < loop.t - t_last <= LOSS_S + 0.01
    assert (M.MAV_SEVERITY_CRITICAL, f"Failsafe: {LOST}: lockdown") in texts(loop, t_last)
    loop.run(2.0)
    assert abs(loop.pos()[2] - AF.rest_height) < 0.05
    assert heartbeat(loop).system_status == M.MAV_STATE_STANDBY
    assert command(loop, M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == M.MAV_RESULT_TEMPORARILY_REJECTED  # no link
    loop.heartbeat_hz = 1.0
    loop.run(1.0)
    assert command(loop, M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == M.MAV_RESULT_ACCEPTED  # linked again: it arms


def test_no_loss_before_the_first_gcs_heartbeat():
    """PX4 declares the link lost only after it was connected: a client that never sends a GCS
    HEARTBEAT (a pymavlink script) flies on."""
    loop = flying(away=None, heartbeat_hz=0.0, NAV_DLL_ACT=2)
    t0 = loop.t
    loop.run(3 * LOSS_S)
    assert loop.vehicle.mode is Mode.HOLD and not texts(loop, t0)


def gps_lost_in_a_mission(**params):
    """An EKF vehicle flying a mission east at 5 m; GPS OFF injected (COMMAND_LONG 420) 3 s into
    the leg. Returns the loop, the injection's sim time and the true position then."""
    loop = LinkLoop(estimator="ekf", seed=3, heartbeat_hz=1.0)
    for name, value in {"SYS_FAILURE_EN": 1, "MPC_Z_VEL_MAX_UP": 1.0, "MIS_TAKEOFF_ALT": 5.0, **params}.items():
        assert loop.params.set(name, value) is None
    loop.run(3.0)
    items = [waypoint(loop, 0, 0, 0, 5.0), waypoint(loop, 1, 0, 20, 5.0)]
    assert upload(loop, items).type == M.MAV_MISSION_ACCEPTED
    assert command(loop, M.MAV_CMD_MISSION_START, 0, 1) == M.MAV_RESULT_ACCEPTED
    assert loop.run(30.0, until=lambda lp: lp.vehicle.navigator.mission_seq == 1)
    loop.run(3.0)
    assert loop.vehicle.mode is Mode.MISSION and abs(loop.pos()[2] - AF.rest_height - 5.0) < 0.5
    t_inject, p_inject = loop.t, loop.pos()
    assert command(loop, M.MAV_CMD_INJECT_FAILURE, M.FAILURE_UNIT_SENSOR_GPS, M.FAILURE_TYPE_OFF, 0) == \
        M.MAV_RESULT_ACCEPTED
    return loop, t_inject, p_inject


@pytest.mark.slow
def test_gps_lost_in_a_mission_descends_lands_and_disarms_within_60_s():
    """PX4's CI case: GPS lost during a mission -> landed and disarmed (within 60 s sim of the
    injection, from 5 m). The EKF dead-reckons for EKF2_NOAID_TOUT (5 s), then the commander
    descends without a position (Descend, reported as AUTO.LAND)."""
    loop, t_inject, p_inject = gps_lost_in_a_mission()
    t_last_fix = t_inject - loop.vehicle.stack.estimator.ekf.since_fused("gps")
    assert loop.run(10.0, until=lambda lp: lp.vehicle.mode is Mode.LAND)
    t_descend, p_descend, v_descend = loop.t, loop.pos(), np.linalg.norm(loop.core.plant.qd[:2])
    assert 5.0 < t_descend - t_last_fix <= 5.0 + 0.01  # EKF2_NOAID_TOUT after the last fused fix
    assert loop.vehicle.descending and loop.vehicle.stack.horizontal_blind
    assert texts(loop, t_inject)[-1] == (M.MAV_SEVERITY_CRITICAL, "Failsafe: no valid global position: landing")
    loop.step()
    assert heartbeat(loop).custom_mode == Mode.LAND.custom_mode  # Descend is reported as AUTO.LAND
    assert loop.run(60.0 - (loop.t - t_inject), until=lambda lp: lp.vehicle.stack.arming.touched_down)
    t_down = loop.t
    drift = np.linalg.norm(loop.pos()[:2] - p_descend[:2])
    assert loop.run(60.0 - (loop.t - t_inject), until=lambda lp: not lp.vehicle.armed)
    assert abs(loop.pos()[2] - AF.rest_height) < 0.05
    print(f"GPS lost in a mission: Descend after {t_descend - t_inject:.2f} s at {v_descend:.2f} m/s, touchdown "
          f"{t_down - t_inject:.1f} s and disarmed {loop.t - t_inject:.1f} s after the injection; {drift:.2f} m "
          f"from where the descent began, {np.linalg.norm(loop.pos()[:2] - p_inject[:2]):.2f} m from the injection")
    # level, without horizontal control, the rotors' H-force (k_d per rotor, linear in the speed)
    # brakes the speed it had with a time constant of about m / (2 k_d w0) = 2.2 s: it coasts
    # about v tau (1.5 m measured; 7.6 m on the drag-free plant, v times the descent's time)
    tau = AF.total_mass / (2.0 * AF.aero.rotor_drag * float(hover_input(AF)[2]))
    coast = t_down - t_descend
    assert 0.8 * v_descend * tau * (1.0 - math.exp(-coast / tau)) < drift < 0.5 * v_descend * coast


# --- battery: BAT_CAPACITY = 100 mAh drains the estimate in about 32 s of hover (11.4 A) ---------
SMALL_PACK = dict(BAT_CAPACITY=100.0, BAT_LOW_THR=0.5, BAT_CRIT_THR=0.1, BAT_EMERGEN_THR=0.03)


def battery_levels(loop, since):
    """The battery STATUSTEXTs since then, as (severity, text)."""
    return [(s, x) for s, x in texts(loop, since) if "attery" in x]


def test_low_battery_lands_at_critical_with_com_low_bat_act_2():
    loop = flying(COM_LOW_BAT_ACT=2, **SMALL_PACK)
    t0 = loop.t
    assert loop.run(40.0, until=lambda lp: lp.vehicle.mode is Mode.LAND)
    remaining = loop.vehicle.battery.estimate.remaining
    assert 0.09 < remaining < 0.1  # at BAT_CRIT_THR
    loop.step()
    said = battery_levels(loop, t0)
    assert said[0] == (M.MAV_SEVERITY_WARNING, "Battery low (50 %)")
    assert said[1] == (M.MAV_SEVERITY_CRITICAL, "Failsafe: battery critical (10 %): landing")
    p = loop.pos()
    loop.run(1.0)  # SYS_STATUS at 1 Hz
    assert not loop.take("SYS_STATUS")[-1].onboard_control_sensors_health & M.MAV_SYS_STATUS_SENSOR_BATTERY
    assert loop.run(15.0, until=lambda lp: not lp.vehicle.armed)
    assert np.linalg.norm(loop.pos()[:2] - p[:2]) < 0.05  # where it was


def test_low_battery_returns_at_critical_and_lands_at_emergency_with_com_low_bat_act_3():
    loop = flying(COM_LOW_BAT_ACT=3, **SMALL_PACK)
    t0 = loop.t
    assert loop.run(40.0, until=lambda lp: lp.vehicle.mode is Mode.RETURN)
    assert 0.09 < loop.vehicle.battery.estimate.remaining < 0.1  # at BAT_CRIT_THR
    assert loop.run(10.0, until=lambda lp: lp.vehicle.mode is Mode.LAND)
    assert 0.02 < loop.vehicle.battery.estimate.remaining < 0.03  # at BAT_EMERGEN_THR
    loop.step()
    assert battery_levels(loop, t0)[1:] == [(M.MAV_SEVERITY_CRITICAL, "Failsafe: battery critical (10 %): returning"),
                                            (M.MAV_SEVERITY_EMERGENCY, "Failsafe: battery emergency (3 %): landing")]
    assert loop.run(15.0, until=lambda lp: not lp.vehicle.armed)
    assert abs(loop.pos()[2] - AF.rest_height) < 0.05


def test_com_low_bat_act_0_only_warns_at_each_level():
    loop = flying(away=None, COM_LOW_BAT_ACT=0, **SMALL_PACK)
    t0 = loop.t
    assert loop.run(40.0, until=lambda lp: lp.vehicle.battery.estimate.remaining < 0.02)
    assert loop.vehicle.mode is Mode.HOLD and loop.vehicle.armed
    assert [x for _, x in battery_levels(loop, t0)] == ["Battery low (50 %)", "Battery critical (10 %)",
                                                        "Battery emergency (3 %)"]


def test_no_battery_telemetry_is_a_warning_without_action():
    loop = flying(away=None, SYS_FAILURE_EN=1)
    t0 = loop.t
    assert command(loop, M.MAV_CMD_INJECT_FAILURE, M.FAILURE_UNIT_SYSTEM_BATTERY, M.FAILURE_TYPE_OFF, 0) == \
        M.MAV_RESULT_ACCEPTED
    loop.run(3.0)
    assert (M.MAV_SEVERITY_WARNING, "No battery telemetry") in texts(loop, t0)
    assert loop.vehicle.mode is Mode.HOLD and loop.vehicle.failsafe_flags.battery_unhealthy
    assert not loop.take("SYS_STATUS")[-1].onboard_control_sensors_health & M.MAV_SYS_STATUS_SENSOR_BATTERY


def test_a_battery_level_armed_with_only_warns():
    """PX4: a failsafe acts only for a battery level worse than the one at arming. The battery
    gauge reads critical on the ground (SYSTEM_BATTERY WRONG: 6 %)."""
    loop = LinkLoop(heartbeat_hz=1.0)
    for name, value in (("COM_LOW_BAT_ACT", 2), ("SYS_FAILURE_EN", 1)):
        assert loop.params.set(name, value) is None
    loop.run(1.0)
    assert command(loop, M.MAV_CMD_INJECT_FAILURE, M.FAILURE_UNIT_SYSTEM_BATTERY, M.FAILURE_TYPE_WRONG) \
        == M.MAV_RESULT_ACCEPTED
    loop.run(1.0)
    assert loop.vehicle.battery.estimate.remaining == pytest.approx(0.06)
    t0 = loop.t
    assert command(loop, M.MAV_CMD_NAV_TAKEOFF) == M.MAV_RESULT_ACCEPTED
    assert command(loop, M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == M.MAV_RESULT_ACCEPTED
    assert loop.run(15.0, until=lambda lp: lp.vehicle.mode is Mode.HOLD)
    assert (M.MAV_SEVERITY_CRITICAL, "Battery critical (6 %)") in texts(loop, t0)
    loop.run(1.0)
    assert loop.vehicle.mode is Mode.HOLD and loop.vehicle.armed


def test_a_geofence_breach_returns_home():
    """PX4's CI case: geofence breach -> RTL (GF_ACTION 3): the fence shrinks under the vehicle
    3 m from home (GF_MAX_HOR_DIST 2 m)."""
    loop = flying(GF_ACTION=3)
    t0 = loop.t
    assert loop.params.set("GF_MAX_HOR_DIST", 2.0) is None
    loop.step()
    assert loop.vehicle.mode is Mode.RETURN and loop.vehicle.failsafe_flags.geofence_breached
    loop.step()
    said = texts(loop, t0)
    assert said[0][0] == M.MAV_SEVERITY_CRITICAL and said[0][1].startswith("Failsafe: geofence")
    assert said[-1][1].endswith("returning")
    loop.run(1.0)
    assert not loop.take("SYS_STATUS")[-1].onboard_control_sensors_health & M.MAV_SYS_STATUS_GEOFENCE
    assert loop.run(30.0, until=lambda lp: not lp.vehicle.armed)
    assert np.linalg.norm(loop.pos()[:2]) < 0.05


# --- actuators: the failure detector's findings (autopilot/commander/actuator_check.py) acted on --
def inject(loop, unit, type_, instance):
    assert command(loop, M.MAV_CMD_INJECT_FAILURE, unit, type_, instance) == M.MAV_RESULT_ACCEPTED
    return loop.t


def test_a_motor_off_terminates_the_flight():
    """One rotor cannot fly this vehicle: the detected motor failure terminates (motors off)."""
    loop = flying(away=None, SYS_FAILURE_EN=1)
    t0 = inject(loop, M.FAILURE_UNIT_SYSTEM_MOTOR, M.FAILURE_TYPE_OFF, 1)
    assert loop.run(0.5, until=lambda lp: not lp.vehicle.armed)  # detected and acted on within 0.5 s
    assert loop.vehicle.terminated and loop.vehicle.failsafe_flags.fd_motor_failure
    loop.run(1.1)
    assert (M.MAV_SEVERITY_CRITICAL, "Failsafe: motor 1 (upper) failure") in texts(loop, t0)
    assert (M.MAV_SEVERITY_CRITICAL, "Failsafe: flight terminated") in texts(loop, t0)
    assert heartbeat(loop).system_status == M.MAV_STATE_FLIGHT_TERMINATION
    assert not loop.take("SYS_STATUS")[-1].onboard_control_sensors_health & M.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS


def test_a_motor_off_with_the_flight_termination_breaker_engaged_lands():
    loop = flying(away=None, SYS_FAILURE_EN=1, CBRK_FLIGHTTERM=121212)
    t0 = inject(loop, M.FAILURE_UNIT_SYSTEM_MOTOR, M.FAILURE_TYPE_OFF, 2)
    assert loop.run(0.5, until=lambda lp: lp.vehicle.mode is Mode.LAND)
    loop.step()
    assert texts(loop, t0)[-1] == (M.MAV_SEVERITY_CRITICAL, "Failsafe: motor 2 (lower) failure: landing")
    assert heartbeat(loop).system_status == M.MAV_STATE_EMERGENCY and loop.vehicle.armed


def test_a_stuck_servo_lands():
    """Stuck in a still hover, the hinge is where the controller wants it; the failure shows once
    it asks for more (here a reposition east, the pitch hinge's direction)."""
    loop = flying(away=None, SYS_FAILURE_EN=1)
    t0 = inject(loop, M.FAILURE_UNIT_SYSTEM_SERVO, M.FAILURE_TYPE_STUCK, 1)
    reposition(loop, 0.0, 2.0, 2.0)  # east: the pitch hinge's direction
    assert loop.run(5.0, until=lambda lp: lp.vehicle.mode is Mode.LAND)
    print(f"servo 1 stuck: Land {loop.t - t0:.2f} s after the injection")
    loop.step()
    assert texts(loop, t0)[-1] == (M.MAV_SEVERITY_CRITICAL, "Failsafe: servo 1 (pitch) stuck: landing")
    assert heartbeat(loop).system_status == M.MAV_STATE_EMERGENCY
    p = loop.pos()
    assert loop.run(15.0, until=lambda lp: not lp.vehicle.armed)
    print(f"servo 1 stuck: landed {np.linalg.norm(loop.pos()[:2] - p[:2]):.2f} m from where the landing began, "
          f"tilt {np.degrees(np.abs(loop.core.plant.q[3:5])).max():.1f} deg")


def test_a_stuck_servo_terminates_with_fd_act_srv_act():
    """FD_ACT_SRV_ACT = 1: the detected servo failure cuts the motors instead of landing."""
    loop = flying(away=None, SYS_FAILURE_EN=1, FD_ACT_SRV_ACT=1)
    t0 = inject(loop, M.FAILURE_UNIT_SYSTEM_SERVO, M.FAILURE_TYPE_STUCK, 1)
    reposition(loop, 0.0, 2.0, 2.0)
    assert loop.run(5.0, until=lambda lp: not lp.vehicle.armed)
    assert loop.vehicle.terminated and loop.vehicle.failsafe_flags.fd_servo_failure
    loop.step()
    assert (M.MAV_SEVERITY_CRITICAL, "Failsafe: servo 1 (pitch) stuck: flight terminated") in texts(loop, t0)
