"""How the physics is compiled: Numba's ``njit`` with an on-disk cache and no fast-math.

Every physics function that the simulator and the environments call per car is written once,
on plain Python floats, and decorated with :func:`njit`. Numba compiles it to machine code the
first time it is called (a few seconds per entry point, paid once per machine: the result is cached
in ``__pycache__`` next to the source, or under ``NUMBA_CACHE_DIR`` when that is set). Fast-math
stays off, so the compiled code performs the same IEEE operations in the same order as the source.

With ``NUMBA_DISABLE_JIT=1`` in the environment the same functions run as ordinary Python: slow,
but steppable in a debugger and measurable by coverage; ``tests/test_kernel.py`` checks that both
modes agree.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from typing import Any, TypeVar

import numba

F = TypeVar("F", bound=Callable[..., Any])

DISABLED = os.environ.get("NUMBA_DISABLE_JIT", "0") not in ("", "0")
"""True when Numba runs the physics as plain Python (``NUMBA_DISABLE_JIT=1``)."""


def njit(fn: F) -> F:
    """Compile ``fn`` with ``numba.njit(cache=True)`` (no fast-math, bounds as in Python)."""
    return numba.njit(cache=True, nogil=True, error_model="numpy")(fn)  # type: ignore[no-any-return]


def njit_inline(fn: F) -> F:
    """:func:`njit`, inlined into its callers by Numba.

    No call, and no reference counting of array arguments, at each use: for the small kernels
    that the per-car step calls many times.
    """
    return numba.njit(cache=True, nogil=True, error_model="numpy", inline="always")(fn)  # type: ignore[no-any-return]


def njit_parallel(fn: F) -> F:
    """Compile ``fn`` with ``prange`` loops run on Numba's thread pool (``numba.set_num_threads``)."""
    return numba.njit(cache=True, nogil=True, parallel=True, error_model="numpy")(fn)  # type: ignore[no-any-return]
