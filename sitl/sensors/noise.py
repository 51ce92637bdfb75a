"""Random processes shared by the sensors: a Gauss-Markov process and a three-axis error model.

Each process draws from the numpy Generator it is given, a fixed number of draws per step
whatever its parameters (a zero sigma still draws), so presets that differ in one magnitude
keep every other sample identical for the same seed.
"""
from __future__ import annotations

import math

import numpy as np

from coax_model.airframe import NoiseModel
from coax_model.jit import jit


class GaussMarkov:
    """First-order Gauss-Markov process x' = -x/tau + w, discretised exactly.

    x[k+1] = phi x[k] + sigma sqrt(1 - phi^2) n[k], phi = exp(-dt/tau), n ~ N(0, 1): the
    steady-state std is ``sigma`` and the autocorrelation at lag s is exp(-|s|/tau). Over
    t << tau it grows like a random walk, std ~ sigma sqrt(2 t / tau). ``sigma`` may be an
    array (one value per component); ``stationary`` starts from the steady state, else at 0.
    """

    def __init__(self, sigma, tau: float, shape, rng: np.random.Generator, stationary: bool):
        self.sigma = np.broadcast_to(np.asarray(sigma, float), shape).copy()
        self.tau = float(tau)
        self._rng = rng
        start = rng.standard_normal(shape)  # drawn either way: a fixed number of draws
        self.x = self.sigma * start if stationary else np.zeros(shape)

    @classmethod
    def from_random_walk(cls, random_walk: float, tau: float, shape,
                         rng: np.random.Generator) -> GaussMarkov:
        """The process driven by white noise of density ``random_walk`` (u/s/sqrt(Hz)), from 0:
        sigma = random_walk sqrt(tau / 2) (Gazebo's bias model, Maybeck 4-114)."""
        return cls(random_walk * math.sqrt(tau / 2.0), tau, shape, rng, stationary=False)

    def step(self, dt: float) -> np.ndarray:
        """Advance by dt (s); returns the new state (a view, do not modify)."""
        phi = math.exp(-dt / self.tau)
        drive = self.sigma * math.sqrt(1.0 - phi * phi)
        self.x = phi * self.x + drive * self._rng.standard_normal(self.x.shape)
        return self.x


class TriaxialError:
    """White noise + Gauss-Markov bias + turn-on bias on a 3-vector sampled at ``rate_hz``.

    Per-sample white std = noise_density sqrt(rate_hz) (an integrating sampler over 1/rate);
    the bias starts at zero and steps by 1/rate each sample, as in Gazebo's IMU plugin.
    """

    def __init__(self, model: NoiseModel, rate_hz: float, rng: np.random.Generator):
        self._dt = 1.0 / rate_hz
        self._white = model.noise_density * math.sqrt(rate_hz)
        self._rng = rng
        self._turn_on = model.turn_on_sigma * rng.standard_normal(3)
        self._bias = GaussMarkov.from_random_walk(model.random_walk, model.bias_tau, 3, rng)
        b = self._bias  # GaussMarkov.step's coefficients for the fixed dt
        self._phi = math.exp(-self._dt / b.tau)
        self._drive = b.sigma * math.sqrt(1.0 - self._phi * self._phi)
        self._normals = np.empty(6)

    @property
    def bias(self) -> np.ndarray:
        """Current total bias (turn-on + drifting part), sensor unit."""
        return self._turn_on + self._bias.x

    def apply(self, v: np.ndarray) -> np.ndarray:
        """One sample: v plus the stepped bias and fresh white noise (a new array)."""
        n = self._normals
        self._rng.standard_normal(out=n)  # the same draws as 3 for the bias step, then 3 white
        out = np.empty(3)
        triaxial_into(v, self._bias.x, self._turn_on, self._phi, self._drive, self._white, n, out)
        return out


@jit
def triaxial_into(v, bias_x, turn_on, phi, drive, white, normals, out):
    """One TriaxialError sample, compiled: bias_x <- phi bias_x + drive normals[:3] (in place,
    GaussMarkov.step), out = v + (turn_on + bias_x) + white normals[3:]."""
    for i in range(3):
        bias_x[i] = phi * bias_x[i] + drive[i] * normals[i]
        out[i] = v[i] + (turn_on[i] + bias_x[i]) + white * normals[3 + i]
