"""What the EKF does with failed sensors (issue 13, docs/estimator.md#sensor-failures), on the
synthetic flight of ekf_helpers (climb to 2 m from 2 s to 6 s, a circle from 5 s): a gyro or
accel value not delivered (NaN) is held, and that part is lost after imu_timeout_s (a fault;
without the accel the prediction is that of an unaccelerated vehicle); a baro, mag or GPS failing
its gate alone for innovation_fail_s is FAILED, not fused and no fault, and comes back after
sensor_recover_s of passes; without the baro the height comes from GPS; a baro or mag repeating
its value is stale; two sensors failing together blame the IMU."""
from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import replace

import numpy as np
import pytest

from autopilot.flight.estimator import Ekf, SensorHealth
from autopilot.flight.estimator.ekf import STALE_COUNT
from autopilot.flight.estimator.kernels import QUAT
from coax_model.environment import isa_altitude_m
from coax_model.frames import R_from_quat, euler_zyx_from_R
from coax_model.samples import BaroSample, GpsSample, ImuSample, MagSample
from tests.autopilot.flight.ekf_helpers import (
    CONFIG,
    HOME,
    PAPER,
    FlightPlan,
    SensorRun,
    Truth,
    make_truth,
    map_samples,
    shift_gps,
    simulate_sensors,
)

SENSORS = replace(PAPER, gyro_nd=CONFIG.gyro_noise, accel_nd=CONFIG.accel_noise,
                  accel_turn_on=CONFIG.accel_bias_init_std)
T0, T1 = 10.0, 16.0  # s: the failure (at 2 m, circling) and its end
IMU_DT = 0.004  # s: 250 Hz
H = CONFIG.horizon_s  # baro and mag samples are judged this long after they come
OK, REJECTED, FAILED = SensorHealth.OK, SensorHealth.REJECTED, SensorHealth.FAILED


@pytest.fixture(scope="module")
def truth() -> Truth:
    return make_truth(FlightPlan().motion, duration=20.0)


@pytest.fixture(scope="module")
def sensors(truth) -> SensorRun:
    return simulate_sensors(truth, SENSORS, seed=2)


def fly(truth: Truth, sensors: SensorRun, imu: Callable[[ImuSample], ImuSample] | None = None) -> list[dict]:
    """The samples into a new filter; per IMU step once aligned: t, health, fault, height
    source, bad accel, the position / yaw error against the truth, the time since the last
    fused GPS sample and the measurements tested so far."""
    ekf, log = Ekf(CONFIG, HOME), []
    for k, step in enumerate(sensors.steps):
        ekf.handle(imu(step[0]) if imu else step[0])
        for s in step[1:]:
            ekf.handle(s)
        if ekf.aligned:
            x, _ = ekf.output_state()
            yaw_est = euler_zyx_from_R(R_from_quat(x[QUAT]))[2]
            yaw_true = euler_zyx_from_R(truth.R[k])[2]
            log.append(dict(t=round(step[0].t, 3), health=ekf.health, fault=ekf.fault(), src=ekf.height_source,
                            bad_accel=ekf.bad_accel, err=x[0:3] - truth.pos[k],
                            yaw_err=abs(math.remainder(yaw_est - yaw_true, 2 * math.pi)),
                            gps_age=ekf.since_fused("gps"), tests=tuple(ekf.estimate.innovations)))
    return log


def at(log: list[dict], t: float) -> dict:
    return next(row for row in log if row["t"] >= t - 1e-9)


def during(log: list[dict], t0: float, t1: float = math.inf) -> list[dict]:
    return [row for row in log if t0 <= row["t"] < t1]


def samples(sensors: SensorRun, kind: type, fn: Callable, t0: float = T0, t1: float = T1) -> SensorRun:
    """sensors with the samples of ``kind`` delivered in [t0, t1) replaced by fn(s)."""
    return map_samples(sensors, lambda s: fn(s) if isinstance(s, kind) and t0 <= s.t < t1 else s)


# ------------------------------------------------------------------------------------- IMU

@pytest.mark.parametrize("part", ["gyro", "accel"])
def test_a_nan_imu_part_is_held(sensors, part):
    """NaN = no new value: the filter predicts with the last one delivered, bit for bit."""
    a, b = Ekf(CONFIG, HOME), Ekf(CONFIG, HOME)
    held = None
    for step in sensors.steps:
        imu = step[0]
        if imu.t < T0:
            fed_a = fed_b = imu
            held = imu
        elif imu.t < T0 + 0.05:
            nan = np.full(3, np.nan)
            fed_a = replace(imu, gyro_frd=nan) if part == "gyro" else replace(imu, accel_frd=nan)
            fed_b = (replace(imu, gyro_frd=held.gyro_frd) if part == "gyro"
                     else replace(imu, accel_frd=held.accel_frd))
        else:
            break
        for ekf, first in ((a, fed_a), (b, fed_b)):
            ekf.handle(first)
            for s in step[1:]:
                ekf.handle(s)
    assert a.output_state()[0].tobytes() == b.output_state()[0].tobytes()
    assert a.output_state()[1].tobytes() == b.output_state()[1].tobytes()
    assert a.fault() is None and a.health.imu_lost == () and a.health.ok


