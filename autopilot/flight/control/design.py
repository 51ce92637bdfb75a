"""Discrete LQR design about hover for the sampled loop the vehicle really has.

Design model (all discrete at the controller rate, zero-order hold):
  z = [dX (16: dq, dqd), dw (2: rotor speeds), i (3: integral of the position error),
       u_prev (4, only with ``delay_samples = 1``)]
The rotor speeds follow the commands through a first-order lag (the airframe's mean of the
up/down time constants), as the simulated actuators do. With one sample of delay the command
computed at step k acts during step k+1, so the previous command is a state.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import control
import numpy as np
from scipy.linalg import expm

from autopilot.parameters import configured, define, param, param_tuple, param_values
from coax_model.aero import hover_aero_damping
from coax_model.airframe import Airframe, check_authority
from coax_model.dynamics import hover_input, mass_matrix_at
from coax_model.linearize import linearize

# The paper's weights (12 listed for 16 states): position, attitude, servo angles, then rates.
PAPER_Q = (200.0, 200.0, 50.0, 5.0, 5.0, 2.0, 10.0, 10.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0)
PAPER_R = (4.0, 4.0, 2.0, 2.0)
# Our default differs from the paper's (docs/control.md, "Designed for the estimate"): roll and
# pitch weights 150 instead of 5, x and y integral weights 100 instead of 20, and the horizontal
# position and velocity weights follow COAX_XY_BW.
DEFAULT_ATTITUDE_WEIGHT = 150.0
DEFAULT_Q = PAPER_Q[:3] + (DEFAULT_ATTITUDE_WEIGHT, DEFAULT_ATTITUDE_WEIGHT) + PAPER_Q[5:]
PAPER_Q_INT = (20.0, 20.0, 20.0)  # ours (the paper has no integral action): the earlier default
DEFAULT_Q_INT = (100.0, 100.0, 20.0)
XY_DAMPING = 1.6  # damping ratio of the nominal horizontal loop COAX_XY_BW places
PARAM_GROUP = "Coax LQR"
_WEIGHT_MAX = 1e6
_BY_BANDWIDTH = " (ignored while COAX_XY_BW > 0: the bandwidth sets it)"
# q's states: parameter suffix, what it is, its unit
_Q_STATES = (("X", "x position", "m"), ("Y", "y position", "m"), ("Z", "z position", "m"),
             ("PHI", "roll phi", "rad"), ("THE", "pitch theta", "rad"), ("PSI", "yaw psi", "rad"),
             ("THP", "servo pitch theta_p", "rad"), ("THR", "servo roll theta_r", "rad"))
_HORIZONTAL = ("X", "Y")  # the states whose position and rate weights COAX_XY_BW sets
_X, _Y, _PHI, _THE, _DX, _DY = 0, 1, 3, 4, 8, 9  # their indices in q


def _weights(defaults: tuple[float, ...], lo: float, *states: tuple[str, str, str, str]) -> Any:
    """A weight per state (parameter name, what it weighs, the state's unit, a note), in the
    field's order."""
    return param_tuple(*(define(name, w, lo, _WEIGHT_MAX, f"1/{unit}^2" if unit.isalpha() else f"1/({unit})^2",
                                f"LQR weight on the {what}{note}", group=PARAM_GROUP)
                         for (name, what, unit, note), w in zip(states, defaults, strict=True)))


@dataclass(frozen=True)
class LqrWeights:
    """Diagonal weights, each a parameter (COAX_LQR_*). q: 16 states [x y z phi theta psi
    theta_p theta_r, their rates] (SI); r: inputs [tau_p, tau_r, w1, w2]; q_int: integral of
    x, y, z error (m s)^-2; q_rotor: rotor-speed states (rad/s)^-2."""
    q: tuple[float, ...] = _weights(
        DEFAULT_Q, 0.0,
        *((f"COAX_LQR_Q_{s}", what, unit, _BY_BANDWIDTH if s in _HORIZONTAL else "") for s, what, unit in _Q_STATES),
        *((f"COAX_LQR_Q_D{s}", f"rate of {what}", f"{unit}/s", _BY_BANDWIDTH if s in _HORIZONTAL else "")
          for s, what, unit in _Q_STATES))
    r: tuple[float, ...] = _weights(
        PAPER_R, 1e-6, ("COAX_LQR_R_TP", "servo torque tau_p", "N m", ""),
        ("COAX_LQR_R_TR", "servo torque tau_r", "N m", ""), ("COAX_LQR_R_W1", "rotor speed command 1", "rad/s", ""),
        ("COAX_LQR_R_W2", "rotor speed command 2", "rad/s", ""))
    q_int: tuple[float, float, float] = _weights(
        DEFAULT_Q_INT, 0.0, *((f"COAX_LQR_I_{a}", f"integral of the {a.lower()} position error", "m s", "")
                                   for a in "XYZ"))
    q_rotor: tuple[float, float] = _weights(
        (1e-4, 1e-4), 0.0, *((f"COAX_LQR_W_{i}", f"rotor {i} speed state", "rad/s", "") for i in (1, 2)))


@dataclass(frozen=True)
class ControllerConfig:
    """The controller's design; the weights and the two switches are parameters (COAX_*), a
    change of which redesigns it (``autopilot.app.compose``)."""
    rate_hz: float = 250.0  # controller rate = sensor rate, Hz
    weights: LqrWeights = field(default_factory=LqrWeights)
    delay_samples: int = 0  # command latency of the loop, in controller samples (0 or 1)
    integral: bool = param("COAX_INT_EN", True, 0, 1, "", "integral action on position (LQI): on (1) or off (0)",
                           group=PARAM_GROUP)
    feedforward: bool = param("COAX_FF_EN", True, 0, 1, "",
                              "accelerating-equilibrium + jerk + snap feedforward: on (1) or off (0)",
                              group=PARAM_GROUP)
    xy_bandwidth_hz: float = param(
        "COAX_XY_BW", 0.7, 0.0, 5.0, "Hz",
        "nominal bandwidth of the horizontal position loop: the LQR weights on x, y and their rates are those "
        "that give a double integrator, tilted through the roll and pitch weights, this natural frequency at "
        "damping 1.6 (XY_DAMPING; lower: less attitude jitter from the EKF's position noise, more drift under a push); "
        "0: the weights COAX_LQR_Q_X, _Y, _DX, _DY as set (the paper's design)", group=PARAM_GROUP)
    xy_filter_tau_s: float = param(
        "COAX_XY_TAU", 0.9, 0.0, 10.0, "s",
        "EKF flights: time constant of the complementary filter on the horizontal position the controller "
        "sees (predicted with the EKF's velocity, pulled towards the EKF's position); 0: the EKF's position "
        "as it is. Not used on the true state", group=PARAM_GROUP)
    integral_limit_m_s: float = 2.0  # anti-windup clamp on each integrator state, m s
    rotor_lag: bool = True  # design for (and model) the first-order rotor lag


# Controller presets (``--controller``): parameter values over the defaults. ``paper``: the
# paper's weights (Q, R as docs/control.md reads them) and no position filter.
CONTROLLER_PRESETS: dict[str, dict[str, float]] = {
    "default": {},
    "paper": {"COAX_LQR_Q_PHI": PAPER_Q[_PHI], "COAX_LQR_Q_THE": PAPER_Q[_THE], "COAX_XY_BW": 0.0,
              "COAX_XY_TAU": 0.0,
              "COAX_LQR_I_X": PAPER_Q_INT[0], "COAX_LQR_I_Y": PAPER_Q_INT[1]},
}


def preset(name: str, base: ControllerConfig | None = None) -> ControllerConfig:
    """``base`` (default: the defaults) with the parameters of CONTROLLER_PRESETS[name] set."""
    base = base if base is not None else ControllerConfig()
    return configured(base, {**param_values(base), **CONTROLLER_PRESETS[name]})


def horizontal_weights(bandwidth_hz: float, attitude_weight: float, g: float,
                       damping: float = XY_DAMPING) -> tuple[float, float]:
    """(position weight 1/m^2, velocity weight (m/s)^-2) of one horizontal axis for a nominal
    loop bandwidth: a double integrator x'' = g * tilt with cost q_pos x^2 + q_vel v^2 +
    attitude_weight tilt^2 (input weight r = attitude_weight / g^2 on the acceleration) has the
    LQR gain [sqrt(q_pos / r), sqrt(q_vel / r + 2 sqrt(q_pos / r))], i.e. closed-loop natural
    frequency w = (q_pos / r)^(1/4) and damping zeta with q_vel = r w^2 (4 zeta^2 - 2)
    (zeta >= 1/sqrt(2)). The full model's horizontal poles lie near it (docs/control.md)."""
    r = attitude_weight / g**2
    w = 2.0 * math.pi * bandwidth_hz
    return r * w**4, r * w**2 * (4.0 * damping**2 - 2.0)


def state_weights(config: ControllerConfig, g: float) -> tuple[float, ...]:
    """The 16 plant-state weights the design uses: ``weights.q``, with the horizontal position
    and velocity weights from COAX_XY_BW when it is > 0 (``horizontal_weights``; x tilts
    through pitch, y through roll)."""
    q = list(config.weights.q)
    if config.xy_bandwidth_hz > 0 and len(q) == 16:
        q[_X], q[_DX] = horizontal_weights(config.xy_bandwidth_hz, q[_THE], g)
        q[_Y], q[_DY] = horizontal_weights(config.xy_bandwidth_hz, q[_PHI], g)
    return tuple(q)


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
    # the aerodynamic damping about hover (zero without [aero]): rows and columns of the rates
    A[8:16, 8:16] += np.linalg.solve(mass_matrix_at(np.zeros(8), params), hover_aero_damping(airframe))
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


def weight_matrices(config: ControllerConfig, n_z: int, g: float) -> tuple[np.ndarray, np.ndarray]:
    """Diagonal (Q, R) of the design model's n_z states (g: gravity, m/s^2, for COAX_XY_BW)."""
    w = config.weights
    if len(w.q) != 16 or len(w.r) != 4:
        raise ValueError("LQR weights need 16 state weights and 4 input weights")
    if min(w.q) < 0 or min(w.r) <= 0 or min(w.q_int) < 0 or min(w.q_rotor) < 0:
        raise ValueError("LQR weights must be non-negative (input weights positive)")
    if not (math.isfinite(config.xy_bandwidth_hz) and config.xy_bandwidth_hz >= 0):
        raise ValueError(f"COAX_XY_BW must be a non-negative number of Hz (got {config.xy_bandwidth_hz!r})")
    diag = (list(state_weights(config, g)) + (list(w.q_rotor) if config.rotor_lag else [])
            + (list(w.q_int) if config.integral else []))
    diag += [0.0] * (n_z - len(diag))  # delayed-command states carry no weight of their own
    return np.diag(diag), np.diag(w.r)


def design(airframe: Airframe, config: ControllerConfig = ControllerConfig()) -> LqrDesign:
    """Discrete LQR (``control.dlqr``) on the augmented ZOH model. Called at start-up and when
    weights or the airframe change, never per step. Refuses (ValueError, one line) an airframe
    whose actuators cannot hold it (``check_authority``: the hover input lies inside the
    limits with the loader's margin; an airframe built in code never met the loader), a
    controller rate that is not a positive number, and a design the Riccati solver fails on."""
    if not (math.isfinite(config.rate_hz) and config.rate_hz > 0):
        raise ValueError(f"controller rate must be a positive number of Hz (got {config.rate_hz!r})")
    check_authority(airframe)
    A, B, u0, Ad, Bd, tau = design_model(airframe, config)
    Qm, Rm = weight_matrices(config, Ad.shape[0], airframe.environment.g)
    try:
        K, _, _ = control.dlqr(Ad, Bd, Qm, Rm)
    except np.linalg.LinAlgError as e:
        raise ValueError(f"LQR design for airframe {airframe.name!r} ({airframe.source}) at "
                         f"{config.rate_hz:g} Hz failed: {e}") from None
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
