"""What is left after a servo failure (docs/failures.md#what-authority-is-left), measured on the
whole vehicle in process (LinkLoop: commander, navigator, MAVLink module, EKF): armed, climbed to
2 m, then SYSTEM_SERVO STUCK or OFF injected over MAVLink (COMMAND_LONG 420, SYS_FAILURE_EN = 1)
and NAV_LAND sent at once. With one hinge the pendulum cannot tilt the thrust about that axis:
on the EKF the attitude about it runs away and the vehicle crashes under power, far from where it
was; cutting the motors at detection instead drops it on its feet where it was. On the true
state nothing disturbs the axis and it lands."""
import math

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mavlink

from tests.autopilot.mavlink.linkloop import LinkLoop

M = mavlink
NAN = math.nan
T_FAULT = 10.0  # s: armed at 3 s (the EKF aligned), 2 m reached by about 8.5 s
FORCE_DISARM = 21196  # MAV_CMD_COMPONENT_ARM_DISARM param2: disarm in the air (PX4's magic number)


def command(loop: LinkLoop, cmd: int, *params: float) -> None:
    loop.send(loop.gcs.command_long_encode(1, 1, cmd, 0, *params, *[NAN] * (7 - len(params))))


def tilt_deg(q: np.ndarray) -> float:
    """The body z axis from the vertical (ZYX Euler: cos tilt = cos phi cos theta), deg."""
    return math.degrees(math.acos(min(1.0, math.cos(q[3]) * math.cos(q[4]))))


def servo_failure(instance: int, type_: int, estimator: str, then: int, seed: int = 0, seconds: float = 12.0):
    """Fly to 2 m, inject the servo failure at T_FAULT, send ``then`` (NAV_LAND at once, or a
    forced disarm 0.5 s later); run until a crash, the disarm after landing, or ``seconds``.
    Returns the loop, the largest tilt (deg) and the horizontal distance from the injection (m)."""
    loop = LinkLoop(estimator=estimator, seed=seed)
    loop.params.set("SYS_FAILURE_EN", 1)
    loop.run(3.0)
    command(loop, M.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    command(loop, M.MAV_CMD_NAV_TAKEOFF)
    loop.run(T_FAULT - loop.t)
    start = loop.pos()
    command(loop, M.MAV_CMD_INJECT_FAILURE, M.FAILURE_UNIT_SYSTEM_SERVO, type_, instance)
    if then == M.MAV_CMD_NAV_LAND:
        command(loop, M.MAV_CMD_NAV_LAND)
    else:
        loop.run(0.5)
        command(loop, M.MAV_CMD_COMPONENT_ARM_DISARM, 0, FORCE_DISARM)
    worst = 0.0
    while loop.t < T_FAULT + seconds and loop.core.plant.crash is None:
        loop.step()
        worst = max(worst, tilt_deg(loop.core.plant.q))
        if not loop.vehicle.armed and then == M.MAV_CMD_NAV_LAND:
            break
    return loop, worst, float(np.linalg.norm(loop.pos()[:2] - start[:2]))


FAILURES = pytest.mark.parametrize("instance, type_", [
    (1, M.FAILURE_TYPE_STUCK), (2, M.FAILURE_TYPE_STUCK), (1, M.FAILURE_TYPE_OFF), (2, M.FAILURE_TYPE_OFF)],
    ids=["servo1-stuck", "servo2-stuck", "servo1-off", "servo2-off"])


@pytest.mark.slow
@FAILURES
def test_on_the_ekf_one_hinge_cannot_land_the_vehicle_it_tumbles_and_crashes_under_power(instance, type_):
    loop, worst, drift = servo_failure(instance, type_, "ekf", M.MAV_CMD_NAV_LAND)
    crash = loop.core.plant.crash
    assert [f.instance for f in loop.vehicle.actuator_check.failed] == [instance]  # and the check named it
    assert crash is not None and crash.t - T_FAULT < 10.0
    # past 60 deg and into the ground under power; measured 1.3-1.6 m/s on the aerodynamic plant
    # (the drag slows the tumble; 3.8-18.5 m/s without it)
    assert worst > 60.0 and crash.impact_speed_mps > 1.0
    assert drift > 0.3  # measured 0.4-37 m from where it failed


@pytest.mark.slow
@FAILURES
def test_motors_off_at_detection_drop_it_on_its_feet_where_it_failed(instance, type_):
    loop, worst, drift = servo_failure(instance, type_, "ekf", M.MAV_CMD_COMPONENT_ARM_DISARM)
    crash = loop.core.plant.crash
    free_fall = math.sqrt(2 * 9.81 * (2.0 + 0.1))  # from the 2 m hold, about 6.4 m/s
    assert crash is not None and crash.part == "foot"
    assert crash.impact_speed_mps == pytest.approx(free_fall, rel=0.1)
    assert worst < 30.0 and drift < 0.5


@pytest.mark.slow
@FAILURES
def test_on_the_true_state_nothing_disturbs_the_lost_axis_and_it_lands_upright(instance, type_):
    loop, worst, drift = servo_failure(instance, type_, "truth", M.MAV_CMD_NAV_LAND)
    assert loop.core.plant.crash is None and not loop.vehicle.armed
    assert worst < 1.0 and drift < 0.05
