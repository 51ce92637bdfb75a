"""Airframe file loading and validation."""
import pytest

from tests.airframe_checks import BASE, assert_names_key_and_file
from coax_model.airframe import AirframeError, load_airframe



def test_default_airframe_is_the_papers():
    af = load_airframe()
    assert af.total_mass == pytest.approx(0.75)
    assert (af.geometry.d1, af.geometry.d2, af.geometry.d3) == (0.05, 0.09, 0.30)
    assert (af.rotor.kf, af.rotor.kt) == (1.3e-3, 6.7e-4)
    assert af.body.inertia == (0.002, 0.001, 0.002)
    assert af.motor.inertia == (0.00006, 0.00004, 0.00006)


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


def test_not_toml_and_missing_file(tmp_path):
    with pytest.raises(AirframeError, match="not valid TOML"):
        load_airframe(_write(tmp_path, "mass = = 1"))
    with pytest.raises(AirframeError, match="cannot read"):
        load_airframe(tmp_path / "nope.toml")
