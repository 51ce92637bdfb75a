"""The reference plan: which reference trajectory is active when.

A plan is a list of legs (t_from, trajectory); at time t the last leg with t_from <= t gives
the reference. Every trajectory holds its end state, so consecutive legs that start where
the previous one rests join smoothly. With a step ``dt``, time-only legs are evaluated in
chunks on the grid k * dt (``Sampled``: the same values as ``update``, ~50x cheaper).

Mode changes replace the plan from the current reference on: ``stop`` brings a moving
reference smoothly to rest first (``Blend``), so no leg ever steps the reference.
"""
from __future__ import annotations

import bisect
import math
from dataclasses import dataclass, field
from math import factorial

import numpy as np
from numpy.typing import ArrayLike

from autopilot.flight.trajectories import (
    FlatOutput,
    FlatOutputSource,
    FlatSamples,
    Hover,
    Sampled,
    Segment,
    TimeTrajectory,
)
from coax_model.frames import wrap_pi

BRAKE_MIN_S = 1.0  # shortest stop or turn in place, s
TURN_RATE = 0.5  # mean yaw rate of a turn in place, rad/s
AT_REST = 1e-9  # |derivative| below which a reference counts as at rest (SI)

# Blend polynomial p(tau) = sum c_k tau^k, k = 0..9: the start fixes c_0..c_4; the end conditions
# on c_5..c_9 are rows of d^i/dtau^i tau^k at tau = 1, i.e. k! / (k - i)!.
_K = np.arange(10)
_END = np.array([[factorial(k) / factorial(k - i) if k >= i else 0.0 for k in _K] for i in range(6)])


@dataclass(frozen=True, eq=False)
class Blend(TimeTrajectory):
    """From any reference state ``start`` (W) at t0 to rest after ``duration`` s, then hold.

    Each of x, y, z, yaw is a 9th-order polynomial in tau = (t - t0) / duration that matches the
    start's derivatives up to snap (yaw: up to yaw_acc, higher ones 0) and ends with derivatives
    1..4 zero, so the reference stays C4. The end is ``pos`` / ``yaw`` if given, else free (a
    stop: the 5th derivative is zero there too).
    """

    start: FlatOutput
    t0: float
    duration: float
    pos: ArrayLike | None = None
    yaw: float | None = None
    coef: np.ndarray = field(init=False, repr=False)  # (10, 4) per column x, y, z, yaw

    def __post_init__(self) -> None:
        if self.duration <= 0.0:
            raise ValueError("duration must be > 0")
        T = self.duration
        d0 = np.zeros((5, 4))
        d0[:, :3] = self.start.stack()
        d0[:3, 3] = self.start.yaw3()
        c = np.zeros((10, 4))
        c[:5] = d0 * (T ** _K[:5] / [factorial(k) for k in range(5)])[:, None]
        end = np.full(4, np.nan)
        if self.pos is not None:
            end[:3] = self.pos
        if self.yaw is not None:
            end[3] = self.yaw
        for j in range(4):
            fixed = math.isfinite(end[j])
            A = _END[[1, 2, 3, 4, 0 if fixed else 5]]
            rhs = np.array([0.0, 0.0, 0.0, 0.0, end[j] if fixed else 0.0])
            c[5:, j] = np.linalg.solve(A[:, 5:], rhs - A[:, :5] @ c[:5, j])
        object.__setattr__(self, "coef", c)

    @property
    def t_end(self) -> float:
        return self.t0 + self.duration

    @property
    def end(self) -> tuple[np.ndarray, float]:
        """Where it comes to rest: position (m, W) and yaw (rad)."""
        p = self.coef.sum(axis=0)
        return p[:3].copy(), float(p[3])

    def sample(self, ts: ArrayLike) -> FlatSamples:
        """References at the times ts (s), shape (n,)."""
        tau = np.clip((np.asarray(ts, dtype=float) - self.t0) / self.duration, 0.0, 1.0)
        out = np.zeros((len(tau), 5, 4))
        for i in range(5):  # d^i p / dt^i = sum_k k! / (k - i)! c_k tau^(k - i) / T^i
            w = _END[i, i:] / self.duration**i
            out[:, i] = (tau[:, None] ** (_K[i:] - i)) @ (w[:, None] * self.coef[i:])
        return FlatSamples(out[:, :, :3], out[:, :3, 3])


def at_rest(ref: FlatOutput) -> bool:
    """All derivatives of the reference (position and yaw) are zero."""
    return bool(np.all(np.abs(ref.stack()[1:]) < AT_REST) and abs(ref.yaw_rate) < AT_REST
                and abs(ref.yaw_acc) < AT_REST)


