"""Barometer: ISA static pressure at the vehicle's altitude, with noise and drift."""
from __future__ import annotations

import numpy as np

from coax_model.airframe import BaroSensor
from coax_model.frames import Home
from coax_model.samples import BaroSample, TruthSample

# International Standard Atmosphere, troposphere (ICAO Doc 7488); altitudes are taken as
# geopotential (the difference is 0.04 m at 500 m).
ISA_P0 = 101325.0  # Pa at sea level
ISA_T0 = 288.15  # K at sea level
ISA_LAPSE = 0.0065  # K/m
ISA_R = 287.05287  # J/(kg K), dry air
ISA_G0 = 9.80665  # m/s^2
_EXP = ISA_G0 / (ISA_R * ISA_LAPSE)  # 5.25588


def isa_temperature(alt_m: float) -> float:
    """ISA temperature (K) at altitude alt_m (m AMSL)."""
    return ISA_T0 - ISA_LAPSE * alt_m


def isa_pressure(alt_m: float) -> float:
    """ISA static pressure (Pa) at altitude alt_m (m AMSL)."""
    return ISA_P0 * (isa_temperature(alt_m) / ISA_T0) ** _EXP


def isa_altitude(pressure_pa: float) -> float:
    """Pressure altitude (m AMSL): the inverse of :func:`isa_pressure`."""
    return ISA_T0 / ISA_LAPSE * (1.0 - (pressure_pa / ISA_P0) ** (1.0 / _EXP))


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
        p = isa_pressure(alt) + self._cfg.drift_pa_per_s * t + noise
        return BaroSample(t, p, isa_temperature(alt) - 273.15, isa_altitude(p))
