"""Sensor failures injected from the ground station (MAV_CMD_INJECT_FAILURE, SYS_FAILURE_EN 1)
into an EKF vehicle hovering at 2 m (LinkLoop, sim time): what the autopilot detects, when, and
what it does (docs/failures.md, "Sensors"). A baro, mag or GPS failure drops that sensor, no EKF
fault: the vehicle keeps flying (without GPS: until the commander's position check gives up on
the dead-reckoned position); a lost or inconsistent gyro or accel is an EKF fault: Land. What
the ground station sees: SYS_STATUS health and enabled bits, ESTIMATOR_STATUS flags."""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mavlink

from autopilot.commander.modes import Mode
from coax_link import failures as F
from tests.autopilot.mavlink.linkloop import AF, LinkLoop
from tests.autopilot.mavlink.test_link import long

M = mavlink
SEED = 4
HEIGHT = 2.0  # MIS_TAKEOFF_ALT, m above home
BITS = {"gyro": M.MAV_SYS_STATUS_SENSOR_3D_GYRO, "accel": M.MAV_SYS_STATUS_SENSOR_3D_ACCEL,
        "mag": M.MAV_SYS_STATUS_SENSOR_3D_MAG, "baro": M.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE,
        "gps": M.MAV_SYS_STATUS_SENSOR_GPS}
VERTICAL = M.ESTIMATOR_VELOCITY_VERT | M.ESTIMATOR_POS_VERT_ABS


@dataclass
class Flight:
    """What happened after the injection (times from it, s)."""
    loop: LinkLoop
    t0: float  # sim time of the injection, s
    detected: dict[str, float] = field(default_factory=dict)  # "baro" (sensor_failures) or "fault: ..."
    modes: list[tuple[float, Mode]] = field(default_factory=list)  # mode changes
    disarmed: float | None = None
    height_err: float = 0.0  # max |true height - HEIGHT| while armed, m
    drift: float = 0.0  # max horizontal distance from where it hovered, m
    tilt: float = 0.0  # max true tilt, deg

    def now(self, msg_id: int):
        """The message ``msg_id`` as the vehicle sends it now (MAV_CMD_REQUEST_MESSAGE)."""
        t = self.loop.t
        self.loop.send(long(self.loop, M.MAV_CMD_REQUEST_MESSAGE, msg_id))
        return [m for m in self.loop.received if m[0] >= t and m[2].get_msgId() == msg_id][-1][2]

    def sys_status(self):
        return self.now(M.MAVLINK_MSG_ID_SYS_STATUS)

    def estimator_flags(self) -> int:
        return self.now(M.MAVLINK_MSG_ID_ESTIMATOR_STATUS).flags

    def texts(self) -> list[str]:
        return [m.text for m in self.loop.take("STATUSTEXT", self.t0 - 1e-9)]


def hovering() -> LinkLoop:
    loop = LinkLoop(estimator="ekf", seed=SEED, heartbeat_hz=1.0)
    assert loop.params.set("SYS_FAILURE_EN", 1) is None
    loop.run(3.0)
    loop.send(long(loop, M.MAV_CMD_NAV_TAKEOFF))
    loop.send(long(loop, M.MAV_CMD_COMPONENT_ARM_DISARM, 1))
    assert loop.run(15.0, until=lambda lp: lp.vehicle.mode is Mode.HOLD)
    loop.run(1.0)
    return loop


def fly(unit: str, type_: str, seconds: float) -> Flight:
    """Hover, inject ``unit`` ``type_`` (coax_link.failures' short names), fly ``seconds``."""
    loop = hovering()
    est = loop.vehicle.stack.estimator
    xy = loop.pos()[:2]
    f = Flight(loop, loop.t)
    loop.send(long(loop, M.MAV_CMD_INJECT_FAILURE, F.UNITS[unit], F.TYPES[type_], 0))
    assert [m.result for m in loop.take("COMMAND_ACK", f.t0 - 1e-9)] == [M.MAV_RESULT_ACCEPTED]
    mode = loop.vehicle.mode
    for _ in range(round(seconds / loop.core.period)):
        loop.step()
        t = round(loop.t - f.t0, 3)
        for name in est.sensor_failures:
            f.detected.setdefault(name, t)
        if est.fault is not None:
            f.detected.setdefault(f"fault: {est.fault}", t)
        if loop.vehicle.mode is not mode:
            mode = loop.vehicle.mode
            f.modes.append((t, mode))
        q = loop.core.plant.q
        if loop.vehicle.armed:
            f.height_err = max(f.height_err, abs(q[2] - AF.rest_height - HEIGHT))
        elif f.disarmed is None:
            f.disarmed = t
        f.drift = max(f.drift, float(np.linalg.norm(q[:2] - xy)))
        f.tilt = max(f.tilt, math.degrees(math.acos(min(1.0, math.cos(q[3]) * math.cos(q[4])))))
    return f


