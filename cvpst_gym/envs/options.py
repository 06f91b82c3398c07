"""Reset options of the environments: their keys, units and ranges, checked in one place.

``reset(options=...)`` and ``randomize={key: [low, high]}`` take the keys of :data:`OPTION_KEYS`
(the drive-cycle task: :data:`CYCLE_OPTION_KEYS`). Units are those of the key's name (km/h, %,
kg); everything inside is SI. Each value is checked by :func:`check_option`, whose error names the
key, the value and the rule.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from cvpst_gym.units import KMH_PER_MS

MAX_SPEED = 200.0 / 3.6
"""Largest target or initial speed the environments accept, m/s (200 km/h; the car tops out
near 170 km/h)."""
MAX_GRADE = 20.0
"""Grade range, ±percent (the steepest public roads)."""

OPTION_KEYS = ("initial_speed_kmh", "target_speed_kmh", "grade_percent", "payload_kg", "wind_kmh")
"""Keys accepted in ``reset(options=...)`` and in ``randomize=`` (in this order of drawing)."""
OPTION_RANGES = {  # option key → (state field, factor to SI, low, high) in the option's units
    "initial_speed_kmh": ("start_speed", 1.0 / KMH_PER_MS, 0.0, MAX_SPEED * KMH_PER_MS),
    "target_speed_kmh": ("target_speed", 1.0 / KMH_PER_MS, 0.0, MAX_SPEED * KMH_PER_MS),
    "grade_percent": ("grade", 1.0, -MAX_GRADE, MAX_GRADE),
    "payload_kg": ("payload", 1.0, 0.0, 2000.0),
    "wind_kmh": ("wind", 1.0 / KMH_PER_MS, -150.0, 150.0),
}
CYCLE_OPTION_KEYS = ("cycle", "offset_s", "grade_percent", "payload_kg", "wind_kmh")
"""Keys accepted in ``reset(options=...)`` by the drive-cycle task (``randomize=`` takes the last three)."""
ROAD_KEYS = ("grade_percent", "payload_kg", "wind_kmh")
"""The road and load keys, common to every task."""


def check_option(key: str, value: Any) -> float:
    """``value`` as a float if it is a finite number in the key's range, else ``ValueError``."""
    if isinstance(value, bool) or not isinstance(value, int | float | np.floating | np.integer):
        raise ValueError(f"{key} must be a number, got {key}={value!r}")
    value = float(value)
    _, _, lo, hi = OPTION_RANGES[key]
    if not (math.isfinite(value) and lo <= value <= hi):
        raise ValueError(f"{key} must be a finite number in [{lo:g}, {hi:g}], got {key}={value}")
    return value
