"""The wind at the vehicle: steady, a height profile, Dryden turbulence and 1-cosine gusts
(docs/model.md "Wind"). Configured in NED (the CLI's ``--wind N,E,D``, PX4 SIH's convention: the
air's velocity, ``5,0,0`` is air moving north, pushing the vehicle north); ``WindField`` gives it
in the plant's frame W (z up, x east, y north) through ``coax_model.frames``.

``WindConfig`` is what a flight asks for (frozen, its ``settings()`` go into metrics.json);
``WindField`` is its state for one flight: the turbulence's shaping filters, stepped once per
call at the period ``dt`` and driven by their own numpy Generator, so that turning the wind on
draws no number from the sensors' streams. An impulse (ArduPilot's SIM_SHOVE) is a force, not
wind: ``sitl.disturbance.Push`` (``coax-sim fly --push``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.linalg import block_diag, expm, solve_continuous_lyapunov

from coax_model.airframe import TURBULENCE
from coax_model.frames import ned_to_enu

FT, KNOT = 0.3048, 1852.0 / 3600.0  # m, m/s
MAX_WIND_MPS = 40.0  # a steady wind or gust peak above this (per axis) is refused
W20_KNOTS = dict(zip(TURBULENCE, (15.0, 30.0, 45.0), strict=True))  # MIL-F-8785C wind at 20 ft, per severity
DRYDEN_H_MIN_FT, DRYDEN_H_MAX_FT = 10.0, 1000.0  # the low-altitude model's range (clamped)
DRYDEN_V_MIN_MPS = 1.0  # the frozen-turbulence speed's floor (RotorPy flies its filters at 1 m/s)


def _check_ned(name: str, v: tuple[float, float, float]) -> None:
    if len(v) != 3 or not all(math.isfinite(x) and abs(x) <= MAX_WIND_MPS for x in v):
        raise ValueError(f"{name} {v!r}: 3 finite numbers (N, E, D m/s), each within +-{MAX_WIND_MPS:g}")


@dataclass(frozen=True)
class SteadyWind:
    """The air's mean velocity, NED m/s (at the profile's reference height if there is one)."""
    ned_mps: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        _check_ned("wind", self.ned_mps)


@dataclass(frozen=True)
class HeightProfile:
    """Power-law shear of the steady horizontal wind: v(h) = v_ref (max(h, h_min) / h_ref)^alpha,
    h the height above home (m, W z); alpha 1/7 is the open-terrain exponent. The vertical
    component is not scaled."""
    h_ref_m: float = 10.0
    alpha: float = 1.0 / 7.0
    h_min_m: float = 0.1

    def __post_init__(self) -> None:
        if not (self.h_ref_m > 0.0 and 0.0 < self.h_min_m <= self.h_ref_m and 0.0 <= self.alpha <= 1.0):
            raise ValueError(f"height profile {self!r}: needs 0 < h_min_m <= h_ref_m and 0 <= alpha <= 1")

    def factor(self, height_m: float) -> float:
        return (max(height_m, self.h_min_m) / self.h_ref_m) ** self.alpha


@dataclass(frozen=True)
class Turbulence:
    """Dryden turbulence, MIL-F-8785C low altitude, at a fixed ``altitude_m`` (clamped to
    10..1000 ft): W20 = 15 / 30 / 45 kt, sigma_w = 0.1 W20, sigma_u = sigma_v = sigma_w /
    (0.177 + 0.000823 h)^0.4; L_w = h, L_u = L_v = h / (0.177 + 0.000823 h)^1.2 (h in ft).
    Components along the mean wind (u, horizontal; north when calm), across it (v, 90 deg
    clockwise from above) and down (w)."""
    severity: str
    altitude_m: float = DRYDEN_H_MIN_FT * FT

    def __post_init__(self) -> None:
        if self.severity not in W20_KNOTS:
            raise ValueError(f"turbulence {self.severity!r}: choose from {', '.join(W20_KNOTS)}")
        if not math.isfinite(self.altitude_m) or self.altitude_m <= 0.0:
            raise ValueError(f"turbulence altitude {self.altitude_m!r} m: must be finite and > 0")

    @property
    def _h_ft(self) -> float:
        return min(max(self.altitude_m / FT, DRYDEN_H_MIN_FT), DRYDEN_H_MAX_FT)

    @property
    def sigma_mps(self) -> tuple[float, float, float]:
        """(sigma_u, sigma_v, sigma_w), m/s."""
        w = 0.1 * W20_KNOTS[self.severity] * KNOT
        uv = w / (0.177 + 0.000823 * self._h_ft) ** 0.4
        return uv, uv, w

    @property
    def length_m(self) -> tuple[float, float, float]:
        """(L_u, L_v, L_w), m."""
        h = self._h_ft
        uv = h / (0.177 + 0.000823 * h) ** 1.2
        return uv * FT, uv * FT, h * FT


@dataclass(frozen=True)
class Gust:
    """A discrete 1-cosine gust: v(t) = peak/2 (1 - cos(2 pi (t - start_s) / duration_s)) inside
    [start_s, start_s + duration_s), else 0 (NED m/s; its peak at mid-duration)."""
    start_s: float
    duration_s: float
    peak_ned_mps: tuple[float, float, float]

    def __post_init__(self) -> None:
        if not math.isfinite(self.start_s) or self.start_s < 0.0:
            raise ValueError(f"gust start {self.start_s!r} s: must be finite and >= 0")
        if not math.isfinite(self.duration_s) or self.duration_s <= 0.0:
            raise ValueError(f"gust duration {self.duration_s!r} s: must be finite and > 0")
        _check_ned("gust peak", self.peak_ned_mps)

    def velocity_ned(self, t: float) -> np.ndarray:
        s = (t - self.start_s) / self.duration_s
        if not 0.0 <= s < 1.0:
            return np.zeros(3)
        return 0.5 * (1.0 - math.cos(2.0 * math.pi * s)) * np.asarray(self.peak_ned_mps, dtype=float)


@dataclass(frozen=True)
class WindConfig:
    """What a flight's wind is made of (each part optional; the default is still air)."""
    steady: SteadyWind = SteadyWind()
    profile: HeightProfile | None = None
    turbulence: Turbulence | None = None
    gusts: tuple[Gust, ...] = field(default_factory=tuple)

    def settings(self) -> dict[str, Any]:
        """The settings as metrics.json has them (key "wind")."""
        out: dict[str, Any] = {"ned_mps": list(self.steady.ned_mps)}
        if self.profile is not None:
            out["profile"] = {"h_ref_m": self.profile.h_ref_m, "alpha": self.profile.alpha,
                              "h_min_m": self.profile.h_min_m}
        if self.turbulence is not None:
            out["turbulence"] = self.turbulence.severity
        if self.gusts:
            out["gusts"] = [{"start_s": g.start_s, "duration_s": g.duration_s, "peak_ned_mps": list(g.peak_ned_mps)}
                            for g in self.gusts]
        return out


