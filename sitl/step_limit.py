"""The largest fixed RK4 step at which the plant's stiffest mode stays stable (docs/model.md).

RK4 damps a linear mode z' = lambda z per step h only where |1 + hl + (hl)^2/2 + (hl)^3/6 +
(hl)^4/24| <= 1 (hl = h lambda). That region holds the left half-disc |hl| <= RK4_RADIUS (its
boundary comes closest, 2.62, near 120 deg; 2.83 on the imaginary axis, 2.79 on the negative
real axis), so h <= RK4_RADIUS / |lambda| for every mode is stable. The modes are the eigenvalues
of the plant's Jacobian (central differences of ``Plant.derivative``) where normal use makes them
stiffest: resting on the feet with both hinges just past their stops (contact springs and
dampers, the friction law's slip regime, the stops' springs and dampers, the rotor lag) and
hovering clear of the ground with the hinges past their stops (thrust stiffens the hinges).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from coax_cli.command import InputError
from coax_model.dynamics import hover_input
from sitl.plant import N_X, STATE_NAMES, Plant

RK4_RADIUS = 2.6
_PAST_STOP = 1e-3  # rad beyond each stop
_HOVER_HEIGHT = 10.0  # m: clear of the ground


@dataclass(frozen=True)
class StepLimit:
    dt_max: float  # the largest stable step, s
    rate: float  # |lambda| of the stiffest mode, 1/s
    where: str  # the configuration it was found in


def rk4_step_limit(plant: Plant) -> StepLimit:
    """The step limit of a plant's airframe and options (its own state is left as it was)."""
    af, X0 = plant.airframe, plant.state.copy()
    hinges = [STATE_NAMES.index("theta_p"), STATE_NAMES.index("theta_r")]
    stops = [af.servo.limit_pitch + _PAST_STOP, af.servo.limit_roll + _PAST_STOP]
    u_hover = hover_input(af)
    configs = []
    if plant.options.ground:
        X = np.zeros(N_X)
        X[2], X[hinges] = af.rest_height, stops
        configs.append(("resting on its feet with the hinges at their stops", X, np.zeros(4)))
    X = np.zeros(N_X)
    X[2], X[hinges], X[16:18] = _HOVER_HEIGHT, stops, u_hover[2:]
    configs.append(("hovering with the hinges at their stops", X, u_hover))
    rate, where = max((float(np.max(np.abs(np.linalg.eigvals(_jacobian(plant, X, u))))), name)
                      for name, X, u in configs)
    plant.set_state(X0)
    return StepLimit(RK4_RADIUS / rate, rate, where)


def _jacobian(plant: Plant, X0: np.ndarray, cmd: np.ndarray) -> np.ndarray:
    """d(dX/dt)/dX of the Euler state at X0 under cmd, by central differences."""
    J = np.empty((N_X, N_X))
    for i in range(N_X):
        h = 1e-7 * max(1.0, abs(X0[i]))
        sides = []
        for sign in (1.0, -1.0):
            X = X0.copy()
            X[i] += sign * h
            plant.set_state(X)
            sides.append(plant.derivative(cmd))
        J[:, i] = (sides[0] - sides[1]) / (2 * h)
    return J


def check_step(plant: Plant) -> None:
    """The plant's step is a positive number no larger than RK4's stability limit for its
    airframe (``rk4_step_limit``); InputError naming --dt, or physics.rate_hz when the step
    is the airframe's."""
    af, dt = plant.airframe, plant.dt
    given = (f"--dt {dt!r} s" if plant.options.dt is not None else
             f"{af.source}: key 'physics.rate_hz': {af.physics.rate_hz:g} Hz (a {dt * 1e3:g} ms step)")
    if not (math.isfinite(dt) and dt > 0):
        raise InputError(f"{given}: the step must be a positive number of seconds")
    limit = rk4_step_limit(plant)
    if dt > limit.dt_max:
        raise InputError(f"{given}: RK4 is unstable above {limit.dt_max * 1e3:.3g} ms for this airframe: its "
                         f"stiffest mode, |lambda| = {limit.rate:.0f}/s {limit.where}, needs "
                         f"|lambda dt| <= {RK4_RADIUS:g}")
