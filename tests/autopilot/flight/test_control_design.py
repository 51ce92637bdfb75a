"""Linearization, controllability and the discrete LQR's closed-loop stability."""
import control
import numpy as np
import pytest

from autopilot.flight.control.design import (
    PAPER_Q,
    PAPER_R,
    ControllerConfig,
    closed_loop_eigenvalues,
    design,
    discretize,
)
from autopilot.flight.control.feedforward import feedforward_constants, feedforward_into
from coax_model.airframe import load_airframe
from coax_model.dynamics import hover_input, rigid_qdd
from coax_model.linearize import linearize, linearize_numeric, pbh_margins

AF = load_airframe()
P = AF.dynamics_params()


def test_symbolic_and_numeric_linearizations_agree():
    A, B = linearize(P)
    An, Bn = linearize_numeric(P, np.zeros(16), hover_input(AF))
    np.testing.assert_allclose(A, An, atol=1e-6 * np.abs(A).max())
    np.testing.assert_allclose(B, Bn, atol=1e-6 * np.abs(B).max())
    # also at another rest equilibrium: tilted body yaw/position do not matter (invariance)
    q0 = np.array([3.0, -2.0, 7.0, 0.0, 0.0, 1.3, 0.0, 0.0])
    A2, _ = linearize(P, q0)
    assert not np.allclose(A2, A)  # the yaw rotates the x/y gravity coupling...
    c, s = np.cos(1.3), np.sin(1.3)
    R = np.array([[c, -s], [s, c]])
    np.testing.assert_allclose(A2[8:10, 3:5], R @ A[8:10, 3:5], atol=1e-9)  # ...exactly by psi


def test_controllable_by_a_sound_test_not_by_the_naive_rank():
    A, B = linearize(P)
    assert pbh_margins(A, B).min() > 1e-8  # every mode reachable
    krylov = np.hstack([np.linalg.matrix_power(A, k) @ B for k in range(16)])
    s = np.linalg.svd(krylov, compute_uv=False)
    assert s[0] / s[-1] > 1e20  # why the plain rank test fails here
    assert np.linalg.matrix_rank(krylov) < 16


def test_paper_continuous_lqr_sampled_at_250hz_is_unstable_discrete_design_is_stable():
    A, B = linearize(P)
    Kc, _, Ec = control.lqr(A, B, np.diag(PAPER_Q), np.diag(PAPER_R))
    assert Ec.real.min() < -2000  # the fast servo poles
    Ad, Bd = discretize(A, B, 1 / 250)
    assert np.abs(np.linalg.eigvals(Ad - Bd @ Kc)).max() > 5  # ~9.3
    plain = design(AF, ControllerConfig(integral=False, rotor_lag=False))
    assert np.abs(closed_loop_eigenvalues(plain, 0)).max() == pytest.approx(0.9968, abs=5e-4)


def test_stability_with_and_without_one_sample_of_delay():
    d0 = design(AF)  # default: rotor lag + integral action
    assert np.abs(closed_loop_eigenvalues(d0, 0)).max() < 1.0
    e = closed_loop_eigenvalues(d0, 1)
    worst = e[np.argmax(np.abs(e))]
    assert np.abs(worst) > 1.0  # a design for no delay goes unstable with one sample...
    assert abs(np.angle(worst)) * 250 / (2 * np.pi) == pytest.approx(41, abs=3)  # ...a ~41 Hz servo mode
    d1 = design(AF, ControllerConfig(delay_samples=1))
    assert np.abs(closed_loop_eigenvalues(d1, 1)).max() < 1.0  # designing for it restores stability


def test_weights_are_validated():
    from autopilot.flight.control.design import LqrWeights
    with pytest.raises(ValueError):
        design(AF, ControllerConfig(weights=LqrWeights(q=PAPER_Q[:12])))  # the paper's 12 weights
    with pytest.raises(ValueError):
        design(AF, ControllerConfig(weights=LqrWeights(r=(4.0, 4.0, 0.0, 2.0))))


@pytest.mark.parametrize("acc, yaw", [((0.0, 0.0, 0.0), 0.0), ((0.8, -0.5, 0.3), 0.0), ((-1.2, 0.4, -0.6), 1.1)])
def test_feedforward_is_the_accelerating_equilibrium(acc, yaw):
    """At constant acceleration the reference state and input accelerate the model exactly so."""
    A, B = linearize(P)
    c, S, H = feedforward_constants(AF, A, B)
    derivs = np.zeros((5, 3))
    derivs[0] = [1.0, 2.0, 3.0]
    derivs[2] = acc
    q, qd, u = np.zeros(8), np.zeros(8), np.zeros(4)
    feedforward_into(derivs, np.array([yaw, 0.0, 0.0]), c, S, H, True, q, qd, u, np.zeros((4, 3)))
    assert q[6] == 0.0 and q[7] == 0.0 and u[0] == 0.0 and u[1] == 0.0  # servos centred
    qdd = rigid_qdd(q, np.zeros(8), u, P)
    np.testing.assert_allclose(qdd[:3], acc, atol=1e-12)
    np.testing.assert_allclose(qdd[3:], 0.0, atol=1e-12)
    assert q[5] == yaw


