"""The main body's CoM offset (airframe ``body.com_offset``): its gravity moment on the plant
(sign, axis and size from the mass matrix), bit-identity at zero, and a hover that holds it."""
import dataclasses
import tomllib

import numpy as np
import pytest

from coax_model.airframe import DEFAULT_AIRFRAME, load_airframe, parse_airframe
from coax_model.dynamics import qv_mass_matrix
from coax_sim.runner import fly
from coax_sim.scenarios import ScenarioParams
from sitl.plant import Plant, PlantOptions

AF = load_airframe(None)
AIRBORNE = PlantOptions(ground=False)  # in free fall gravity alone turns nothing: the offset's moment does
DX = 0.005  # m, forward


def _offset(af, delta):
    return af.replace(body=dataclasses.replace(af.body, com_offset=delta))


def _body_accelerations(af, locked: bool) -> np.ndarray:
    """[omega_B', theta_p'', theta_r''] at rest, level, rotors off (rad/s^2)."""
    plant = Plant(af, AIRBORNE, np.zeros(18))
    plant.lock_hinges(locked, locked)
    return plant.derivative(np.zeros(4))[11:16]  # level and at rest: Euler-angle accelerations = omega_B'


def test_a_forward_offset_pitches_the_rigid_vehicle_nose_down_by_m_g_dx_over_its_inertia():
    """Hinges locked: one rigid body turned by the couple m_body g dx about +y (FLU: nose down),
    so theta'' = m_body g dx / I_yy of the whole vehicle about its CoM (CoMs on the body z axis
    at 0, d3 (s2), d3 + d2 (s1), d3 + d2 + d1 (motor))."""
    g = AF.geometry
    bodies = [(AF.body, 0.0), (AF.arm_s2, g.d3), (AF.arm_s1, g.d3 + g.d2), (AF.motor, g.d3 + g.d2 + g.d1)]
    m_tot = sum(b.mass for b, _ in bodies)
    z_cm = sum(b.mass * z for b, z in bodies) / m_tot
    i_yy = sum(b.inertia[1] + b.mass * (z - z_cm) ** 2 for b, z in bodies)
    want = AF.body.mass * AF.environment.g * DX / i_yy
    acc = _body_accelerations(_offset(AF, (DX, 0.0, 0.0)), locked=True)
    assert acc[1] == pytest.approx(want, rel=1e-9) and want > 0.0
    np.testing.assert_allclose(acc[[0, 2, 3, 4]], 0.0, atol=1e-12)
    # a leftward offset rolls it right-side down: about -x
    acc_y = _body_accelerations(_offset(AF, (0.0, DX, 0.0)), locked=True)
    assert acc_y[0] < 0.0 and abs(acc_y[1]) < 1e-12
    np.testing.assert_array_equal(_body_accelerations(AF, locked=True), 0.0)


def test_with_free_hinges_the_moment_drives_the_quasi_velocity_equations():
    """Free hinges: the accelerations are M^-1 Q with Q = m_body g dx on omega_y alone (M the
    quasi-velocity mass matrix): the pendulum swings back (theta_p'' < 0) as the body pitches."""
    M = np.empty((8, 8))
    qv_mass_matrix(np.zeros(2), AF.dynamics_params(), M)
    Q = np.zeros(8)
    Q[4] = AF.body.mass * AF.environment.g * DX
    want = np.linalg.solve(M, Q)
    acc = _body_accelerations(_offset(AF, (DX, 0.0, 0.0)), locked=False)
    np.testing.assert_allclose(acc, want[3:8], rtol=1e-9, atol=1e-12)
    assert acc[1] > 0.0 and acc[3] < 0.0


def test_a_zero_offset_key_flies_bit_for_bit_the_flight_without_it():
    data = tomllib.loads(DEFAULT_AIRFRAME.read_text())
    data["body"]["com_offset"] = [0.0, 0.0, 0.0]
    keyed = parse_airframe(data, "with-key")
    runs = [fly("hover", plant_airframe=af, max_time_s=1.5) for af in (AF, keyed)]
    for name in ("truth", "command", "applied"):
        np.testing.assert_array_equal(getattr(runs[0].data, name), getattr(runs[1].data, name))
    moved = fly("hover", plant_airframe=_offset(AF, (DX, 0.0, 0.0)), autopilot_airframe=AF, max_time_s=1.5)
    assert not np.array_equal(moved.data.truth, runs[0].data.truth)  # the offset is not a no-op


def test_a_hover_with_a_5_mm_forward_offset_holds_with_the_pendulum_deflected_back():
    """True-state LQR, the autopilot's model without the offset. Static balance: the thrust line
    (the vertical pendulum, from the hinge d3 sin(theta) forward of the model's body CoM) passes
    through the vehicle's CoM only if the body pitches nose down by sin(theta) = dx / d3, and the
    pendulum hangs back by theta_p = -theta to keep the rotor level."""
    params = ScenarioParams(hover_time=5.0, settle=3.0)
    r = fly("hover", params=params, plant_airframe=AF.com_shifted(DX, 0.0), autopilot_airframe=AF)
    m = r.metrics
    assert r.crash is None and m["goal_reached"], m
    assert m["max_pos_err_m"] < 0.05
    t0, t1 = r.data.tracking
    window = (r.data.t >= t0) & (r.data.t <= t1)
    theta, theta_p = r.data.truth[window, 4], r.data.truth[window, 6]
    want = np.arcsin(DX / AF.geometry.d3)
    np.testing.assert_allclose(theta, want, rtol=0.1)
    np.testing.assert_allclose(theta_p, -want, rtol=0.1)