def brake_time(ref: FlatOutput, accel: float) -> float:
    """Duration (s) of a gentle stop from ref at about ``accel`` (m/s^2)."""
    v, a = float(np.linalg.norm(ref.vel)), float(np.linalg.norm(ref.acc))
    return max(BRAKE_MIN_S, 2.5 * v / accel, 2.5 * math.sqrt(a / accel), 2.5 * abs(ref.yaw_rate) / TURN_RATE)


class ReferencePlan:
    """The active reference (W z-up, SI) built from a list of legs."""

    def __init__(self, legs: list[tuple[float, FlatOutputSource]] | None = None, dt: float | None = None):
        self.dt = dt
        self._starts: list[float] = []
        self._legs: list[FlatOutputSource] = []
        self._sampled: list[Sampled | None] = []
        for t_from, traj in legs or []:
            self.append(t_from, traj)

    def append(self, t_from: float, traj: FlatOutputSource) -> None:
        """Add a leg from t_from (s) on; legs must be appended in time order."""
        if self._starts and t_from < self._starts[-1]:
            raise ValueError("legs must be appended in time order")
        self._starts.append(float(t_from))
        self._legs.append(traj)
        sampled = Sampled(traj, self.dt) if self.dt is not None and isinstance(traj, TimeTrajectory) else None
        self._sampled.append(sampled)

    def truncate(self, t: float) -> None:
        """Drop the legs that start after t (before a new leg takes over at t)."""
        i = bisect.bisect_right(self._starts, t)
        del self._starts[i:], self._legs[i:], self._sampled[i:]

    def _index(self, t: float) -> int:
        i = bisect.bisect_right(self._starts, t) - 1
        if i < 0:
            raise ValueError(f"no leg active at t = {t}")
        return i

    def reference(self, t: float) -> FlatOutput:
        i = self._index(t)
        sampled = self._sampled[i]
        if sampled is not None:
            k = round(t / sampled.dt)
            if abs(sampled.time(k) - t) < 1e-9:  # on the grid (k * dt and k / rate may differ in the last bit)
                return sampled.at(k)
        return self._legs[i].update(t)

    def replace(self, t: float, traj: FlatOutputSource) -> None:
        """Fly traj from t on (it must start at the reference at t)."""
        self.truncate(t)
        self.append(t, traj)

    def stop(self, t: float, accel: float = 0.5) -> tuple[float, np.ndarray, float]:
        """Replace the plan from t on by a smooth stop of the current reference (a hover if it
        is at rest); returns when (s) and where (m, W; yaw rad) it rests."""
        here = self.reference(t)
        if at_rest(here):
            pos, yaw = here.pos.copy(), here.yaw
            self.replace(t, Hover(pos, yaw))
            return t, pos, yaw
        brake = Blend(here, t, brake_time(here, accel))
        self.replace(t, brake)
        return (brake.t_end, *brake.end)

    def go(self, t: float, p1: ArrayLike, speed_xy: float, speed_up: float, speed_down: float,
           accel: float = 0.5, yaw1: float | None = None) -> tuple[float, np.ndarray]:
        """Stop, then fly straight to p1 (m, W; a NaN component: where the stop ends) at most at
        the horizontal and vertical speeds (m/s), turning to yaw1 (rad, the short way; None
        keeps the heading) on the way, or in place if p1 is where it stops. Returns when (s)
        and where (m, W) the reference arrives."""
        t0, p0, yaw0 = self.stop(t, accel)
        p1 = np.where(np.isnan(p1), p0, np.asarray(p1, dtype=float))
        yaw1 = yaw0 if yaw1 is None else yaw0 + wrap_pi(yaw1 - yaw0)
        d = p1 - p0
        length, horiz, vert = float(np.linalg.norm(d)), float(np.linalg.norm(d[:2])), abs(float(d[2]))
        leg: Blend | Segment
        if length < 1e-6:
            if abs(yaw1 - yaw0) < 1e-9:
                return t0, p0
            leg = Blend(Hover(p0, yaw0).update(t0), t0, max(BRAKE_MIN_S, 2.5 * abs(yaw1 - yaw0) / TURN_RATE),
                        p0, yaw1)
        else:
            v_z = speed_up if d[2] > 0 else speed_down
            speed = min(speed_xy * length / horiz if horiz > 0 else math.inf,
                        v_z * length / vert if vert > 0 else math.inf)
            leg = Segment(p0, p1, t0, speed, accel, yaw0, yaw1)
        self.append(t0, leg)
        return leg.t_end, p0 if length < 1e-6 else p1

    def land(self, t: float, ground_z: float, speed: float, accel: float = 0.5) -> Segment:
        """Replace the plan from t on by a stop and a vertical descent to ground_z (m, W)."""
        t0, p0, yaw0 = self.stop(t, accel)
        seg = Segment(p0, [p0[0], p0[1], ground_z], t0, speed, accel, yaw0=yaw0)
        self.append(t0, seg)
        return seg

    def hold(self, t: float, pos: np.ndarray, yaw: float) -> None:
        """Replace the plan from t on by a hover at pos."""
        self.truncate(t)
        self.append(t, Hover(pos, yaw))