def _plant_rates_at_the_feedforward(velocity_w, feedforward_airframe):
    """The aerodynamic plant's nu_dot = [v_B', omega_B', hinge accelerations] at the state and
    input the feedforward of ``feedforward_airframe`` gives for a constant velocity in still air."""
    from sitl.plant import _NU, Plant, PlantOptions
    A, B = linearize(P)
    c, S, H = feedforward_constants(feedforward_airframe, A, B)
    derivs = np.zeros((5, 3))
    derivs[0], derivs[1] = [0.0, 0.0, 5.0], velocity_w
    q, qd, u = np.zeros(8), np.zeros(8), np.zeros(4)
    feedforward_into(derivs, np.array([0.3, 0.0, 0.0]), c, S, H, True, q, qd, u, np.zeros((4, 3)))
    X = np.concatenate([q, qd, u[2:]])
    return Plant(AF, PlantOptions(ideal_actuators=True, ground=False), X)._rates(u)[_NU:_NU + 8]


@pytest.mark.parametrize("velocity_w", [(1.0, 0.0, 0.0), (0.0, 1.5, 0.0), (1.0, -1.0, -0.5)])
def test_the_feedforward_carries_the_drag_and_h_force_at_constant_velocity(velocity_w):
    """With the airframe's aerodynamics the feedforward's tilt and hinge pre-deflection hold a
    constant velocity: the plant barely accelerates (the rest is the linearization's error at
    hinge angles of about 4 deg); without them the hinges are thrown at tens of rad/s^2."""
    from coax_model.airframe import Aero
    rates = _plant_rates_at_the_feedforward(velocity_w, AF)
    assert np.abs(rates[:3]).max() < 0.07  # m/s^2
    assert np.abs(rates[3:6]).max() < 0.07  # rad/s^2
    assert np.abs(rates[6:]).max() < 0.7  # rad/s^2
    without = _plant_rates_at_the_feedforward(velocity_w, AF.replace(aero=Aero()))
    assert np.abs(without[6:]).max() > 10.0


def test_the_feedforward_solves_the_thrust_lost_climbing_into_the_rotor_speeds():
    """Climbing at 1 m/s the rotors lose k_z w v_n each; the feedforward's speeds make it up exactly."""
    from coax_model.airframe import Aero
    assert np.abs(_plant_rates_at_the_feedforward((0.0, 0.0, 1.0), AF)).max() < 1e-9
    without = _plant_rates_at_the_feedforward((0.0, 0.0, 1.0), AF.replace(aero=Aero()))
    assert without[2] < -0.8  # m/s^2: 2 k_z w0 (1 m/s) / m


@pytest.mark.parametrize("bandwidth_hz, damping", [(0.7, 1.6), (0.4, 1.0), (1.2, 0.8)])
def test_the_bandwidth_weights_give_a_double_integrator_that_frequency_and_damping(bandwidth_hz, damping):
    """horizontal_weights against control.lqr on x'' = g tilt with the attitude weight on the tilt."""
    from autopilot.flight.control.design import horizontal_weights
    g, q_att = 9.81, 150.0
    q_pos, q_vel = horizontal_weights(bandwidth_hz, q_att, g, damping)
    K, _, _ = control.lqr(np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([[0.0], [g]]), np.diag([q_pos, q_vel]),
                          np.array([[q_att]]))
    poles = np.linalg.eigvals(np.array([[0.0, 1.0], [0.0, 0.0]]) - np.array([[0.0], [g]]) @ K)
    _, two_zeta_w, w2 = np.poly(poles).real  # s^2 + 2 zeta w s + w^2
    w = 2 * np.pi * bandwidth_hz
    assert w2 == pytest.approx(w**2, rel=1e-9) and two_zeta_w == pytest.approx(2 * damping * w, rel=1e-9)


def test_the_paper_preset_is_the_earlier_design_and_the_default_is_calmer():
    """--controller paper: the paper's Q and R with the integral weights 20 and no bandwidth
    knob, the gain the earlier default had; the default's horizontal poles are better damped."""
    from autopilot.flight.control.design import PAPER_Q_INT, LqrWeights, preset, state_weights
    paper = preset("paper")
    assert paper.xy_bandwidth_hz == 0 and paper.xy_filter_tau_s == 0
    earlier = ControllerConfig(weights=LqrWeights(q=PAPER_Q, q_int=PAPER_Q_INT), xy_bandwidth_hz=0.0)
    assert state_weights(paper, 9.81) == PAPER_Q
    np.testing.assert_array_equal(design(AF, paper).K, design(AF, earlier).K)

    def swinging_below_1_2_hz(cfg: ControllerConfig) -> list[float]:
        """Frequencies (Hz) of the closed loop's modes below 1.2 Hz with damping under 0.6."""
        s = np.log(closed_loop_eigenvalues(design(AF, cfg), 0).astype(complex)) * cfg.rate_hz
        return sorted(abs(x) / (2 * np.pi) for x in s if abs(x) < 2 * np.pi * 1.2 and -x.real / abs(x) < 0.6
                      and x.imag > 0 and abs(x) > 2 * np.pi * 0.3)
    assert [round(f, 2) for f in swinging_below_1_2_hz(paper)] == [0.79, 0.82]  # the 1 Hz wobble (0.78 drag-free)
    assert swinging_below_1_2_hz(preset("default")) == []
