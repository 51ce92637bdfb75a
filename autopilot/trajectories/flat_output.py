"""Flat-output reference sample and the interface every trajectory provides."""

from __future__ import annotations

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
        """(5, 3) array [pos, vel, acc, jerk, snap]."""
        return np.stack([self.pos, self.vel, self.acc, self.jerk, self.snap])


class Trajectory(Protocol):
    """Interface of a reference trajectory (times in s, from the simulation's t = 0)."""

    @property
    def duration(self) -> float:
        """Time (s) after which the reference is stationary; math.inf if never (hover)."""

    @property
    def tracking_start(self) -> float:
        """Time (s) from which the path counts as tracked (for error metrics)."""

    def update(self, t: float) -> FlatOutput:
        """Reference at time t (s); defined for any t."""


def as_vec3(value: ArrayLike, name: str = "vector") -> np.ndarray:
    """Copy value into a float (3,) array, or raise ValueError."""
    vec = np.array(value, dtype=float)
    if vec.shape != (3,):
        raise ValueError(f"{name} must have shape (3,), got {vec.shape}")
    return vec
