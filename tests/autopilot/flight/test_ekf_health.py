"""The EKF's health verdict (``Ekf.fault``) and what the position check reads from it (the time
since the last fused GPS sample, eph): a clean flight is healthy throughout; a non-finite state
or a variance beyond its bound make it unhealthy, each with its reason; a sensor whose every
sample fails its gate for ``innovation_fail_s`` is FAILED, not a fault (the filter flies on
without it; more in test_ekf_sensor_failures.py)."""
from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from autopilot.flight.estimator import Ekf, SensorHealth
from autopilot.flight.estimator.kernels import ERR_VEL
from coax_model.samples import GpsSample, ImuSample
from tests.autopilot.flight.ekf_helpers import (
    CONFIG,
    HOME,
    PAPER,
    FlightPlan,
    make_truth,
    map_samples,
    shift_gps,
    simulate_sensors,
)

SENSORS = replace(PAPER, gyro_nd=CONFIG.gyro_noise, accel_nd=CONFIG.accel_noise,
                  accel_turn_on=CONFIG.accel_bias_init_std)
JUMP_AT = 12.0  # s: from here the GPS fixes are 50 m off


@pytest.fixture(scope="module")
def flight():
    return make_truth(FlightPlan().motion, duration=20.0)


def feed(sensors, config=CONFIG, probe=None, until=math.inf) -> Ekf:
    """The samples into a new filter; probe(t, ekf) after each IMU step."""
    ekf = Ekf(config, HOME)
    for step in sensors.steps:
        if step[0].t > until:
            break
        for sample in step:
            ekf.handle(sample)
        if probe is not None:
            probe(step[0].t, ekf)
    return ekf


def test_a_clean_flight_is_healthy_and_gps_aided_throughout(flight):
    log = []
    ekf = feed(simulate_sensors(flight, SENSORS, seed=2),
               probe=lambda t, e: log.append((e.fault(), e.since_fused("gps"), e.eph)) if e.aligned else None)
    assert {fault for fault, _, _ in log} == {None} and ekf.health.fault is None and ekf.health.ok
    assert max(age for _, age, _ in log[50:]) < 0.3  # GPS at 10 Hz, 120 ms late
    assert max(eph for _, _, eph in log) < 1.0


def test_gps_rejected_for_innovation_fail_s_is_failed_not_a_fault(flight):
    sensors = map_samples(simulate_sensors(flight, SENSORS, seed=2),
                          lambda s: shift_gps(s, np.array([50.0, 0.0, 0.0]))
                          if isinstance(s, GpsSample) and s.t >= JUMP_AT else s)
    log = {}
    ekf = feed(sensors, probe=lambda t, e: log.setdefault(round(t, 3), (e.fault(), e.health.gps.health)))
    assert log[round(JUMP_AT + 1.5, 3)] == (None, SensorHealth.REJECTED)  # rejected, not yet for 2 s
    assert log[round(JUMP_AT + 2.5, 3)] == (None, SensorHealth.FAILED)
    assert {fault for fault, _ in log.values()} == {None}
    assert ekf.since_fused("gps") == pytest.approx(flight.t[-1] - JUMP_AT, abs=0.3)  # no aiding since


def test_a_lost_gps_is_no_fault_but_no_aiding(flight):
    sensors = map_samples(simulate_sensors(flight, SENSORS, seed=2),
                          lambda s: None if isinstance(s, GpsSample) and s.t > JUMP_AT else s)
    ekf = feed(sensors)
    assert ekf.fault() is None
    assert ekf.since_fused("gps") == pytest.approx(flight.t[-1] - JUMP_AT, abs=0.3)
    assert Ekf(CONFIG, HOME).since_fused("gps") == math.inf


def test_a_variance_beyond_its_bound_is_a_fault(flight):
    """Without GPS the horizontal velocity variance grows; a bound below it trips."""
    sensors = map_samples(simulate_sensors(flight, SENSORS, seed=2),
                          lambda s: None if isinstance(s, GpsSample) else s)
    log = []
    ekf = feed(sensors, replace(CONFIG, vel_var_max=0.05),
               probe=lambda t, e: log.append((e.fault(), e.estimate.cov_diag[ERR_VEL].max())) if e.aligned else None)
    assert all(fault is None for fault, var in log if var <= 0.05)
    assert ekf.fault() == "velocity variance too large" and log[-1][1] > 0.05


def test_an_infinite_imu_sample_breaks_the_filter(flight):
    """(NaN is "not updated", held: test_ekf_sensor_failures.py; inf is a value.)"""
    sensors = simulate_sensors(flight, SENSORS, seed=2)
    ekf = feed(sensors, until=5.0)
    assert ekf.finite() and ekf.fault() is None
    last = sensors.steps[int(5.0 * 250)][0]
    ekf.handle(ImuSample(last.t + 0.004, last.accel_frd, np.full(3, np.inf)))  # a gyro gone infinite
    assert not ekf.finite()
    assert ekf.fault() == "state not finite" and not ekf.health.ok
