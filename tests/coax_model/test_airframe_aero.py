"""The airframe's optional ``[aero]`` table and ``environment.air_density``: defaults, units
checks, and one-line errors naming the key."""
import pytest

from coax_model.airframe import SEA_LEVEL_AIR_DENSITY, Aero, AirframeError, load_airframe
from tests.airframe_checks import BASE, NO_AERO, assert_names_key_and_file


def _with_aero(table: str) -> str:
    return NO_AERO.replace("[physics]", f"[aero]\n{table}\n\n[physics]")


def _load(tmp_path, text: str):
    f = tmp_path / "aero.toml"
    f.write_text(text)
    return load_airframe(f)


def test_an_airframe_without_aero_has_no_aerodynamic_force(tmp_path):
    assert "[aero]" not in NO_AERO
    af = _load(tmp_path, NO_AERO)
    assert af.aero == Aero(body_cd_area=(0.0, 0.0, 0.0), rotor_drag=0.0, induced_k_z=0.0)
    assert af.environment.air_density == SEA_LEVEL_AIR_DENSITY == 1.225


def test_the_keys_are_read_in_their_units(tmp_path):
    af = _load(tmp_path, _with_aero("body_cd_area = [0.01, 0.02, 0.03]\nrotor_drag = 3e-3\ninduced_k_z = 6e-3")
               .replace("g = 9.81", "g = 9.81\nair_density = 1.1"))
    assert af.aero == Aero(body_cd_area=(0.01, 0.02, 0.03), rotor_drag=3e-3, induced_k_z=6e-3)
    assert af.environment.air_density == 1.1


def test_keys_may_be_left_out(tmp_path):
    assert _load(tmp_path, _with_aero("rotor_drag = 3e-3")).aero == Aero(rotor_drag=3e-3)


@pytest.mark.parametrize("table, key, why", [
    ("rotor_drag = -3e-3", "aero.rotor_drag", "must lie in"),
    ("induced_k_z = -1e-3", "aero.induced_k_z", "must lie in"),
    ("induced_k_z = nan", "aero.induced_k_z", "finite number"),
    ("rotor_drag = inf", "aero.rotor_drag", "finite number"),
    ("body_cd_area = [0.01, -0.02, 0.03]", "aero.body_cd_area[1]", "must lie in"),
    ("body_cd_area = [0.01, 0.02, inf]", "aero.body_cd_area[2]", "finite number"),
    ("body_cd_area = [0.01, 0.02]", "aero.body_cd_area", "list of 3 numbers"),
    ("body_cd_area = [0.01, 0.02, 30.0]", "aero.body_cd_area[2]", "must lie in"),
    ("rotor_drag = 11.0", "aero.rotor_drag", "must lie in"),
    ("k_flap = 0.1", "aero.k_flap", "unknown key"),
])
def test_a_bad_coefficient_is_refused_naming_the_key(tmp_path, table, key, why):
    text = _with_aero(table)
    assert_names_key_and_file(tmp_path, text, key)
    with pytest.raises(AirframeError, match=why):
        _load(tmp_path, text)
    assert "\n" not in str(pytest.raises(AirframeError, _load, tmp_path, text).value)


@pytest.mark.parametrize("density", ["0.0", "-1.2", "nan"])
def test_a_bad_air_density_is_refused(tmp_path, density):
    assert_names_key_and_file(tmp_path, BASE.replace("g = 9.81", f"g = 9.81\nair_density = {density}"),
                              "environment.air_density")


def test_the_default_airframe_has_the_documented_coefficients():
    af = load_airframe()  # docs/model.md#aerodynamics: RotorPy's Hummingbird, scaled
    assert af.aero == Aero(body_cd_area=(0.0082, 0.0082, 0.0163), rotor_drag=3.15e-3, induced_k_z=6.14e-3)
    assert af.environment.air_density == 1.225