@pytest.mark.parametrize("part", ["gyro", "accel"])
def test_an_imu_part_missing_for_imu_timeout_s_is_lost_a_fault(truth, sensors, part):
    nan = np.full(3, np.nan)

    def imu(s: ImuSample) -> ImuSample:
        if not T0 <= s.t < T0 + 0.5:
            return s
        return replace(s, gyro_frd=nan) if part == "gyro" else replace(s, accel_frd=nan)

    log = fly(truth, sensors, imu)
    last = T0 - IMU_DT  # the last value delivered
    assert at(log, last + CONFIG.imu_timeout_s)["fault"] is None
    lost = at(log, last + CONFIG.imu_timeout_s + IMU_DT)
    assert lost["fault"] == f"{part} lost" and lost["health"].imu_lost == (part,) and not lost["health"].ok
    assert lost["bad_accel"] is (part == "accel")
    assert all(row["fault"] is None for row in during(log, T0 + 0.5))  # delivered again
    if part == "accel":  # predicted as an unaccelerated vehicle, baro and GPS carry it
        assert max(np.abs(row["err"]).max() for row in during(log, T0, T0 + 0.5)) < 0.3


def test_alignment_waits_for_whole_imu_samples(truth, sensors):
    log = fly(truth, sensors, lambda s: replace(s, gyro_frd=np.full(3, np.nan)) if s.t < 3.0 else s)
    assert log[0]["t"] >= 3.0 + CONFIG.align_time_s - IMU_DT
    ekf = Ekf(CONFIG, HOME)
    ekf.handle(ImuSample(0.004, np.array([0.0, 0.0, -9.8]), np.full(3, np.nan)))
    assert not ekf.aligned and ekf.health.imu_lost == ("gyro",)  # the accel was delivered


# ------------------------------------------------------------------- baro, mag, GPS alone

def test_a_baro_failing_alone_is_failed_and_the_height_comes_from_gps(truth, sensors):
    """50 m high (as the simulator's WRONG baro): rejected, FAILED after innovation_fail_s, not
    fused, no fault; GPS height instead; correct again: fused after sensor_recover_s."""
    log = fly(truth, samples(sensors, BaroSample, lambda s: replace(s, pressure_alt_m=s.pressure_alt_m + 50.0)))
    first = T0 + H  # the first wrong sample's verdict
    assert at(log, first)["health"].baro.health is REJECTED
    assert at(log, first + CONFIG.innovation_fail_s - 0.05)["health"].baro.health is REJECTED
    failed = at(log, first + CONFIG.innovation_fail_s)
    assert failed["health"].baro.health is FAILED and failed["src"] == "gps"
    assert "gps_hgt" in failed["tests"]
    rows = during(log, first + CONFIG.innovation_fail_s, T1)
    assert {row["health"].baro.health for row in rows} == {FAILED}
    assert len({row["health"].baro.fused for row in rows}) == 1  # tested, not fused
    assert {row["fault"] for row in log} == {None}
    assert max(abs(row["err"][2]) for row in during(log, T0)) < 0.3
    back = T1 + H + CONFIG.sensor_recover_s
    assert at(log, back - 0.05)["health"].baro.health is FAILED
    assert at(log, back + 0.02)["health"].baro.health is OK and at(log, back + 0.02)["src"] == "baro"


@pytest.mark.parametrize("kind", [BaroSample, MagSample])
def test_a_garbage_baro_or_mag_is_failed(truth, sensors, kind):
    """Uniform within the sensor's range (as the simulator's GARBAGE): a chance pass among the
    mag's samples does not end the episode."""
    rng = np.random.default_rng(5)

    def garbage(s):
        if kind is MagSample:
            return MagSample(s.t, rng.uniform(-4.0, 4.0, 3))
        return replace(s, pressure_alt_m=isa_altitude_m(rng.uniform(1000.0, 120000.0)))

    log = fly(truth, samples(sensors, kind, garbage, t1=math.inf))
    name = "mag" if kind is MagSample else "baro"
    late = during(log, T0 + H + CONFIG.innovation_fail_s + 0.02)
    assert {getattr(row["health"], name).health for row in late} == {FAILED}
    assert {row["fault"] for row in log} == {None}
    assert max(np.abs(row["err"]).max() for row in during(log, T0)) < 0.3
    assert max(row["yaw_err"] for row in during(log, T0)) < math.radians(1.0)


