"""The vehicle's environment, as the sensors measure it: the International Standard Atmosphere
and the Earth's magnetic field at home. Pure functions, SI units (the field in gauss); they
accept floats or numpy arrays.

Atmosphere: the ISA troposphere (ICAO Doc 7488); altitudes are taken as geopotential (the
difference is 0.04 m at 500 m).
"""
from __future__ import annotations

import math

import numpy as np

ISA_P0_PA = 101325.0  # sea-level pressure, Pa
ISA_T0_K = 288.15  # sea-level temperature, K
ISA_LAPSE_K_PER_M = 0.0065  # temperature lapse rate, K/m
ISA_R_J_PER_KG_K = 287.05287  # specific gas constant of dry air, J/(kg K)
ISA_G0_MPS2 = 9.80665  # standard gravity, m/s^2
_EXP = ISA_G0_MPS2 / (ISA_R_J_PER_KG_K * ISA_LAPSE_K_PER_M)  # 5.25588


def isa_temperature_k(alt_m):
    """ISA temperature (K) at altitude alt_m (m AMSL)."""
    return ISA_T0_K - ISA_LAPSE_K_PER_M * alt_m


def isa_pressure_pa(alt_m):
    """ISA static pressure (Pa) at altitude alt_m (m AMSL)."""
    return ISA_P0_PA * (isa_temperature_k(alt_m) / ISA_T0_K) ** _EXP


def isa_altitude_m(p_pa):
    """Pressure altitude (m AMSL) of a static pressure p_pa (Pa): the inverse of isa_pressure_pa."""
    return ISA_T0_K / ISA_LAPSE_K_PER_M * (1.0 - (p_pa / ISA_P0_PA) ** (1.0 / _EXP))


def earth_field_ned_gauss(decl_deg: float, incl_deg: float, strength_gauss: float) -> np.ndarray:
    """The Earth's field vector (3,) in NED, gauss, from its declination (deg, east of true north
    positive), inclination (deg, below the horizontal positive) and strength (gauss)."""
    d, i = math.radians(decl_deg), math.radians(incl_deg)
    return strength_gauss * np.array([math.cos(i) * math.cos(d), math.cos(i) * math.sin(d), math.sin(i)])
