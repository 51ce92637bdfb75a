"""Barometer: ISA static pressure at the vehicle's altitude (coax_model.environment), with noise and drift."""
from __future__ import annotations

import numpy as np

from coax_model.airframe import BaroSensor
from coax_model.environment import isa_altitude_m, isa_pressure_pa, isa_temperature_k
from coax_model.frames import Home
from coax_model.samples import BaroSample, TruthSample


class BaroModel:
    """Pressure at home.alt_m + z (z up, m) plus drift_pa_per_s * t and white noise.

    ``pressure_alt_m`` is the ISA altitude of the reported (noisy) pressure; the temperature
    is the ISA one at the true altitude, deg C. One draw per sample.
    """

    def __init__(self, cfg: BaroSensor, home: Home, rng: np.random.Generator):
        self._cfg = cfg
        self._home_alt = home.alt_m
        self._rng = rng

    def sample(self, t: float, truth: TruthSample) -> BaroSample:
        alt = self._home_alt + float(truth.pos_w[2])
        noise = self._cfg.noise_pa * self._rng.standard_normal()
        p = isa_pressure_pa(alt) + self._cfg.drift_pa_per_s * t + noise
        return BaroSample(t, p, isa_temperature_k(alt) - 273.15, isa_altitude_m(p))