class SetpointTracker:
    """A smooth reference (W, SI) that follows step-wise setpoints (offboard), stepped in time.

    Per axis a chain of integrators position -> snap driven by its 5th derivative, critically
    damped at ``bandwidth`` (rad/s) about the target: the position (its error limited so that
    the approach speed stays below the speed limits; velocity and acceleration act as
    feedforward), else the velocity, else the acceleration. Yaw: a 3rd-order chain to the
    heading. It starts from any reference state, so it never steps the reference; the position
    to snap stay continuous. ``update(t)`` integrates from the last call to t (forward Euler,
    steps <= dt) and must see non-decreasing times.
    """

    def __init__(self, start: FlatOutput, t0: float, dt: float, bandwidth: float = 2.0):
        self._x = np.array(start.stack(), dtype=float)  # (5, 3) pos .. snap
        self._yaw = np.array(start.yaw3(), dtype=float)
        self._t = t0
        self.dt, self.w = dt, bandwidth
        self.tracking_start, self.duration = t0, math.inf
        self.pos: np.ndarray | None = self._x[0].copy()
        self.vel: np.ndarray | None = None
        self.acc: np.ndarray | None = None
        self.yaw = float(self._yaw[0])
        self.limits = (1.0, 1.0, 1.0)  # horizontal, up, down speed, m/s

    def set_target(self, pos: np.ndarray | None, vel: np.ndarray | None, acc: np.ndarray | None,
                   yaw: float | None, speed_xy: float, speed_up: float, speed_down: float) -> None:
        """The setpoint (W; None: not given; all None: stop) and the speed limits (m/s)."""
        self.pos, self.vel, self.acc = pos, vel, acc
        if pos is None and vel is None and acc is None:
            self.vel = np.zeros(3)
        if yaw is not None:
            self.yaw = yaw
        self.limits = (speed_xy, speed_up, speed_down)

    def update(self, t: float) -> FlatOutput:
        n = math.ceil((t - self._t) / self.dt - 1e-9)
        if n > 0:
            h = (t - self._t) / n
            for _ in range(n):
                self._advance(h)
            self._t = t
        return FlatOutput.from_stack(self._x, self._yaw)

    def _advance(self, h: float) -> None:
        x, w = self._x, self.w
        v_ff = self.vel if self.vel is not None else np.zeros(3)
        a_ff = self.acc if self.acc is not None else np.zeros(3)
        if self.pos is not None:
            e = x[0] - self.pos
            v_xy, v_up, v_dn = self.limits
            lim = 5.0 * v_xy / w  # at the limit the chain settles at speed w * e / 5
            n = float(np.linalg.norm(e[:2]))
            if n > lim:
                e[:2] *= lim / n
            e[2] = min(max(e[2], -5.0 * v_up / w), 5.0 * v_dn / w)
            u = -(w**5 * e + 5 * w**4 * (x[1] - v_ff) + 10 * w**3 * (x[2] - a_ff) + 10 * w**2 * x[3] + 5 * w * x[4])
        elif self.vel is not None:
            u = -(w**4 * (x[1] - v_ff) + 4 * w**3 * (x[2] - a_ff) + 6 * w**2 * x[3] + 4 * w * x[4])
        else:
            u = -(w**3 * (x[2] - a_ff) + 3 * w**2 * x[3] + 3 * w * x[4])
        y = self._yaw
        e_yaw = wrap_pi(y[0] - self.yaw)
        u_yaw = -(w**3 * e_yaw + 3 * w**2 * y[1] + 3 * w * y[2])
        x[:4] += h * x[1:].copy()
        x[4] += h * u
        y[:2] += h * y[1:].copy()
        y[2] += h * u_yaw
