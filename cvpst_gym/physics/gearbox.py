"""Step-ratio gearbox: the thesis's five-speed manual and automatic (table 6-1, 6-2)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from cvpst_gym.physics.layout import G0, Tail
from cvpst_gym.physics.vectorize import FloatArray, FloatOrArray
from cvpst_gym.rules import EFFICIENCY, POSITIVE, Names, check, param, show, tuple_of

GearIndex = int | np.integer | npt.NDArray[np.integer]
"""A gear (0 = first), or an integer array of them."""


@dataclass(frozen=True, slots=True)
class StepGearboxParams:
    """A step-ratio gearbox (ratios high to low) with per-gear mesh efficiency."""

    ratios: tuple[float, ...] = param((3.875, 2.14, 1.384, 1.000, 0.694), tuple_of(POSITIVE))
    """Gear ratios, first to top (thesis table 6-1)."""
    efficiencies: tuple[float, ...] = param((0.9912,) * 5, tuple_of(EFFICIENCY))
    """Per-gear efficiency (thesis: one unknown ``eitagear`` for all gears; fitted to table 6-4's
    five-speed row, docs/calibration.md)."""

    def __post_init__(self) -> None:
        """Check every field against the rule it declares, then one efficiency per gear, ratios decreasing."""
        check(self, "gearbox", _cross_gearbox)


def _cross_gearbox(p: StepGearboxParams, n: Names) -> None:
    r = np.asarray(p.ratios, dtype=float)
    if np.any(np.diff(r) >= 0):
        raise n.error(f"{n.key('ratios')} must be strictly decreasing (first to top), got {show(list(r))}")
    if len(p.efficiencies) != len(p.ratios):
        raise n.error(
            f"{n.key('efficiencies')} must have one value per gear ({len(p.ratios)}), "
            f"got {len(p.efficiencies)}: {show(list(p.efficiencies))}"
        )


# The gearbox block of the parameter vector (:mod:`cvpst_gym.physics.layout`): the number of
# gears and where the ratio and efficiency tables start.
G_N, G_RATIOS_AT, G_EFFICIENCIES_AT = range(G0, G0 + 3)


def fill(params: StepGearboxParams, head: np.ndarray, tail: Tail) -> None:
    """Write the gearbox's block (layout ``G_*``), its ratios and efficiencies to the tail."""
    head[G_N] = len(params.ratios)
    head[G_RATIOS_AT] = tail.add(params.ratios)
    head[G_EFFICIENCIES_AT] = tail.add(params.efficiencies)


def gear_ratio(gear_index: GearIndex, params: StepGearboxParams = StepGearboxParams()) -> FloatOrArray:
    """Ratio of gear ``gear_index`` (0 = first), arrays allowed."""
    if isinstance(gear_index, int | np.integer):
        return params.ratios[int(gear_index)]
    return np.asarray(params.ratios)[gear_index]


def gear_efficiency(gear_index: GearIndex, params: StepGearboxParams = StepGearboxParams()) -> FloatOrArray:
    """Efficiency of gear ``gear_index`` (0 = first), arrays allowed."""
    if isinstance(gear_index, int | np.integer):
        return params.efficiencies[int(gear_index)]
    return np.asarray(params.efficiencies)[gear_index]


def engine_speed_factor(
    ratio: FloatOrArray, final_drive_ratio: FloatOrArray, wheel_radius: FloatOrArray
) -> FloatOrArray:
    """Engine rpm per km/h in a gear, ``2.6526 rtf / r`` (eq. 6-1; table 6-2)."""
    return ratio * final_drive_ratio / wheel_radius / 3.6 * 60.0 / (2.0 * np.pi)


def shift_speeds(
    params: StepGearboxParams, final_drive_ratio: float, wheel_radius: float, engine_max_speed: float
) -> FloatArray:
    """Vehicle speeds (m/s) at which each gear but the top reaches ``engine_max_speed`` (rad/s)."""
    ratios = np.asarray(params.ratios[:-1])
    return engine_max_speed * wheel_radius / (ratios * final_drive_ratio)
