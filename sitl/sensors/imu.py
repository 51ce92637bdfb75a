"""IMU on the main body: specific force and angular rate in body FRD."""
from __future__ import annotations

import math

import numpy as np

from coax_model.airframe import ImuSensor
from coax_model.frames import flu_to_frd
from coax_model.samples import ImuSample, TruthSample
from sitl.sensors.noise import TriaxialError
from sitl.sensors.quantise import Quantiser

STANDARD_G = 9.80665  # m/s^2: the unit of the accelerometer's range and step
_ZERO3 = np.zeros(3)


class ImuModel:
    """Accelerometer + gyroscope at the body CoM.

    True specific force f_b = R_wb^T (acc_w - g_w) with g_w = [0, 0, -g] (W, z up), so a
    level vehicle at rest reads [0, 0, -g] in FRD; true rate = omega_b in FRD. Each gets its
    TriaxialError (white, drifting bias, turn-on bias), then the range clamp and the int16
    step. Draw order per sample: accel, then gyro.
    """

    def __init__(self, cfg: ImuSensor, g: float, rng: np.random.Generator):
        self._g_w = np.array([0.0, 0.0, -g])
        self._accel = TriaxialError(cfg.accel, cfg.rate_hz, rng)
        self._gyro = TriaxialError(cfg.gyro, cfg.rate_hz, rng)
        self._accel_q = Quantiser(cfg.accel_range_g * STANDARD_G, cfg.adc_bits)
        self._gyro_q = Quantiser(math.radians(cfg.gyro_range_dps), cfg.adc_bits)

    @property
    def accel_bias_frd(self) -> np.ndarray:
        """True accelerometer bias now, FRD, m/s^2 (for judging an estimator)."""
        return self._accel.bias

    @property
    def gyro_bias_frd(self) -> np.ndarray:
        """True gyroscope bias now, FRD, rad/s."""
        return self._gyro.bias

    def sample(self, t: float, truth: TruthSample) -> ImuSample:
        f_frd = flu_to_frd(truth.R_wb.T @ (truth.acc_w - self._g_w))
        w_frd = flu_to_frd(truth.omega_b)
        return ImuSample(t, self._accel_q.noisy(self._accel.apply(f_frd), 0.0, _ZERO3),
                         self._gyro_q.noisy(self._gyro.apply(w_frd), 0.0, _ZERO3))