def assert_dropped(f: Flight, sensor: str, within_s: float) -> None:
    """The EKF dropped ``sensor`` within ``within_s``, no EKF fault; SYS_STATUS: present, not
    enabled, not healthy."""
    assert f.detected.get(sensor, math.inf) <= within_s, f.detected
    assert not any(k.startswith("fault") for k in f.detected), f.detected
    s = f.sys_status()
    bit = BITS[sensor]
    assert s.onboard_control_sensors_present & bit
    assert not s.onboard_control_sensors_enabled & bit and not s.onboard_control_sensors_health & bit
    others = sum(BITS.values()) & ~bit
    assert s.onboard_control_sensors_health & others == others


def assert_keeps_hovering(f: Flight) -> None:
    assert f.modes == [] and f.loop.vehicle.armed
    assert f.height_err < 0.5 and f.drift < 1.0 and f.tilt < 15.0


def assert_lands_on_the_fault(f: Flight, fault: str, within_s: float) -> None:
    """The EKF fault within ``within_s`` and at once the commander's Land, told (unless another
    failsafe landed the vehicle before: a wobbling vehicle can also fail the servo checks)."""
    t = f.detected.get(f"fault: {fault}", math.inf)
    assert t <= within_s, f.detected
    assert f.modes and f.modes[0][0] <= t and f.modes[0][1] is Mode.LAND, f.modes
    if f.modes[0][0] == t:
        assert f"Failsafe: EKF {fault}: landing" in f.texts()


# ------------------------------------------------------------------------- the brief's cases

def test_a_wrong_baro_is_dropped_the_height_holds_and_the_gcs_is_told():
    """50 m high (BARO_WRONG_OFFSET_PA): rejected, FAILED after innovation_fail_s; the height from
    GPS (ESTIMATOR_STATUS keeps its vertical flags), the vehicle holds 2 m within 0.5 m."""
    f = fly("baro", "wrong", 6.0)
    assert_dropped(f, "baro", 2.0 + 0.2)
    assert_keeps_hovering(f)
    assert f.loop.vehicle.stack.estimator.ekf.height_source == "gps"
    flags = f.estimator_flags()
    assert flags & VERTICAL == VERTICAL and flags & M.ESTIMATOR_ATTITUDE


def test_the_mag_off_keeps_flying():
    f = fly("mag", "off", 5.0)
    assert_dropped(f, "mag", 0.5 + 0.01)  # mag_timeout_s
    assert_keeps_hovering(f)


def test_the_gyro_off_lands_on_the_ekf_fault():
    """The gyro held for imu_timeout_s: "gyro lost", Land at once; SYS_STATUS gyro unhealthy. (It
    flies on the held rate and crashes: docs/failures.md.)"""
    f = fly("gyro", "off", 0.5)
    assert_lands_on_the_fault(f, "gyro lost", 0.1 + 0.01)
    s = f.sys_status()
    assert not s.onboard_control_sensors_health & BITS["gyro"] and not s.onboard_control_sensors_enabled & BITS["gyro"]
    assert f.estimator_flags() & M.ESTIMATOR_ATTITUDE == 0  # a faulted filter has no solution


def test_a_wrong_gps_is_dropped_glitch_reported_and_not_followed():
    """100 m north: FAILED after innovation_fail_s, ESTIMATOR_GPS_GLITCH; the vehicle dead-reckons
    where it was (not 100 m north) until the commander's position check gives up (EKF2_NOAID_TOUT)."""
    f = fly("gps", "wrong", 5.5)
    assert_dropped(f, "gps", 2.0 + 0.15)
    assert f.estimator_flags() & M.ESTIMATOR_GPS_GLITCH
    assert f.drift < 1.0
    assert not f.loop.vehicle.position_valid  # 5 s after the last fused fix
    assert f.modes and f.modes[0][1] is Mode.LAND and f.modes[0][0] > 4.5  # the commander's, not the EKF's


# --------------------------------------------------------------------- every unit and type

@pytest.mark.slow
@pytest.mark.parametrize("unit, type_, within_s", [
    ("mag", "stuck", 0.4), ("mag", "garbage", 2.2), ("mag", "wrong", 2.2),
    ("baro", "off", 0.6), ("baro", "stuck", 2.1), ("baro", "garbage", 2.2),
])
def test_a_failed_mag_or_baro_is_dropped_and_the_vehicle_keeps_flying(unit, type_, within_s):
    f = fly(unit, type_, 8.0)
    assert_dropped(f, unit, within_s)
    assert_keeps_hovering(f)


