"""C4 rest-to-rest smooth step and the ramped progress built on it.

Every ramp in the package (climbs, legs, helix rate ramps) comes from
`smooth_step`, so all references are continuous up to snap.
"""

from __future__ import annotations

import numpy as np
from numpy.polynomial import Polynomial

# s(tau) = 126 tau^5 - 420 tau^6 + 540 tau^7 - 315 tau^8 + 70 tau^9:
# s(0) = 0, s(1) = 1, derivatives 1..4 zero at both ends.
_STEP = Polynomial([0, 0, 0, 0, 0, 126, -420, 540, -315, 70])
_STEP_DERIVS = tuple(_STEP.deriv(k) for k in range(5))
_STEP_INTEGRAL = _STEP.integ()  # int_0^tau s; equals 1/2 at tau = 1

#: Peak slope max ds/dtau = s'(1/2) = 315/128.
PEAK_RATE = 315.0 / 128.0


def smooth_step(tau: float) -> np.ndarray:
    """Rest-to-rest step s(tau) from 0 to 1 and its first four derivatives.

    Args:
        tau: normalised time; s = 0 for tau <= 0 and s = 1 for tau >= 1.

    Returns:
        (5,) array [s, ds/dtau, ..., d^4 s/dtau^4].
    """
    if tau <= 0.0:
        return np.zeros(5)
    if tau >= 1.0:
        return np.array([1.0, 0.0, 0.0, 0.0, 0.0])
    return np.array([p(tau) for p in _STEP_DERIVS])


def ramped_progress(t: float, t_on: float, t_off: float, ramp_time: float) -> np.ndarray:
    """Integral u(t) of a unit rate that is switched smoothly on and off.

    The rate du/dt = s((t - t_on)/T) - s((t - t_off)/T) (T = ramp_time > 0,
    t_off >= t_on) rises from 0 to 1 over [t_on, t_on + T] and falls back to 0
    over [t_off, t_off + T]. u = 0 before t_on and u = t_off - t_on after
    t_off + T, so multiplying u by a rate gives the same total as switching that
    rate on at t_on and off at t_off. If t_off < t_on + T the ramps overlap and
    the rate peaks below 1.

    Args:
        t, t_on, t_off, ramp_time: times (s).

    Returns:
        (5,) array [u (s), du/dt (-), d^2u/dt^2 (1/s), d^3u/dt^3 (1/s^2), d^4u/dt^4 (1/s^3)].
    """
    return _unit_ramp(t - t_on, ramp_time) - _unit_ramp(t - t_off, ramp_time)


def _unit_ramp(t: float, ramp_time: float) -> np.ndarray:
    """T * S(t/T), S = int s, and its time derivatives: the integral of a rate ramped 0 -> 1 over [0, T]."""
    tau = t / ramp_time
    if tau <= 0.0:
        integral = 0.0
    elif tau < 1.0:
        integral = float(_STEP_INTEGRAL(tau))
    else:
        integral = tau - 0.5
    rate_derivs = smooth_step(tau)[:4] / ramp_time ** np.arange(4)
    return np.concatenate(([ramp_time * integral], rate_derivs))
