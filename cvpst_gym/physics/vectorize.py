"""Array front-ends over the per-car kernels: one implementation, called element by element.

The physics is written once as compiled functions of plain floats (the ``*_k`` kernels). Python
callers that hold arrays (design checks, plots, the fuel map, tests) go through :func:`call`,
which broadcasts the arguments and evaluates the kernel for each element. Nothing here computes
physics; it only moves numbers in and out.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, TypeAlias

import numpy as np
import numpy.typing as npt

FloatArray: TypeAlias = npt.NDArray[np.float64]
"""A float64 array, one value per car or grid point."""
FloatOrArray: TypeAlias = float | FloatArray
"""What the array front-ends return: a float for scalar arguments, else a float64 array."""


def _is_number(x: Any) -> bool:
    return isinstance(x, float | int | np.floating | np.integer) and not isinstance(x, bool)


def call(kernel: Callable[..., float], params: np.ndarray | None, *args: Any) -> FloatOrArray:
    """``kernel(params, *args)`` for floats; element-wise over the broadcast arrays otherwise.

    Args:
        kernel: A kernel taking ``(params, float, ...)`` (or ``(float, ...)`` when ``params`` is
            None) and returning a float.
        params: The flat parameter vector the kernel reads, or None.
        *args: Floats or arrays (broadcast against each other).

    Returns:
        A float when every argument is a Python or NumPy scalar, else a float64 array of the
        broadcast shape.
    """
    head = () if params is None else (params,)
    if all(_is_number(a) for a in args):
        return float(kernel(*head, *(float(a) for a in args)))
    arrays = np.broadcast_arrays(*(np.asarray(a, dtype=np.float64) for a in args))
    flat = [a.reshape(-1) for a in arrays]
    out = np.empty(flat[0].size if flat else 1)
    for i in range(out.size):
        out[i] = kernel(*head, *(float(a[i]) for a in flat))
    return out.reshape(arrays[0].shape if arrays else ())
