"""Flat-output reference samples and the interfaces trajectories provide."""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import ArrayLike


@dataclass(frozen=True)
class FlatOutput:
    """Reference sample in the world frame W (x east, y north, z up; SI units).

    pos..snap: (3,) position (m) and its first four time derivatives
    (m/s, m/s^2, m/s^3, m/s^4). yaw (rad, about +z, 0 = body x along world x),
    yaw_rate (rad/s), yaw_acc (rad/s^2).
    """

    pos: np.ndarray
    vel: np.ndarray
    acc: np.ndarray
    jerk: np.ndarray
    snap: np.ndarray
    yaw: float = 0.0
    yaw_rate: float = 0.0
    yaw_acc: float = 0.0

    @classmethod
    def from_stack(cls, derivs: ArrayLike, yaw: ArrayLike = (0.0, 0.0, 0.0)) -> FlatOutput:
        """Build from a (5, 3) stack [pos, vel, acc, jerk, snap] and (yaw, yaw_rate, yaw_acc)."""
        rows = np.array(derivs, dtype=float)
        if rows.shape != (5, 3):
            raise ValueError(f"derivs must have shape (5, 3), got {rows.shape}")
        return cls(*rows, *(float(y) for y in np.asarray(yaw, dtype=float)))

    def stack(self) -> np.ndarray:
        """(5, 3) array [pos, vel, acc, jerk, snap] (a read-only view when from FlatSamples)."""
        rows = self.__dict__.get("_rows")
        return rows if rows is not None else np.stack([self.pos, self.vel, self.acc, self.jerk, self.snap])

    def yaw3(self) -> np.ndarray:
        """(3,) array [yaw, yaw_rate, yaw_acc] (a read-only view when from FlatSamples)."""
        yaw = self.__dict__.get("_yaw3")
        return yaw if yaw is not None else np.array([self.yaw, self.yaw_rate, self.yaw_acc])


@dataclass(frozen=True, init=False)
class FlatSamples:
    """n reference samples, the vectorized counterpart of FlatOutput (same frame and units).

    derivs: (n, 5, 3) [pos, vel, acc, jerk, snap] per sample (m, m/s, ..., m/s^4).
    yaw: (n, 3) [yaw, yaw_rate, yaw_acc] per sample (rad, rad/s, rad/s^2); anything
        that broadcasts to it is accepted, e.g. (yaw, 0, 0) for a constant heading.
    Both are stored as read-only arrays, so the views handed out by `at` cannot
    alter the samples.
    """

    derivs: np.ndarray
    yaw: np.ndarray

    def __init__(self, derivs: np.ndarray, yaw: ArrayLike = (0.0, 0.0, 0.0)) -> None:
        derivs = np.asarray(derivs, dtype=float).view()  # locking a view leaves the caller's array writable
        if derivs.ndim != 3 or derivs.shape[1:] != (5, 3):
            raise ValueError(f"derivs must have shape (n, 5, 3), got {derivs.shape}")
        yaw_rows = np.empty((len(derivs), 3))
        yaw_rows[:] = yaw  # a copy, broadcast from e.g. (yaw, 0, 0)
        for name, value in (("derivs", derivs), ("yaw", yaw_rows)):
            value.flags.writeable = False
            object.__setattr__(self, name, value)

    def __len__(self) -> int:
        """Number of samples n."""
        return len(self.derivs)

    def at(self, i: int) -> FlatOutput:
        """Sample i as a FlatOutput whose pos..snap are read-only views into derivs (about 1 us).

        Fills the instance dict directly: the frozen __init__ (one object.__setattr__
        per field) would double the cost, and FlatOutput has no __post_init__ to skip.
        The (5, 3) and (3,) rows are kept too, so stack() and yaw3() need no copy.
        """
        rows = self.derivs[i]
        yaw3 = self.yaw[i]
        yaw, yaw_rate, yaw_acc = yaw3.tolist()
        out = object.__new__(FlatOutput)
        out.__dict__.update(pos=rows[0], vel=rows[1], acc=rows[2], jerk=rows[3], snap=rows[4],
                            yaw=yaw, yaw_rate=yaw_rate, yaw_acc=yaw_acc, _rows=rows, _yaw3=yaw3)
        return out


class FlatOutputSource(Protocol):
    """Anything that gives the reference at any time: what a reference plan's leg must provide."""

    def update(self, t: float) -> FlatOutput:
        """Reference at time t (s); defined for any t."""


class Trajectory(FlatOutputSource, Protocol):
    """Interface of a reference trajectory (times in s, from the simulation's t = 0)."""

    @property
    def duration(self) -> float:
        """Time (s) after which the reference is stationary; math.inf if never (hover)."""

    @property
    def tracking_start(self) -> float:
        """Time (s) from which the path counts as tracked (for error metrics)."""


class TimeTrajectory(ABC):
    """Base of the trajectories that depend on time only (all but WaypointFollower).

    Subclasses implement the vectorized `sample`; `update` is its one-sample case,
    so both run the same code and return the same values.
    """

    @abstractmethod
    def sample(self, ts: ArrayLike) -> FlatSamples:
        """References at the times ts (s), shape (n,)."""

    def update(self, t: float) -> FlatOutput:
        """Reference at time t (s): sample([t]).at(0)."""
        return self.sample(np.array([t], dtype=float)).at(0)


def as_vec3(value: ArrayLike, name: str = "vector") -> np.ndarray:
    """Copy value into a float (3,) array, or raise ValueError."""
    vec = np.array(value, dtype=float)
    if vec.shape != (3,):
        raise ValueError(f"{name} must have shape (3,), got {vec.shape}")
    return vec
