"""Simulated sensors: IMU, barometer, magnetometer, GPS and hinge encoders (docs/sensors.md).

Truth in, MAVLink-ready samples out (body FRD, NED, WGS84; coax_model.samples); no I/O, no
clock. ``SensorSuite(sensor_config(airframe, preset), seed)`` schedules them all. The physics
they measure (ISA atmosphere, Earth field) is coax_model.environment.
"""
from coax_model.airframes.presets import PRESETS, PresetError, SensorsConfig, sensor_config
from sitl.sensors.suite import SchedulingError, SensorSuite
from sitl.sensors.truth import truth_from_plant

__all__ = ["PRESETS", "PresetError", "SchedulingError", "SensorSuite", "SensorsConfig",
           "sensor_config", "truth_from_plant"]
