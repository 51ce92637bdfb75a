"""Hover in place."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from .flat_output import FlatOutput, as_vec3


@dataclass(frozen=True, eq=False)
class Hover:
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

    def update(self, t: float) -> FlatOutput:
        """Reference at time t (s): pos with zero derivatives."""
        return FlatOutput.from_stack(np.vstack([self.pos, np.zeros((4, 3))]), (self.yaw, 0.0, 0.0))
