"""Discrete LQR design about hover for the sampled loop the vehicle really has.

Design model (all discrete at the controller rate, zero-order hold):
  z = [dX (16: dq, dqd), dw (2: rotor speeds), i (3: integral of the position error),
       u_prev (4, only with ``delay_samples = 1``)]
The rotor speeds follow the commands through a first-order lag (the airframe's mean of the
up/down time constants), as the simulated actuators do. With one sample of delay the command
computed at step k acts during step k+1, so the previous command is a state.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import control
import numpy as np
from scipy.linalg import expm

from coax_model.airframe import Airframe
from coax_model.dynamics import hover_input
from coax_model.linearize import linearize

# The paper's weights (12 listed for 16 states): position, attitude, servo angles, then rates.
PAPER_Q = (200.0, 200.0, 50.0, 5.0, 5.0, 2.0, 10.0, 10.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0)
PAPER_R = (4.0, 4.0, 2.0, 2.0)


@dataclass(frozen=True)
class LqrWeights:
    """Diagonal weights. q: 16 states [x y z phi theta psi theta_p theta_r, their rates] (SI);
    r: inputs [tau_p, tau_r, w1, w2]; q_int: integral of x, y, z error (m s)^-2;
    q_rotor: rotor-speed states (rad/s)^-2."""
    q: tuple[float, ...] = PAPER_Q
    r: tuple[float, ...] = PAPER_R
    q_int: tuple[float, float, float] = (20.0, 20.0, 20.0)
    q_rotor: tuple[float, float] = (1e-4, 1e-4)


@dataclass(frozen=True)
class ControllerConfig:
    rate_hz: float = 250.0  # controller rate = sensor rate, Hz
    weights: LqrWeights = field(default_factory=LqrWeights)
    delay_samples: int = 0  # command latency of the loop, in controller samples (0 or 1)
    integral: bool = True  # integral action on position (LQI)
    feedforward: bool = True  # accelerating-equilibrium + jerk + snap feedforward
    integral_limit_m_s: float = 2.0  # anti-windup clamp on each integrator state, m s
    rotor_lag: bool = True  # design for (and model) the first-order rotor lag


@dataclass(frozen=True)
class LqrDesign:
    K: np.ndarray  # (4, n_z) gain, u = u_ref - K z
    Ad: np.ndarray  # (n_z, n_z) discrete design model
    Bd: np.ndarray  # (n_z, 4)
    A: np.ndarray  # (16, 16) continuous rigid-body linearization at hover
    B: np.ndarray  # (16, 4)
    u0: np.ndarray  # hover input [0, 0, w0, w0]
    dt: float  # s
    tau_rotor: float  # rotor lag of the design model, s (0: none)
    n_int: int  # integrator states (0 or 3)
    delay_samples: int

    @property
    def n_plant(self) -> int:
        """Plant (+ rotor-speed) states of the design model: 16, or 18 with the rotor lag."""
        return 18 if self.tau_rotor > 0 else 16


def discretize(A: np.ndarray, B: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Zero-order-hold discretization via the block matrix exponential."""
    n, m = B.shape
    blk = np.zeros((n + m, n + m))
    blk[:n, :n] = A
    blk[:n, n:] = B
    E = expm(blk * dt)
    return E[:n, :n], E[:n, n:]


def actuator_model(A: np.ndarray, B: np.ndarray, tau: float) -> tuple[np.ndarray, np.ndarray]:
    """Append two rotor-speed states w_dot = (w_cmd - w) / tau to (A, B); inputs unchanged."""
    Aa = np.zeros((18, 18))
    Ba = np.zeros((18, 4))
    Aa[:16, :16] = A
    Ba[:16, :2] = B[:, :2]
    Aa[:16, 16:] = B[:, 2:]
    Aa[16:, 16:] = -np.eye(2) / tau
    Ba[16:, 2:] = np.eye(2) / tau
    return Aa, Ba


