"""C4 rest-to-rest smooth step and the ramped progress built on it.

Every ramp in the package (climbs, legs, helix rate ramps) comes from
`smooth_step`, so all references are continuous up to snap. Both functions
broadcast over arrays of times and put the derivative order first.
"""

from __future__ import annotations

import numpy as np
from numpy.polynomial import Polynomial
from numpy.polynomial.polynomial import polyval
from numpy.typing import ArrayLike

# s(tau) = 126 tau^5 - 420 tau^6 + 540 tau^7 - 315 tau^8 + 70 tau^9:
# s(0) = 0, s(1) = 1, derivatives 1..4 zero at both ends.
_STEP = Polynomial([0, 0, 0, 0, 0, 126, -420, 540, -315, 70])
# Row k of the step table is S = int_0^tau s (S(1) = 1/2) for k = 0, else d^(k-1)s/dtau^(k-1):
# tau^(6 - k) times a quartic, whose coefficients (lowest power first) are column k here.
# At tau = 0 and 1 every term is a small integer or half, so the table is exact there.
_TABLE_POLYS = (_STEP.integ(), *(_STEP.deriv(k) for k in range(5)))
_QUARTICS = np.column_stack([p.coef[6 - k:] for k, p in enumerate(_TABLE_POLYS)])
# d^k/dt^k of T S(t / T) is T^(1 - k) S^(k)(t / T): exponents of T for k = 0..4.
_RAMP_POWERS = np.arange(1.0, -4.0, -1.0)

#: Peak slope max ds/dtau = s'(1/2) = 315/128.
PEAK_RATE = 315.0 / 128.0


def smooth_step(tau: ArrayLike) -> np.ndarray:
    """Rest-to-rest step s(tau) from 0 to 1 and its first four derivatives.

    Args:
        tau: normalised time(s), any shape; s = 0 for tau <= 0 and s = 1 for tau >= 1.

    Returns:
        (5, *tau.shape) array [s, ds/dtau, ..., d^4 s/dtau^4]; (5,) for a scalar tau.
    """
    return _step_table(np.asarray(tau, dtype=float))[1:]


def ramped_progress(t: ArrayLike, t_on: float, t_off: float, ramp_time: float) -> np.ndarray:
    """Integral u(t) of a unit rate that is switched smoothly on and off.

    The rate du/dt = s((t - t_on)/T) - s((t - t_off)/T) (T = ramp_time > 0,
    t_off >= t_on) rises from 0 to 1 over [t_on, t_on + T] and falls back to 0
    over [t_off, t_off + T]. u = 0 before t_on and u = t_off - t_on after
    t_off + T, so multiplying u by a rate gives the same total as switching that
    rate on at t_on and off at t_off. If t_off < t_on + T the ramps overlap and
    the rate peaks below 1.

    Args:
        t: time(s) (s), any shape.
        t_on, t_off, ramp_time: times (s).

    Returns:
        (5, *t.shape) array [u (s), du/dt (-), d^2u/dt^2 (1/s), d^3u/dt^3 (1/s^2),
        d^4u/dt^4 (1/s^3)]; (5,) for a scalar t.
    """
    t = np.asarray(t, dtype=float)
    tau = np.array([t - t_on, t - t_off]) / ramp_time  # both ramps T S(tau) at once, on and off
    table = _step_table(tau)
    table[0] += np.maximum(tau - 1.0, 0.0)  # past the ramp the rate is 1, so S grows linearly
    scale = (ramp_time**_RAMP_POWERS).reshape((5,) + (1,) * t.ndim)
    return scale * (table[:5, 0] - table[:5, 1])


def _step_table(tau: np.ndarray) -> np.ndarray:
    """[S, s, s', s'', s''', s''''] at tau clamped to [0, 1], shape (6, *tau.shape)."""
    x = np.minimum(np.maximum(tau, 0.0), 1.0)
    powers = np.cumprod(np.repeat(x[None], 6, axis=0), axis=0)[::-1]  # x^6 .. x^1
    return polyval(x, _QUARTICS) * powers