@pytest.mark.parametrize("kind, axes, rate_hz", [(BaroSample, 1, 50.0), (MagSample, 3, 125.0)])
def test_a_repeating_baro_or_mag_is_stale(truth, sensors, kind, axes, rate_hz):
    """STUCK (the last sample repeated, as the simulator's): PX4's DataValidator counts each
    repeated axis value; beyond STALE_COUNT the sensor is stale: FAILED, not fused. Stuck at
    a constant height, the baro would otherwise pass every test."""
    stuck: dict[str, object] = {}
    log = fly(truth, samples(sensors, kind, lambda s: replace(stuck.setdefault("s", s), t=s.t), t1=math.inf))
    name = "mag" if kind is MagSample else "baro"
    repeats = STALE_COUNT // axes + 1  # samples after the first stuck one
    stale_at = T0 + repeats / rate_hz
    assert getattr(at(log, stale_at - 1.5 / rate_hz)["health"], name).health is OK
    assert {getattr(row["health"], name).health for row in during(log, stale_at + 1.5 / rate_hz)} == {FAILED}
    assert {row["fault"] for row in log} == {None}
    assert max(abs(row["err"][2]) for row in during(log, T0)) < 0.5  # a stale baro: reset to GPS height


def test_a_baro_stuck_while_climbing_is_not_followed(truth, sensors):
    """Stuck at 0.2 m of the 2 m climb: followed until it is stale (2 s), then dropped and the
    estimate reset to the GPS (its height instead), which is not failed."""
    stuck: dict[str, object] = {}
    log = fly(truth, samples(sensors, BaroSample, lambda s: replace(stuck.setdefault("s", s), t=s.t),
                             t0=2.5, t1=math.inf))
    stale_at = 2.5 + (STALE_COUNT + 1) / 50.0
    assert at(log, stale_at + 0.05)["health"].baro.health is FAILED and at(log, stale_at + 0.05)["src"] == "gps"
    assert {row["health"].gps.health for row in during(log, stale_at)} <= {OK, REJECTED}
    assert {row["fault"] for row in log} == {None}
    assert max(abs(row["err"][2]) for row in during(log, 2.5)) < 1.5  # followed for 2 s of the climb
    assert max(abs(row["err"][2]) for row in during(log, stale_at + 1.0)) < 0.4


def test_a_wrong_gps_is_failed_and_the_filter_dead_reckons(truth, sensors):
    """100 m north (as the simulator's WRONG GPS): FAILED, no position aiding (the commander's
    EKF2_NOAID_TOUT check), no fault; never followed; correct again, fused after sensor_recover_s."""
    log = fly(truth, samples(sensors, GpsSample, lambda s: shift_gps(s, np.array([100.0, 0.0, 0.0]))))
    first = T0  # GPS: fused as it comes (valid time = delivery - gps_delay_s = the horizon)
    failed = at(log, first + CONFIG.innovation_fail_s + 0.11)
    assert failed["health"].gps.health is FAILED
    assert {row["fault"] for row in log} == {None}
    end = at(log, T1 - 0.01)
    assert end["gps_age"] > T1 - T0 - 0.3
    assert max(np.linalg.norm(row["err"][:2]) for row in during(log, T0, T1)) < 1.5
    back = at(log, T1 + CONFIG.sensor_recover_s + 0.35)  # passes from the first right fix, valid 0.12 s earlier
    assert back["health"].gps.health is OK and back["gps_age"] < 0.3


def test_no_baro_and_no_gps_leave_no_height_source(truth, sensors):
    log = fly(truth, map_samples(sensors, lambda s: None if isinstance(s, BaroSample | GpsSample) and s.t >= T0
                                 else s))
    assert at(log, T0 + 0.4)["src"] == "baro"
    assert at(log, T0 + CONFIG.baro_timeout_s + 0.05)["src"] == "gps"  # not timed out yet
    assert at(log, T0 + CONFIG.gps_timeout_s + 0.05)["src"] is None
    assert {row["fault"] for row in log} == {None}


# ------------------------------------------------------------------- sensors vs the IMU

def test_two_sensors_failing_together_blame_the_imu(truth, sensors):
    """An accel reading 1.2 times the specific force (as the simulator's WRONG accel): baro and
    GPS both rejected; neither is FAILED, the IMU is inconsistent (a fault); the filter resets
    to them and, without the accel, follows them."""
    log = fly(truth, sensors, lambda s: replace(s, accel_frd=s.accel_frd * 1.2) if s.t >= T0 else s)
    rows = during(log, T0)
    onset = next(row for row in rows if row["fault"] is not None)
    assert onset["fault"] == "IMU inconsistent" and onset["bad_accel"]
    assert onset["t"] - T0 < CONFIG.innovation_fail_s
    assert {row["health"].baro.health for row in rows} <= {OK, REJECTED}
    assert {row["health"].gps.health for row in rows} <= {OK, REJECTED}
    assert max(abs(row["err"][2]) for row in during(log, onset["t"] + 1.0, onset["t"] + 5.0)) < 0.5