class Dryden:
    """The three shaping filters of ``Turbulence`` as one linear system, discretised exactly at
    ``dt`` (s) with the frozen-turbulence speed V (m/s; T = L / V per axis):
    H_u = sigma_u sqrt(2 T_u / pi) / (1 + T_u s), H_v,w = sigma sqrt(T / pi) (1 + sqrt(3) T s) /
    (1 + T s)^2, driven by white noise of intensity pi (so that each output's variance is
    sigma^2). The state starts from its stationary distribution; ``step`` draws 5 normals."""

    def __init__(self, turbulence: Turbulence, speed_mps: float, dt: float, rng: np.random.Generator):
        V = max(speed_mps, DRYDEN_V_MIN_MPS)
        (su, sv, sw), (lu, lv, lw) = turbulence.sigma_mps, turbulence.length_m
        self.time_constants_s = (lu / V, lv / V, lw / V)
        blocks = [_first_order(su, lu / V), _second_order(sv, lv / V), _second_order(sw, lw / V)]
        A = block_diag(*(b[0] for b in blocks))
        B = block_diag(*(b[1] for b in blocks))
        self._C = block_diag(*(b[2] for b in blocks))
        n = A.shape[0]
        M = expm(np.block([[-A, math.pi * B @ B.T], [np.zeros((n, n)), A.T]]) * dt)  # Van Loan
        self._phi = M[n:, n:].T
        self._L = np.linalg.cholesky(self._phi @ M[:n, n:])
        P = solve_continuous_lyapunov(A, -math.pi * B @ B.T)
        self._rng = rng
        self._x = np.linalg.cholesky(P) @ rng.standard_normal(n)

    def step(self) -> np.ndarray:
        """Advance one dt; (u, v, w) m/s."""
        self._x = self._phi @ self._x + self._L @ self._rng.standard_normal(len(self._x))
        return self._C @ self._x


