"""The project's one compile switch: ``jit(f)`` compiles f with numba (``cache=True``, no
fastmath), or returns it unchanged when ``COAX_NO_JIT=1`` (debugging, coverage); and the one
compiled finiteness test, ``all_finite``."""
from __future__ import annotations

import os
from collections.abc import Callable
from typing import TypeVar, cast

import numpy as np

F = TypeVar("F", bound=Callable)

if os.environ.get("COAX_NO_JIT") == "1":
    def jit(f: F) -> F:
        return f
else:
    from numba import njit

    def jit(f: F) -> F:
        return cast(F, njit(cache=True, fastmath=False)(f))  # a numba Dispatcher is called as f is


@jit
def all_finite(x) -> bool:
    """Every element of the array x is finite (no NaN, no +-inf); compiled, so the per-step
    checks of the flight stack and the EKF cost well under a microsecond."""
    for v in x.flat:
        if not np.isfinite(v):
            return False
    return True