@pytest.mark.slow
@pytest.mark.parametrize("unit, type_", [(u, t) for t in ("slow", "intermittent")
                                         for u in ("gyro", "accel", "mag", "baro", "gps")
                                         if (u, t) != ("gyro", "slow")])  # test_an_inconsistent_imu_lands
def test_a_slow_or_intermittent_sensor_is_flown_on(unit, type_):
    """Rate / 4 or half the samples dropped: held or fused as they come; no failure (except the
    gyro at a quarter rate, which the vehicle cannot fly on: below)."""
    f = fly(unit, type_, 8.0)
    assert f.detected == {}
    assert_keeps_hovering(f)


@pytest.mark.slow
@pytest.mark.parametrize("unit", ["baro", "gps"])
def test_a_delayed_baro_or_gps_is_flown_on(unit):
    f = fly(unit, "delayed", 8.0)
    assert f.detected == {}
    assert_keeps_hovering(f)


@pytest.mark.slow
def test_a_delayed_mag_is_flown_on():
    """0.3 s late headings: with the paper's weights the heading jittered enough for them to fail
    their gate now and then (dropped after 6.7 s); the controller designed for the estimate holds
    the heading steadier, the late headings pass and are fused. Either way no EKF fault."""
    f = fly("mag", "delayed", 9.0)
    assert not any(k.startswith("fault") for k in f.detected), f.detected
    assert_keeps_hovering(f)


@pytest.mark.slow
@pytest.mark.parametrize("type_, within_s, drift_m", [("off", 1.0, 2.5), ("stuck", 1.7, 5.0), ("garbage", 2.1, 2.5)])
def test_a_lost_gps_is_dropped_and_the_commander_lands(type_, within_s, drift_m):
    """No position aiding: dead-reckoned until EKF2_NOAID_TOUT after the last fused fix, then the
    commander's position failsafe; landed and disarmed. A STUCK GPS is fused for 1.6 s before it
    is found stale, which spoils the dead reckoning: seed 4 lands 3.3 m away (1.4 m with the
    paper's weights); seeds 1, 2, 3, 5 land 4.4-10.6 m away (4.4-16.8 m with the paper's)."""
    f = fly("gps", type_, 16.0)
    assert_dropped(f, "gps", within_s)
    assert f.modes[0][1] is Mode.LAND and f.modes[0][0] > 4.5
    assert f.disarmed is not None and f.drift < drift_m and f.tilt < 15.0


@pytest.mark.slow
@pytest.mark.parametrize("type_", ["off", "delayed"])
def test_a_lost_accel_lands_without_it(type_):
    """No accel value for imu_timeout_s: "accel lost", Land; predicted as an unaccelerated vehicle
    with baro and GPS carrying the estimate, the vehicle lands and disarms."""
    f = fly("accel", type_, 14.0)
    assert_lands_on_the_fault(f, "accel lost", 0.1 + 0.01)
    assert f.disarmed is not None and f.tilt < 15.0 and f.drift < 5.0
    if type_ == "off":  # still lost
        assert f.loop.vehicle.stack.estimator.ekf.bad_accel and f.estimator_flags() & M.ESTIMATOR_ACCEL_ERROR


@pytest.mark.slow
@pytest.mark.parametrize("unit, type_, within_s, disarmed_by", [
    ("accel", "stuck", 10.0, 20.0), ("accel", "wrong", 2.0, 14.0), ("accel", "garbage", 1.5, None),
    ("gyro", "stuck", 2.0, None), ("gyro", "garbage", 1.5, None), ("gyro", "wrong", 2.0, None),
    ("gyro", "slow", 2.0, None),
])
def test_an_inconsistent_imu_lands(unit, type_, within_s, disarmed_by):
    """A gyro or accel with values but wrong: no test of its own (it is the prediction), but baro,
    GPS and mag failing together blame it: "IMU inconsistent", Land. With a bad accel the filter
    resets to its sensors and lands on them, disarmed by ``disarmed_by``; with a bad gyro (or a
    garbage accel) the attitude is lost and the vehicle crashes (docs/failures.md)."""
    f = fly(unit, type_, disarmed_by or 3.0)
    assert_lands_on_the_fault(f, "IMU inconsistent", within_s)
    if disarmed_by:
        assert f.disarmed is not None and f.tilt < 20.0
