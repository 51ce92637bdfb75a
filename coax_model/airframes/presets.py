"""Named sensor-noise presets: the airframe's ``[sensors]`` section made into a run's config.

- ``paper`` (default): white noise only on the GPS (the file's 0.3 m horizontal, 0.5 m
  vertical, 0.1 m/s); IMU, barometer and magnetometer as in the file (PX4 Gazebo-classic).
- ``px4-gazebo``: the file as it stands, i.e. ``paper`` plus the GPS's correlated
  (Gauss-Markov) position error, about 1 m with a correlation time of seconds.

Both presets consume the same random draws, so for one seed their samples differ only by the
correlated GPS error.
"""
from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass, fields

from coax_model.airframe import Airframe, Sensors


class PresetError(ValueError):
    """An unknown preset name; the message lists the known ones."""


@dataclass(frozen=True)
class SensorsConfig(Sensors):
    """The ``[sensors]`` section after a preset, with what the sensors need from the airframe."""
    g: float  # gravity the IMU's specific force refers to, m/s^2 (the airframe's)
    preset: str


def _white_gps_only(s: Sensors) -> Sensors:
    gps = dataclasses.replace(s.gps, correlated_sigma_h_m=0.0, correlated_sigma_v_m=0.0)
    return dataclasses.replace(s, gps=gps)


PRESETS: dict[str, Callable[[Sensors], Sensors]] = {
    "paper": _white_gps_only,
    "px4-gazebo": lambda s: s,
}


def sensor_config(airframe: Airframe, preset: str = "paper") -> SensorsConfig:
    """The sensors of ``airframe`` under a named preset; unknown names raise PresetError."""
    try:
        apply = PRESETS[preset]
    except KeyError:
        raise PresetError(f"unknown sensor preset {preset!r}; known: {', '.join(PRESETS)}") from None
    s = apply(airframe.sensors)
    return SensorsConfig(**{f.name: getattr(s, f.name) for f in fields(Sensors)},
                         g=airframe.environment.g, preset=preset)
