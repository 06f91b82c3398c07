"""Step-ratio gearbox: the thesis's five-speed manual and automatic (table 6-1, 6-2)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, slots=True)
class StepGearboxParams:
    """A step-ratio gearbox (ratios high to low) with per-gear mesh efficiency."""

    ratios: tuple[float, ...] = (3.875, 2.14, 1.384, 1.000, 0.694)
    """Gear ratios, first to top (thesis table 6-1)."""
    efficiencies: tuple[float, ...] = (0.9912,) * 5
    """Per-gear efficiency (thesis: one unknown ``eitagear`` for all gears; fitted to table 6-4's
    five-speed row, docs/calibration.md)."""


def pack(params: StepGearboxParams) -> np.ndarray:
    """``[n, ratios…, efficiencies…]``: the gearbox as the flat vector the kernels read."""
    return np.array([len(params.ratios), *params.ratios, *params.efficiencies], dtype=float)


def gear_ratio(gear_index, params: StepGearboxParams = StepGearboxParams()):
    """Ratio of gear ``gear_index`` (0 = first), arrays allowed."""
    if isinstance(gear_index, int | np.integer):
        return params.ratios[int(gear_index)]
    return np.asarray(params.ratios)[gear_index]


def gear_efficiency(gear_index, params: StepGearboxParams = StepGearboxParams()):
    """Efficiency of gear ``gear_index`` (0 = first), arrays allowed."""
    if isinstance(gear_index, int | np.integer):
        return params.efficiencies[int(gear_index)]
    return np.asarray(params.efficiencies)[gear_index]


def engine_speed_factor(ratio, final_drive_ratio, wheel_radius):
    """Engine rpm per km/h in a gear, ``2.6526 rtf / r`` (eq. 6-1; table 6-2)."""
    return ratio * final_drive_ratio / wheel_radius / 3.6 * 60.0 / (2.0 * np.pi)


def shift_speeds(params: StepGearboxParams, final_drive_ratio, wheel_radius, engine_max_speed):
    """Vehicle speeds (m/s) at which each gear but the top reaches ``engine_max_speed`` (rad/s)."""
    ratios = np.asarray(params.ratios[:-1])
    return engine_max_speed * wheel_radius / (ratios * final_drive_ratio)
