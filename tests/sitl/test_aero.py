"""The truth plant's aerodynamic forces (the airframe's ``[aero]``, ``Plant.air_velocity_w``):
terminal velocity, the drag's force in wind, the H-force on the hinges through the hub's
Jacobian, dissipation in still air, and that zero coefficients take the plant's old path."""
import dataclasses

import numpy as np
import pytest

from coax_model.airframe import Aero, Environment, load_airframe
from coax_model.dynamics import hover_input, qv_mass_matrix
from coax_model.kinematics import momentum, rot_x, rot_y, rotation_zyx
from sitl.plant import _NU, Plant, PlantOptions

AF = load_airframe()
FREE = PlantOptions(ideal_actuators=True, ground=False)
NO_STOPS = dataclasses.replace(AF.servo, limit_pitch=1e3, limit_roll=1e3)  # the hinges swing freely
AERO = Aero(body_cd_area=(0.02, 0.03, 0.05), rotor_drag=3e-3, induced_k_z=6e-3)
RHO = AF.environment.air_density
W0 = float(hover_input(AF)[2])  # hover rotor speed, rad/s


def _hub_b(af, theta_p: float, theta_r: float) -> np.ndarray:
    """The rotor hub (disc centre) in B from the body CoM, m, from the chain of docs/model.md."""
    g = af.geometry
    R1 = rot_y(theta_p)
    return (np.array([0.0, 0.0, g.d3]) + R1 @ np.array([0.0, 0.0, g.d2])
            + R1 @ rot_x(theta_r) @ np.array([0.0, 0.0, g.d1 + af.contact.rotor_height]))


def _hub_w(af, q) -> np.ndarray:
    return q[:3] + rotation_zyx(*q[3:6]) @ _hub_b(af, q[6], q[7])


def _aero_forces(plant: Plant, cmd) -> np.ndarray:
    """The aerodynamic generalized force Qt (8,) in the kernel: Mt (nu_dot - nu_dot without it)."""
    with_aero = plant._rates(cmd)[_NU:_NU + 8]
    plain = Plant(plant.airframe.replace(aero=Aero()), plant.options, plant.state)
    without = plain._rates(cmd)[_NU:_NU + 8]
    M = np.empty((8, 8))
    qv_mass_matrix(plant._z[7:9], plant.params, M)
    return M @ (with_aero - without)


def _tumbling() -> np.ndarray:
    X0 = np.zeros(18)
    X0[:8] = [0.3, -0.2, 1.0, 0.2, -0.1, 0.5, 0.15, -0.1]
    X0[8:16] = [1.2, -0.8, 0.9, 0.8, -0.6, 0.5, 1.5, -2.0]
    X0[16:] = [W0, W0]
    return X0


def test_a_body_dropped_in_still_air_reaches_the_terminal_velocity():
    af = AF.replace(aero=Aero(body_cd_area=(0.0, 0.0, 0.4)))
    X0 = np.zeros(18)
    X0[2] = 100.0
    plant = Plant(af, FREE, X0)
    plant.step(np.zeros(4), 6000)  # 6 s, 12 time constants v_t / g
    v_t = np.sqrt(2 * af.total_mass * af.environment.g / (RHO * 0.4))  # 4.9 m/s
    assert plant.qd[2] == pytest.approx(-v_t, rel=1e-2)
    assert np.max(np.abs(plant.qd[:2])) < 1e-9  # level and straight down


def test_in_hover_in_steady_wind_the_vehicle_accelerates_downwind_at_the_drag_over_the_mass():
    X0 = np.zeros(18)
    X0[2] = 2.0
    X0[5] = 0.4  # yawed: the body axes are not W's
    X0[16:] = [W0, W0]
    plant = Plant(AF.replace(aero=AERO), FREE, X0)
    wind = np.array([4.0, -3.0, 0.0])  # 5 m/s of air moving east-south-east (W is ENU)
    plant.air_velocity_w = wind
    plant.step(hover_input(AF), 1)  # the first 1 ms
    # expected, independently: airspeed -wind at the body CoM and at the hub (at rest, level disc)
    v_b = rotation_zyx(0.0, 0.0, 0.4).T @ -wind
    body = -0.5 * RHO * np.asarray(AERO.body_cd_area) * np.linalg.norm(v_b) * v_b
    rotor = AERO.rotor_drag * 2 * W0 * wind  # the H-force of both rotors, in-plane (horizontal)
    force = rotation_zyx(0.0, 0.0, 0.4) @ body + rotor
    P, _ = momentum(plant.q, plant.qd, AF)
    np.testing.assert_allclose(P / (AF.total_mass * plant.t), force / AF.total_mass, rtol=2e-3,
                               atol=2e-3 * np.linalg.norm(force) / AF.total_mass)
    assert force @ wind > 0.0  # downwind