def design_model(airframe: Airframe, config: ControllerConfig):
    """(A, B, u0, Ad, Bd, tau) of the augmented discrete design model."""
    params = airframe.dynamics_params()
    u0 = hover_input(airframe)
    A, B = linearize(params, np.zeros(8), u0)
    tau = 0.5 * (airframe.rotor.tau_up + airframe.rotor.tau_down) if config.rotor_lag else 0.0
    dt = 1.0 / config.rate_hz
    Ad, Bd = discretize(*(actuator_model(A, B, tau) if tau > 0 else (A, B)), dt)
    if config.integral:
        n = Ad.shape[0]
        Ai = np.eye(n + 3)
        Ai[:n, :n] = Ad
        Ai[n:, :3] = dt * np.eye(3)  # i_{k+1} = i_k + dt * position error_k
        Ad, Bd = Ai, np.vstack([Bd, np.zeros((3, 4))])
    if config.delay_samples == 1:
        n = Ad.shape[0]
        Ax = np.zeros((n + 4, n + 4))
        Ax[:n, :n] = Ad
        Ax[:n, n:] = Bd
        Ad, Bd = Ax, np.vstack([np.zeros((n, 4)), np.eye(4)])
    elif config.delay_samples != 0:
        raise ValueError("delay_samples must be 0 or 1")
    return A, B, u0, Ad, Bd, tau


def weight_matrices(config: ControllerConfig, n_z: int) -> tuple[np.ndarray, np.ndarray]:
    w = config.weights
    if len(w.q) != 16 or len(w.r) != 4:
        raise ValueError("LQR weights need 16 state weights and 4 input weights")
    if min(w.q) < 0 or min(w.r) <= 0 or min(w.q_int) < 0 or min(w.q_rotor) < 0:
        raise ValueError("LQR weights must be non-negative (input weights positive)")
    diag = list(w.q) + (list(w.q_rotor) if config.rotor_lag else []) + (list(w.q_int) if config.integral else [])
    diag += [0.0] * (n_z - len(diag))  # delayed-command states carry no weight of their own
    return np.diag(diag), np.diag(w.r)


def design(airframe: Airframe, config: ControllerConfig = ControllerConfig()) -> LqrDesign:
    """Discrete LQR (``control.dlqr``) on the augmented ZOH model. Called at start-up and when
    weights or the airframe change, never per step."""
    A, B, u0, Ad, Bd, tau = design_model(airframe, config)
    Qm, Rm = weight_matrices(config, Ad.shape[0])
    K, _, _ = control.dlqr(Ad, Bd, Qm, Rm)
    return LqrDesign(np.asarray(K), Ad, Bd, A, B, u0, 1.0 / config.rate_hz, tau,
                     3 if config.integral else 0, config.delay_samples)


def closed_loop_eigenvalues(design_: LqrDesign, loop_delay: int) -> np.ndarray:
    """Eigenvalues of the sampled loop when the real loop has ``loop_delay`` samples of latency.

    The controller's gain is applied to its own design state; if the real loop has more delay
    than designed for, the missing command memory is part of the plant.
    """
    n = design_.n_plant + design_.n_int
    Ad, Bd = design_.Ad[:n, :n], design_.Bd[:n]
    if design_.delay_samples == 1:  # design model carries u_prev: take plant part of it
        Bd = design_.Ad[:n, n:n + 4]
    K = design_.K
    if loop_delay == 0 and design_.delay_samples == 0:
        return np.linalg.eigvals(Ad - Bd @ K)
    # Loop with one sample of delay: state [z, u_prev], u_prev' = -K [z, (u_prev)].
    Kz = K[:, :n]
    Ku = K[:, n:] if design_.delay_samples == 1 else np.zeros((4, 4))
    top = np.hstack([Ad, Bd])
    bottom = np.hstack([-Kz, -Ku])
    if loop_delay == 1:
        return np.linalg.eigvals(np.vstack([top, bottom]))
    raise ValueError("loop_delay must be 0 or 1 (a delay-1 design needs a delay-1 loop)")
