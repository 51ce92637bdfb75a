"""Airframe file loading and validation."""
import numpy as np
import pytest

from coax_model.airframe import AUTHORITY_MARGIN, AirframeError, load_airframe
from coax_model.kinematics import body_chain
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


@pytest.mark.parametrize("edit, key, why", [
    (lambda s: s.replace("d3 = 0.30 ", "d3 = 0 "), "geometry.d3", r"must lie in \[0.001, 5\] m"),
    (lambda s: s.replace("d1 = 0.05 ", "d1 = 12.0 "), "geometry.d1", r"must lie in \[0.001, 5\] m"),
    (lambda s: s.replace("mass = 0.45", "mass = 1e300"), "body.mass", r"must lie in \[0.001, 1000\] kg"),
    (lambda s: s.replace("kf = 1.3e-3", "kf = 1e300"), "rotor.kf", r"must lie in \[1e-09, 10\] N s\^2"),
    (lambda s: s.replace("kt = 6.7e-4", "kt = 0.0"), "rotor.kt", "must lie in"),
    (lambda s: s.replace("limit_roll = 0.5236", "limit_roll = 2.0"), "servo.limit_roll", r"\[0.001, 1.5708\] rad"),
    (lambda s: s.replace("inertia = [0.002, 0.001, 0.002]", "inertia = [0.002, 0.001, 0.004]"), "body.inertia",
     "exceeds the sum of the other two"),
    (lambda s: s.replace("inertia = [0.002, 0.001, 0.002]", "inertia = [2e-6, 1e-6, 2e-6]"), "body.inertia",
     "density of osmium"),
    (lambda s: s.replace("inertia = [0.00006, 0.00004, 0.00006]", "inertia = [6.0, 4.0, 6.0]"), "motor.inertia",
     "5 m from the CoM"),
])
def test_implausible_values_are_rejected_naming_the_key(tmp_path, edit, key, why):
    """Values the LQR design used to fail on deep inside (d3 = 0, mass = 1e300), and bodies no
    material makes, are refused at load with the key, the file and the range."""
    assert_names_key_and_file(tmp_path, edit(BASE), key)
    with pytest.raises(AirframeError, match=why):
        load_airframe(_write(tmp_path, edit(BASE)))


def test_an_airframe_that_cannot_hover_is_refused_with_the_speed_it_needs(tmp_path):
    w_hover = np.sqrt(0.75 * 9.81 / (2 * 1.3e-3))  # eq. 22: 2 kf w^2 = m_tot g
    with pytest.raises(AirframeError) as e:
        load_airframe(_write(tmp_path, BASE.replace("w_max = 90.0", "w_max = 30.0")))
    msg = str(e.value)
    assert "key 'rotor.w_max': rotor.w_max = 30 rad/s cannot hover: hover needs 53.2 rad/s" in msg
    assert f"{w_hover * np.sqrt(AUTHORITY_MARGIN):.1f} rad/s" in msg and "\n" not in msg
    with pytest.raises(AirframeError, match="thrust-to-weight ratio of 1.27"):  # flies, but with no margin
        load_airframe(_write(tmp_path, BASE.replace("w_max = 90.0", "w_max = 60.0")))
    # The margin's edge: thrust-to-weight (w_max / w_hover)^2 = AUTHORITY_MARGIN.
    edge = w_hover * np.sqrt(AUTHORITY_MARGIN)
    assert load_airframe(_write(tmp_path, BASE.replace("w_max = 90.0", f"w_max = {float(edge * 1.0001)!r}")))
    with pytest.raises(AirframeError, match="rotor.w_max"):
        load_airframe(_write(tmp_path, BASE.replace("w_max = 90.0", f"w_max = {float(edge * 0.9999)!r}")))


def test_a_servo_too_weak_to_hold_the_pendulum_at_its_stop_is_refused(tmp_path):
    """The requirement is the gravity torque about the pitch hinge of s1 and the motor assembly
    held at the stop, body level: computed here from the kinematics' body positions."""
    af = load_airframe()
    q = np.zeros(8)
    q[6] = af.servo.limit_pitch
    bodies = body_chain(q, np.zeros(8), af)
    hinge = np.array([0.0, 0.0, af.geometry.d3])  # the pitch hinge: body y axis through (0, 0, d3)
    hold = sum(np.cross(b.pos_w - hinge, [0.0, 0.0, -b.mass * af.environment.g])[1] for b in bodies[2:])
    assert hold == pytest.approx(0.1408, abs=1e-4)
    need = AUTHORITY_MARGIN * abs(hold)
    with pytest.raises(AirframeError) as e:
        load_airframe(_write(tmp_path, BASE.replace("tau_max = 0.5 ", f"tau_max = {float(need * 0.999)!r} ")))
    assert "key 'servo.tau_max'" in str(e.value) and "pitch stop (30 deg) takes 0.141 N m" in str(e.value)
    assert load_airframe(_write(tmp_path, BASE.replace("tau_max = 0.5 ", f"tau_max = {float(need * 1.001)!r} ")))
