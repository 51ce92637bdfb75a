"""The airframe's [contact] section: the hull, rotor-disc and crash keys are required and checked."""
import pytest

from coax_model.airframe import AirframeError, load_airframe
from tests.airframe_checks import BASE, assert_names_key_and_file


def test_default_contact_geometry():
    c = load_airframe().contact
    assert len(c.points) == 4 and len(c.hull) == 8
    assert (c.rotor_radius, c.rotor_height, c.rotor_points, c.crash_speed) == (0.2, 0.03, 12, 2.5)


@pytest.mark.parametrize("edit, key, why", [
    (lambda s: s.replace("crash_speed = 2.5 ", ""), "contact.crash_speed", "missing key"),
    (lambda s: s.replace("crash_speed = 2.5 ", "crash_speed = 0.0 "), "contact.crash_speed", "must be positive"),
    (lambda s: s.replace("rotor_radius = 0.2 ", ""), "contact.rotor_radius", "missing key"),
    (lambda s: s.replace("rotor_points = 12 ", "rotor_points = 0 "), "contact.rotor_points", "must be positive"),
    (lambda s: s.replace("rotor_points = 12 ", "rotor_points = 12.5 "), "contact.rotor_points", "integer"),
    (lambda s: s.replace("rotor_height = 0.03 ", 'rotor_height = "3 cm" '), "contact.rotor_height", "finite number"),
    (lambda s: s.replace("hull = [[0.058, 0.10, 0.058]", "hull = [[0.058, 0.10]"), "contact.hull[0]", "3 numbers"),
])
def test_contact_keys_are_required_and_checked(tmp_path, edit, key, why):
    assert_names_key_and_file(tmp_path, edit(BASE), key)
    f = tmp_path / "broken.toml"
    f.write_text(edit(BASE))
    with pytest.raises(AirframeError, match=why):
        load_airframe(f)
