"""Simulated sensors: IMU, barometer, magnetometer, GPS and hinge encoders (docs/sensors.md).

Truth in, MAVLink-ready samples out (body FRD, NED, WGS84; coax_model.samples); no I/O, no
clock. ``SensorSuite(sensor_config(airframe, preset), seed)`` schedules them all.
"""
from coax_model.airframes.presets import PRESETS, PresetError, SensorsConfig, sensor_config

from sitl.sensors.baro import isa_altitude, isa_pressure, isa_temperature
from sitl.sensors.mag import earth_field_ned
from sitl.sensors.suite import SchedulingError, SensorSuite
from sitl.sensors.truth import truth_from_plant

__all__ = ["PRESETS", "PresetError", "SchedulingError", "SensorSuite", "SensorsConfig",
           "earth_field_ned", "isa_altitude", "isa_pressure", "isa_temperature", "sensor_config",
           "truth_from_plant"]
