"""Magnetometer: the constant Earth field at home, seen in body FRD, with noise and bias."""
from __future__ import annotations

import numpy as np

from coax_model.airframe import MagSensor
from coax_model.environment import earth_field_ned_gauss
from coax_model.frames import R_ned_frd_from_R_wb
from coax_model.samples import MagSample, TruthSample
from sitl.sensors.noise import TriaxialError


class MagModel:
    """B_frd = R_ned_frd^T B_ned plus a TriaxialError (gauss); the field does not vary in space."""

    def __init__(self, cfg: MagSensor, rng: np.random.Generator):
        self.field_ned_gauss = earth_field_ned_gauss(cfg.declination_deg, cfg.inclination_deg, cfg.strength_gauss)
        self._error = TriaxialError(cfg.noise, cfg.rate_hz, rng)

    @property
    def bias_frd_gauss(self) -> np.ndarray:
        """True magnetometer bias now, FRD, gauss."""
        return self._error.bias

    def sample(self, t: float, truth: TruthSample) -> MagSample:
        b_frd = R_ned_frd_from_R_wb(truth.R_wb).T @ self.field_ned_gauss
        return MagSample(t, self._error.apply(b_frd))
