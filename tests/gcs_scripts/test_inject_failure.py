"""gcs_scripts/inject_failure.py's FAILURE argument: PX4's ``failure`` command names, an instance
number after the unit, and a usage error naming what is allowed."""
import argparse

import pytest
from mavsdk.asyncio.plugins.failure import FailureType, FailureUnit

from gcs_scripts.inject_failure import Failure, failure


@pytest.mark.parametrize("spec, want", [
    ("gps:off", Failure("gps off", FailureUnit.SENSOR_GPS, FailureType.OFF, 0)),
    ("motor1:off", Failure("motor1 off", FailureUnit.SYSTEM_MOTOR, FailureType.OFF, 1)),
    ("Servo2:STUCK", Failure("servo2 stuck", FailureUnit.SYSTEM_SERVO, FailureType.STUCK, 2)),
    ("distance_sensor:garbage", Failure("distance_sensor garbage", FailureUnit.SENSOR_DISTANCE_SENSOR,
                                        FailureType.GARBAGE, 0)),
    ("mavlink_signal:off", Failure("mavlink_signal off", FailureUnit.SYSTEM_MAVLINK_SIGNAL, FailureType.OFF, 0)),
])
def test_failures_are_named_as_px4s_failure_command_names_them(spec, want):
    assert failure(spec) == want


@pytest.mark.parametrize("spec", ["gps", "lidar:off", "gps:broken", "t=1:gps:off"])
def test_a_bad_failure_names_what_is_allowed(spec):
    with pytest.raises(argparse.ArgumentTypeError, match="UNIT one of gyro, accel, mag, baro, gps, optical_flow"):
        failure(spec)
