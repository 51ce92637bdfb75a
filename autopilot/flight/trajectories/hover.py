"""Hover in place."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from autopilot.flight.trajectories.flat_output import FlatSamples, TimeTrajectory, as_vec3


@dataclass(frozen=True, eq=False)
class Hover(TimeTrajectory):
    """Hold pos (3,) (m, world) at constant yaw (rad) for all t."""

    pos: ArrayLike
    yaw: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "pos", as_vec3(self.pos, "pos"))

    @property
    def duration(self) -> float:
        """Never ends: math.inf."""
        return math.inf

    @property
    def tracking_start(self) -> float:
        """Tracked from t = 0."""
        return 0.0

    def sample(self, ts: ArrayLike) -> FlatSamples:
        """References at the times ts (s), shape (n,): pos with zero derivatives."""
        derivs = np.zeros((len(np.asarray(ts)), 5, 3))
        derivs[:, 0] = self.pos
        return FlatSamples(derivs, (self.yaw, 0.0, 0.0))
