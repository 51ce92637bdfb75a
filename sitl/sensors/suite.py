"""All sensors of one vehicle, scheduled on integer ticks of the IMU's sensor clock."""
from __future__ import annotations

import math

import numpy as np

from coax_model.airframes.presets import SensorsConfig
from coax_model.frames import Home
from coax_model.samples import TruthSample
from sitl.sensors.baro import BaroModel
from sitl.sensors.gps import GpsModel
from sitl.sensors.imu import ImuModel
from sitl.sensors.mag import MagModel
from sitl.sensors.servo import ServoEncoderModel

TICK_TOLERANCE = 1e-3  # ticks: how far truth.t may sit from k / clock_hz and still be tick k


class SchedulingError(RuntimeError):
    """update() skipped a tick of the sensor clock or went back in time."""


class SensorSuite:
    """IMU, servo encoders, barometer, magnetometer and GPS of one vehicle.

    The sensor clock runs at the IMU rate R; tick k is t = k / R. A sensor of rate r is due at
    tick k when floor(k r / R) steps, i.e. exactly r samples per second with no float drift
    (every R/r ticks when r divides R; a 100 Hz magnetometer on 250 Hz ticks alternates 2 and
    3 ticks). Every sensor is due at tick 0. Samples are stamped t = k / R.

    Each sensor owns a numpy Generator spawned from ``seed`` (SeedSequence, fixed order imu,
    baro, mag, gps, servo): the same seed gives bit-identical samples.
    """

    def __init__(self, config: SensorsConfig, seed: int, home: Home = Home()):
        rng = [np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(5)]
        self.config = config
        self.clock_hz = int(config.imu.rate_hz)
        self.imu = ImuModel(config.imu, config.g, rng[0])
        self.baro = BaroModel(config.baro, home, rng[1])
        self.mag = MagModel(config.mag, rng[2])
        self.gps = GpsModel(config.gps, home, self.clock_hz, rng[3])
        self.servo = ServoEncoderModel(config.servo, rng[4])
        self._samplers = [(int(config.imu.rate_hz), self.imu.sample),
                          (int(config.servo.rate_hz), self.servo.sample),
                          (int(config.baro.rate_hz), self.baro.sample),
                          (int(config.mag.rate_hz), self.mag.sample)]
        self._gps_rate = int(config.gps.rate_hz)
        self._last_tick: int | None = None

    def _due(self, rate: int, k: int) -> bool:
        return (k * rate) // self.clock_hz != ((k - 1) * rate) // self.clock_hz

    def update(self, truth: TruthSample) -> list:
        """Samples due at truth.t, in the order IMU, servo, baro, mag, GPS.

        Call it at every tick (calls between ticks return [], so calling at every physics
        step works); a skipped tick or a step back in time raises SchedulingError.
        """
        x = truth.t * self.clock_hz
        k = round(x)
        if abs(x - k) > TICK_TOLERANCE:
            if self._last_tick is not None and math.floor(x) > self._last_tick:
                raise SchedulingError(f"t = {truth.t} s: tick {self._last_tick + 1} was skipped")
            return []
        if self._last_tick is not None and k != self._last_tick + 1:
            if k == self._last_tick:
                return []
            raise SchedulingError(f"t = {truth.t} s is tick {k}; expected tick {self._last_tick + 1}")
        self._last_tick = k
        t = k / self.clock_hz
        self.gps.record(truth)
        out = [sample(t, truth) for rate, sample in self._samplers if self._due(rate, k)]
        if self._due(self._gps_rate, k):
            fix = self.gps.sample(t)
            if fix is not None:
                out.append(fix)
        return out
