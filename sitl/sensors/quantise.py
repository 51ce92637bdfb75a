"""Fixed-point read-out of a sensor: clamp to a signed word, round to its step."""
from __future__ import annotations

import numpy as np


class Quantiser:
    """Signed ``bits``-bit words over +-``full_scale``: step = full_scale / 2**(bits-1).

    Values round to the nearest step and saturate at [-2**(bits-1), 2**(bits-1) - 1] steps,
    like an int16 sensor register (PX4's simulator_mavlink FIFO model for accel and gyro).
    """

    def __init__(self, full_scale: float, bits: int):
        self.step = full_scale / 2 ** (bits - 1)
        self._lo, self._hi = -(2 ** (bits - 1)), 2 ** (bits - 1) - 1

    def __call__(self, v: np.ndarray) -> np.ndarray:
        return np.clip(np.rint(np.asarray(v, float) / self.step), self._lo, self._hi) * self.step
