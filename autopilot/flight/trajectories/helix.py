"""Ascending circle (the paper's helix scenario) with smoothly ramped rates."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from autopilot.flight.trajectories.flat_output import FlatSamples, TimeTrajectory, as_vec3
from autopilot.flight.trajectories.profiles import ramped_progress


@dataclass(frozen=True, eq=False)
class Helix(TimeTrajectory):
    """Hover at start_pos, fly an ascending counter-clockwise circle, hover again.

    Angle and height are theta0 + omega * u(t) and z0 + climb_rate * u(t), with
    u = ramped_progress(t, t_start, t_end, ramp_time): the angular and climb
    rates ramp in over [t_start, t_start + ramp_time], are constant
    (omega = 2 pi / period, climb_rate) until t_end, and ramp out over
    [t_end, t_end + ramp_time]. Total angle omega * (t_end - t_start) and climb
    climb_rate * (t_end - t_start), as for a circle switched on at t_start and
    off at t_end. The position is on the circle at all times.

    Args:
        center: (3,) circle centre (m); default start_pos - [radius, 0, 0].
            The altitude comes from start_pos; center's z is ignored then.
        radius: circle radius (m).
        period: time per turn at full rate (s).
        climb_rate: vertical speed at full rate (m/s).
        turns: if given, sets t_end = t_start + turns * period (ends above start_pos).
        t_start: end of the initial hover, start of the rate ramp-in (s).
        ramp_time: duration of each rate ramp (s).
        start_pos: (3,) hover point on the circle (m); default center + [radius, 0, 0].
        yaw: constant heading (rad).
        t_end: start of the rate ramp-out (s).

    Attributes:
        theta0: angle of start_pos about center (rad, from +x).
    """

    center: ArrayLike | None = None
    radius: float = 2.0
    period: float = 20.0
    climb_rate: float = 0.1
    turns: float | None = None
    t_start: float = 15.0
    ramp_time: float = 5.0
    start_pos: ArrayLike | None = None
    yaw: float = 0.0
    t_end: float = 60.0
    theta0: float = field(init=False)

    def __post_init__(self) -> None:
        if min(self.radius, self.period, self.ramp_time) <= 0.0:
            raise ValueError("radius, period and ramp_time must be > 0")
        offset = np.array([self.radius, 0.0, 0.0])
        if self.start_pos is not None:
            start = as_vec3(self.start_pos, "start_pos")
        elif self.center is not None:
            start = as_vec3(self.center) + offset
        else:
            raise ValueError("give center and/or start_pos")
        center = as_vec3(self.center, "center") if self.center is not None else start - offset
        center[2] = start[2]
        if not math.isclose(math.hypot(*(start - center)[:2]), self.radius, rel_tol=1e-9, abs_tol=1e-9):
            raise ValueError("start_pos must lie on the circle (horizontal distance to center = radius)")
        t_end = self.t_end if self.turns is None else self.t_start + self.turns * self.period
        if t_end < self.t_start:
            raise ValueError("t_end must not precede t_start")
        theta0 = math.atan2(start[1] - center[1], start[0] - center[0])
        for name, value in (("center", center), ("start_pos", start), ("t_end", t_end), ("theta0", theta0)):
            object.__setattr__(self, name, value)

    @property
    def omega(self) -> float:
        """Full angular rate 2 pi / period (rad/s)."""
        return 2.0 * math.pi / self.period

    @property
    def duration(self) -> float:
        """End of the rate ramp-out, t_end + ramp_time (s)."""
        return self.t_end + self.ramp_time

    @property
    def tracking_start(self) -> float:
        """Start of the circle, t_start (s)."""
        return self.t_start

    def sample(self, ts: ArrayLike) -> FlatSamples:
        """References at the times ts (s), shape (n,)."""
        u = ramped_progress(ts, self.t_start, self.t_end, self.ramp_time)
        theta = self.omega * u
        theta[0] += self.theta0
        rim = self.radius * _exp_i_derivatives(theta)
        derivs = np.array([rim.real, rim.imag, self.climb_rate * u]).T  # (3, 5, n) -> (n, 5, 3)
        derivs[:, 0] += self.center
        return FlatSamples(derivs, (self.yaw, 0.0, 0.0))


def _exp_i_derivatives(theta: np.ndarray) -> np.ndarray:
    """Time derivatives 0..4 of exp(i theta(t)) from those of theta, (5, n) -> (5, n) complex.

    Leibniz on q' = i theta' q: q^(n+1) = sum_k C(n, k) w_k q^(n-k), w_k = i theta^(k+1).
    """
    w = 1j * theta[1:]
    q = np.empty(theta.shape, dtype=complex)
    q[0] = np.exp(1j * theta[0])
    for n in range(4):
        q[n + 1] = sum(math.comb(n, k) * w[k] * q[n - k] for k in range(n + 1))
    return q
