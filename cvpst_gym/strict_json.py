"""Strict JSON (RFC 8259) for every file and ``--json`` output: no ``NaN``, no ``Infinity``.

Python's :func:`json.dumps` writes ``NaN`` and ``Infinity`` by default, which most JSON readers
(JavaScript's ``JSON.parse``, jq, Go, serde) refuse. :func:`dumps` turns every non-finite float
into ``null``; where the caller names a reason for a key, a sibling ``<key>_reason`` says why the
value is missing (``"time_to_target_s": null, "time_to_target_s_reason": "target not reached"``).
NumPy scalars and arrays become Python numbers and lists, tuples become lists.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from typing import Any

import numpy as np

__all__ = ["dumps", "to_strict"]


def _nonfinite(x: Any) -> bool:
    return isinstance(x, float | np.floating) and not math.isfinite(float(x))


def to_strict(obj: Any, reasons: Mapping[str, str] | None = None) -> Any:
    """``obj`` with non-finite floats as ``None`` and NumPy values as Python ones.

    Args:
        obj: Nested dicts, lists, tuples, numbers, strings, NumPy scalars or arrays.
        reasons: Key → reason text. A dict entry under such a key whose value is a non-finite
            number gets a sibling ``<key>_reason`` with the text.

    Returns:
        A structure :func:`json.dumps` writes with ``allow_nan=False``.
    """
    reasons = reasons or {}
    if isinstance(obj, Mapping):
        out: dict[str, Any] = {}
        for key, value in obj.items():
            out[key] = to_strict(value, reasons)
            if key in reasons and _nonfinite(value):
                out[f"{key}_reason"] = reasons[key]
        return out
    if isinstance(obj, list | tuple):
        return [to_strict(v, reasons) for v in obj]
    if isinstance(obj, np.ndarray):
        return to_strict(obj.tolist(), reasons)
    if isinstance(obj, np.generic):
        obj = obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def dumps(obj: Any, reasons: Mapping[str, str] | None = None, indent: int | None = 2) -> str:
    """Strict JSON text of ``obj`` (see :func:`to_strict` for ``reasons``)."""
    return json.dumps(to_strict(obj, reasons), indent=indent, allow_nan=False)
