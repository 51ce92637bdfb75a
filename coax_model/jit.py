"""The project's one compile switch: ``jit(f)`` compiles f with numba (``cache=True``, no
fastmath), or returns it unchanged when ``COAX_NO_JIT=1`` (debugging, coverage)."""
from __future__ import annotations

import os
from collections.abc import Callable
from typing import TypeVar, cast

F = TypeVar("F", bound=Callable)

if os.environ.get("COAX_NO_JIT") == "1":
    def jit(f: F) -> F:
        return f
else:
    from numba import njit

    def jit(f: F) -> F:
        return cast(F, njit(cache=True, fastmath=False)(f))  # a numba Dispatcher is called as f is
