"""Fixed-point read-out of a sensor: clamp to a signed word, round to its step."""
from __future__ import annotations

import numpy as np

from coax_model.jit import jit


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

    def noisy(self, v: np.ndarray, scale: float, normals: np.ndarray) -> np.ndarray:
        """``self(v + scale * normals)`` (a new array), compiled: the per-sample path."""
        out = np.empty(v.shape[0])
        quantise_into(v, scale, normals, self.step, float(self._lo), float(self._hi), out)
        return out


@jit
def quantise_into(v, scale, normals, step, lo, hi, out):
    """out = clip(rint((v + scale normals) / step), lo, hi) step, elementwise (Quantiser's map)."""
    for i in range(v.shape[0]):
        out[i] = min(max(np.rint((v[i] + scale * normals[i]) / step), lo), hi) * step
