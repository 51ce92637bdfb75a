"""Hinge encoders of the thrust-vectoring pendulum: [theta_p, theta_r] with noise and steps."""
from __future__ import annotations

import math

import numpy as np

from coax_model.airframe import ServoEncoderSensor
from coax_model.samples import ServoSample, TruthSample
from sitl.sensors.quantise import Quantiser


class ServoEncoderModel:
    """Angle (rad) + white noise, rounded to 2 pi / 2**resolution_bits. Two draws per sample."""

    def __init__(self, cfg: ServoEncoderSensor, rng: np.random.Generator):
        self._noise = cfg.noise_rad
        self._q = Quantiser(math.pi, cfg.resolution_bits)  # +-half a turn in 2**bits counts
        self._rng = rng
        self._normals = np.empty(2)

    def sample(self, t: float, truth: TruthSample) -> ServoSample:
        self._rng.standard_normal(out=self._normals)
        return ServoSample(t, self._q.noisy(truth.servo, self._noise, self._normals))