def _first_order(sigma: float, T: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    return np.array([[-1.0 / T]]), np.array([[1.0]]), np.array([[sigma * math.sqrt(2.0 * T / math.pi) / T]])


def _second_order(sigma: float, T: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    k = sigma * math.sqrt(T / math.pi)
    return (np.array([[0.0, 1.0], [-1.0 / T**2, -2.0 / T]]), np.array([[0.0], [1.0]]),
            np.array([[k / T**2, k * math.sqrt(3.0) / T]]))


class WindField:
    """One flight's wind: ``velocity_ned(t, height_m)`` or ``velocity_w(t, position_w)``, called
    at successive times t (s; the turbulence advances one ``dt`` per call)."""

    def __init__(self, config: WindConfig, dt: float, rng: np.random.Generator):
        self.config = config
        self._steady = np.asarray(config.steady.ned_mps, dtype=float)
        self._dryden: Dryden | None = None
        if config.turbulence is not None:
            horizontal = self._steady_at(config.turbulence.altitude_m)[:2]
            speed = float(np.hypot(*horizontal))
            heading = math.atan2(horizontal[1], horizontal[0]) if speed > 0.0 else 0.0
            c, s = math.cos(heading), math.sin(heading)
            self._axes = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])  # columns u, v, w in NED
            self._dryden = Dryden(config.turbulence, speed, dt, rng)

    def set_steady_ned(self, ned_mps: np.ndarray) -> None:
        """A new steady wind (NED m/s) from the next call; the turbulence and gusts go on (the
        turbulence's axes and scales stay those of the wind it started with)."""
        self._steady = np.asarray(ned_mps, dtype=float).copy()

    @property
    def steady_ned(self) -> np.ndarray:
        """The steady wind now (NED m/s, at the profile's reference height)."""
        return self._steady.copy()

    def _steady_at(self, height_m: float) -> np.ndarray:
        p = self.config.profile
        if p is None:
            return self._steady
        f = p.factor(height_m)
        return np.array([self._steady[0] * f, self._steady[1] * f, self._steady[2]])

    def velocity_ned(self, t: float, height_m: float) -> np.ndarray:
        """The air's velocity (NED m/s) at sim time t (s) and height_m above home."""
        v = self._steady_at(height_m).copy()
        if self._dryden is not None:
            v += self._axes @ self._dryden.step()
        for g in self.config.gusts:
            v += g.velocity_ned(t)
        return v

    def velocity_w(self, t: float, position_w: np.ndarray) -> np.ndarray:
        """The air's velocity in W (z up, m/s) at sim time t (s) and position_w (m, W)."""
        return ned_to_enu(self.velocity_ned(t, float(position_w[2])))


def _triple(spec: str, flag: str, example: str) -> tuple[float, float, float]:
    parts = spec.split(",")
    try:
        if len(parts) != 3:
            raise ValueError
        n, e, d = (float(p) for p in parts)
    except ValueError:
        raise ValueError(f"{flag} {spec!r}: expected N,E,D (m/s, NED), e.g. {example}") from None
    return n, e, d


def parse_wind(spec: str) -> SteadyWind:
    """``N,E,D`` (m/s, NED: the air's velocity) as a SteadyWind; ValueError naming the spec."""
    v = _triple(spec, "--wind", "5,0,0 (air moving north at 5 m/s)")
    try:
        return SteadyWind(v)
    except ValueError as e:
        raise ValueError(f"--wind {spec!r}: {e}") from None


def parse_gust(spec: str) -> Gust:
    """``T,DUR,N,E,D`` (start s, duration s, peak NED m/s) as a Gust; ValueError naming the spec."""
    parts = spec.split(",")
    try:
        if len(parts) != 5:
            raise ValueError
        t0, dur, n, e, d = (float(p) for p in parts)
    except ValueError:
        raise ValueError(f"--gust {spec!r}: expected T,DUR,N,E,D (start s, duration s, peak N,E,D m/s), "
                         "e.g. 10,2,0,4,0") from None
    try:
        return Gust(t0, dur, (n, e, d))
    except ValueError as e:
        raise ValueError(f"--gust {spec!r}: {e}") from None
