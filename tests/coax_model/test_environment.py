"""The environment the sensors measure: ISA atmosphere and the Earth's field."""
import math

import numpy as np
import pytest

from coax_model.environment import earth_field_ned_gauss, isa_altitude_m, isa_pressure_pa, isa_temperature_k


def test_isa_pressure_matches_the_standard_table_and_inverts():
    assert isa_pressure_pa(0.0) == pytest.approx(101325.0)
    assert isa_pressure_pa(500.0) == pytest.approx(95461.0, abs=1.0)  # ICAO table: 954.61 hPa
    assert isa_pressure_pa(11000.0) == pytest.approx(22632.0, abs=2.0)  # tropopause: 226.32 hPa
    assert isa_pressure_pa(488.0) == pytest.approx(95598.3, abs=0.1)
    assert isa_temperature_k(11000.0) == pytest.approx(216.65)  # ICAO table: -56.5 deg C
    for h in (-100.0, 0.0, 488.0, 490.5, 3000.0):
        assert isa_altitude_m(isa_pressure_pa(h)) == pytest.approx(h, abs=1e-6)


def test_isa_takes_arrays_elementwise():
    h = np.array([-100.0, 0.0, 488.0, 3000.0])
    np.testing.assert_allclose(isa_pressure_pa(h), [isa_pressure_pa(float(x)) for x in h], rtol=1e-15)
    np.testing.assert_allclose(isa_altitude_m(isa_pressure_pa(h)), h, atol=1e-6)


def test_earth_field_has_its_strength_inclination_and_declination():
    b = earth_field_ned_gauss(3.27, 63.14, 0.5)
    assert np.linalg.norm(b) == pytest.approx(0.5)
    assert math.degrees(math.atan2(b[2], math.hypot(b[0], b[1]))) == pytest.approx(63.14)  # below the horizon
    assert math.degrees(math.atan2(b[1], b[0])) == pytest.approx(3.27)  # east of north
    np.testing.assert_allclose(earth_field_ned_gauss(0.0, 0.0, 1.0), [1.0, 0.0, 0.0])  # horizontal, north
    np.testing.assert_allclose(earth_field_ned_gauss(90.0, -90.0, 1.0), [0.0, 0.0, -1.0], atol=1e-16)  # straight up