@pytest.mark.parametrize("air", [[5.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
def test_the_rotor_forces_act_at_the_hub_through_its_jacobian(air):
    # a tumbling state (hinges deflected, every rate non-zero): the kernel's generalized force is
    # J' F with F from the hub's airspeed, both computed here from the hub's position alone
    af = AF.replace(aero=Aero(rotor_drag=AERO.rotor_drag, induced_k_z=AERO.induced_k_z))
    plant = Plant(af, FREE, _tumbling())
    plant.air_velocity_w = air
    X = plant.state.copy()
    q, qd = X[:8], X[8:16]
    R = rotation_zyx(*q[3:6])
    eps = 1e-6
    v_hub = (_hub_w(af, q + eps * qd) - _hub_w(af, q - eps * qd)) / (2 * eps)  # W, m/s
    s = q[6:8]
    dl = [(_hub_b(af, *(s + eps * e)) - _hub_b(af, *(s - eps * e))) / (2 * eps) for e in np.eye(2)]
    n = rot_y(s[0]) @ rot_x(s[1]) @ np.array([0.0, 0.0, 1.0])  # disc normal, B
    v_a = R.T @ (v_hub - np.asarray(air))
    v_n = v_a @ n
    w = 2 * W0
    F = -af.aero.rotor_drag * w * (v_a - v_n * n) - af.aero.induced_k_z * w * v_n * n  # B
    l = _hub_b(af, *s)
    expected = np.concatenate([F, np.cross(l, F), [dl[0] @ F, dl[1] @ F]])
    Q = _aero_forces(plant, hover_input(AF))
    np.testing.assert_allclose(Q, expected, rtol=0.0, atol=1e-7 * np.max(np.abs(expected)))
    assert abs(Q[6]) > 1e-3 and abs(Q[7]) > 1e-3  # both hinges are loaded


def test_wind_swings_the_pendulum_downwind():
    X0 = np.zeros(18)
    X0[2] = 2.0
    X0[16:] = [W0, W0]
    plant = Plant(AF.replace(aero=AERO), FREE, X0)
    still = plant.derivative(hover_input(AF))[14:16]
    plant.air_velocity_w = [0.0, 5.0, 0.0]  # north = body y (left): the roll hinge takes it
    windy = plant.derivative(hover_input(AF))[14:16]
    np.testing.assert_allclose(still, 0.0, atol=1e-9)
    assert abs(windy[0]) < 1e-9
    # the H-force pushes the hub towards +y, above the hinge: a negative roll (Rx's y -> -sin)
    assert windy[1] < -10.0


def test_in_still_air_the_drag_only_removes_energy():
    # coasting: no gravity, no ground, no stops, no thrust (kf off), equal rotor speeds (no yaw
    # torque): the drag is the only force; dE/dt = -F . v over body CoM and hub, never positive
    af = AF.replace(environment=Environment(g=0.0), servo=NO_STOPS, aero=AERO)
    af = af.replace(rotor=dataclasses.replace(af.rotor, kf=0.0))
    plant = Plant(af, FREE, _tumbling())
    cmd = np.array([0.0, 0.0, W0, W0])
    E = [plant.energy()]
    for _ in range(400):
        plant.step(cmd, 5)
        E.append(plant.energy())
    assert np.all(np.diff(E) < 0.0)
    assert E[-1] < 0.9 * E[0]
    # the rate at the start: a second-order difference against the power of the forces
    plant, h = Plant(af, FREE, _tumbling()), 1e-4
    Q = _aero_forces(plant, cmd)
    nu = plant._z[_NU:_NU + 8].copy()
    e = [plant.energy()]
    for _ in range(2):
        plant.step(cmd, 1, dt=h)
        e.append(plant.energy())
    rate = (-3 * e[0] + 4 * e[1] - e[2]) / (2 * h)
    assert rate == pytest.approx(Q @ nu, rel=1e-4)
    assert Q @ nu < 0.0


def test_zero_coefficients_and_still_air_take_the_exact_old_path():
    X0 = _tumbling()
    X0[2] = 0.3  # it comes down on its feet: ground contact too
    cmd = hover_input(AF) * np.array([1, 1, 1.02, 0.98]) + np.array([0.05, -0.03, 0.0, 0.0])
    plain = Plant(AF.replace(aero=Aero()), PlantOptions(), X0)
    windy = Plant(AF.replace(aero=Aero()), PlantOptions(), X0)
    windy.air_velocity_w = [3.0, -2.0, 1.0]  # no coefficient: the air pushes nothing
    for plant in (plain, windy):
        plant.step(cmd, 800)
    assert np.array_equal(plain.state, windy.state)
    dragged = Plant(AF.replace(aero=AERO), PlantOptions(), X0)
    dragged.step(cmd, 800)
    assert not np.array_equal(plain.state, dragged.state)


@pytest.mark.parametrize("velocity", [[5.0, 0.0], [np.nan, 0.0, 0.0], [0.0, np.inf, 0.0]])
def test_an_air_velocity_is_three_finite_numbers(velocity):
    with pytest.raises(ValueError, match="3 finite numbers"):
        Plant(AF).air_velocity_w = velocity


def test_the_air_velocity_reads_back_as_set():
    plant = Plant(AF)
    np.testing.assert_array_equal(plant.air_velocity_w, np.zeros(3))
    plant.air_velocity_w = [1.0, 2.0, -0.5]
    np.testing.assert_array_equal(plant.air_velocity_w, [1.0, 2.0, -0.5])
