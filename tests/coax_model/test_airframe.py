"""Airframe file loading and validation."""
import pytest

from coax_model.airframe import AirframeError, load_airframe
from tests.airframe_checks import BASE, assert_names_key_and_file


def test_default_airframe_is_the_papers():
    af = load_airframe()
    assert af.total_mass == pytest.approx(0.75)
    assert (af.geometry.d1, af.geometry.d2, af.geometry.d3) == (0.05, 0.09, 0.30)
    assert (af.rotor.kf, af.rotor.kt) == (1.3e-3, 6.7e-4)
    assert af.body.inertia == (0.002, 0.001, 0.002)
    assert af.motor.inertia == (0.00006, 0.00004, 0.00006)
    b = af.battery  # ours: a 3S 5000 mAh LiPo
    assert (b.cells, b.capacity_mah, b.v_charged, b.v_empty, b.v_load_drop) == (3, 5000.0, 4.05, 3.5, 0.3)


def _write(tmp_path, text):
    f = tmp_path / "broken.toml"
    f.write_text(text)
    return f


@pytest.mark.parametrize("edit, key", [
    (lambda s: s.replace("mass = 0.45", "mass = -0.45"), "body.mass"),
    (lambda s: s.replace("inertia = [0.002, 0.001, 0.002]", "inertia = [0.002, 0.0, 0.002]"), "body.inertia"),
    (lambda s: s.replace("d3 = 0.30 ", ""), "geometry.d3"),
    (lambda s: s.replace("kf = 1.3e-3", "kf = 1.3e-3\nkff = 2.0"), "rotor.kff"),
    (lambda s: s.replace("w_max = 90.0", 'w_max = "fast"'), "rotor.w_max"),
    (lambda s: s.replace("[physics]", "[physic]"), "physic"),
    (lambda s: s.replace("inertia = [0.00006, 0.00004, 0.00006]", "inertia = [0.00006, 0.00004]"), "motor.inertia"),
])
def test_broken_airframe_names_key_and_file(tmp_path, edit, key):
    assert_names_key_and_file(tmp_path, edit(BASE), key)


@pytest.mark.parametrize("edit, key, why", [
    (lambda s: s.replace("cells = 3 ", "cells = 0 "), "battery.cells", "must be positive"),
    (lambda s: s.replace("cells = 3 ", "cells = 3.5 "), "battery.cells", "expected an integer"),
    (lambda s: s.replace("capacity_mah = 5000.0", "capacity_mah = -5000.0"), "battery.capacity_mah", "positive"),
    (lambda s: s.replace("v_load_drop = 0.3", "v_load_drop = -0.3"), "battery.v_load_drop", "must not be negative"),
    (lambda s: s.replace("v_empty = 3.5", "v_empty = 4.2"), "battery.v_empty", "below battery.v_charged"),
    (lambda s: s.replace("avionics_w = 3.0", 'avionics_w = "3 W"'), "battery.avionics_w", "finite number"),
    (lambda s: s.replace("hover_w_per_kg = 180.0", "hover_w_per_kg = 180.0\nr_internal = 0.02"),
     "battery.r_internal", "unknown key"),
    (lambda s: s.replace("capacity_mah = 5000.0", ""), "battery.capacity_mah", "missing key"),
    (lambda s: s.replace("[battery]", "[batery]"), "batery", "unknown key"),
])
def test_bad_battery_values_are_rejected_with_the_reason(tmp_path, edit, key, why):
    assert_names_key_and_file(tmp_path, edit(BASE), key)
    with pytest.raises(AirframeError, match=why):
        load_airframe(_write(tmp_path, edit(BASE)))


def test_not_toml_and_missing_file(tmp_path):
    with pytest.raises(AirframeError, match="not valid TOML"):
        load_airframe(_write(tmp_path, "mass = = 1"))
    with pytest.raises(AirframeError, match="cannot read"):
        load_airframe(tmp_path / "nope.toml")
