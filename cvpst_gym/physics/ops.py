"""Element-wise primitives that work on Python floats *and* NumPy arrays.

The physics functions are written once, batch-first, with arithmetic operators and these few
primitives. Given arrays they run as NumPy (one value per car); given plain floats they run at
Python-float speed, which is what a single car (the simulator, a scalar env) needs: a NumPy call
on a one-element array costs about a microsecond, twenty times a float operation.
"""

from __future__ import annotations

import math

import numpy as np

_SCALARS = (float, int)
_BOOLS = (bool, np.bool_)


def is_scalar(x) -> bool:
    """True for a Python/NumPy float or int (not a 0-d or larger array)."""
    return isinstance(x, _SCALARS)


def where(cond, a, b):
    """``np.where`` for arrays; ``a if cond else b`` for a scalar condition."""
    if isinstance(cond, _BOOLS):
        return a if cond else b
    return np.where(cond, a, b)


def maximum(a, b):
    """Element-wise maximum."""
    if is_scalar(a) and is_scalar(b):
        return a if a >= b else b
    return np.maximum(a, b)


def minimum(a, b):
    """Element-wise minimum."""
    if is_scalar(a) and is_scalar(b):
        return a if a <= b else b
    return np.minimum(a, b)


def clip(x, lo, hi):
    """Element-wise clip to [lo, hi] (bounds scalars or arrays)."""
    if is_scalar(x) and is_scalar(lo) and is_scalar(hi):
        return lo if x < lo else (hi if x > hi else x)
    return np.minimum(np.maximum(x, lo), hi)


def absolute(x):
    """Element-wise absolute value."""
    return abs(x) if is_scalar(x) else np.abs(x)


def arctan(x):
    """Element-wise arctangent."""
    return math.atan(x) if is_scalar(x) else np.arctan(x)


def sin(x):
    """Element-wise sine."""
    return math.sin(x) if is_scalar(x) else np.sin(x)


def cos(x):
    """Element-wise cosine."""
    return math.cos(x) if is_scalar(x) else np.cos(x)


def isfinite(x):
    """Element-wise finiteness test."""
    return math.isfinite(x) if is_scalar(x) else np.isfinite(x)


def logical_and(a, b):
    """Element-wise and."""
    if isinstance(a, _BOOLS) and isinstance(b, _BOOLS):
        return bool(a and b)
    return np.logical_and(a, b)


def logical_or(a, b):
    """Element-wise or."""
    if isinstance(a, _BOOLS) and isinstance(b, _BOOLS):
        return bool(a or b)
    return np.logical_or(a, b)


def logical_not(a):
    """Element-wise not."""
    if isinstance(a, _BOOLS):
        return not a
    return np.logical_not(a)


def take(values: tuple, index):
    """``values[index]`` for an int index, fancy indexing for an array of indices."""
    if isinstance(index, (int, np.integer)):
        return values[int(index)]
    return np.asarray(values)[index]


def value(x):
    """Pass floats and arrays through; turn lists, tuples and 0-d-convertible input into arrays."""
    if isinstance(x, (float, int, np.ndarray)):
        return x
    return np.asarray(x, dtype=float)
