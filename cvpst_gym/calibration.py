"""Calibration of the thesis's unknown parameters against table 6-4's five-speed column.

The thesis gives neither the frontal area, nor the driveline efficiencies, nor which rolling
resistance form its program used. They are fitted here to the *standard five-speed,
torque-limited* row of table 6-4 only (1.1, 2.2, 3.9, 6.3, 9.7, 14.6 s to 20 … 120 km/h), run the
way the thesis's program runs it: rigid launch (no clutch), Gillespie's mass factor, shifts at
3500 rpm. The CVPST rows are then predictions made with the same parameters.

The thesis's program (appendix A) multiplies one gear efficiency ``eitagear`` (used for every gear
of the five-speed *and* for the CVPST's step-up gears) by one final-drive efficiency ``eitaf``; only
their product is identifiable from acceleration times, so the fit sets both to the square root of
the fitted product. The fit is not unique (area and efficiency trade off, DIGEST §6); the
least-squares optimum on a grid is what ``cvpst calibrate`` reports.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from dataclasses import dataclass

import numpy as np

from cvpst_gym import schedules
from cvpst_gym.powertrain import Powertrain
from cvpst_gym.simulator import THRESHOLDS_KMH, simulate
from cvpst_gym.thesis_data import TABLE_6_4
from cvpst_gym.variants import apply_variant

ROLLING_FORMS = ("linear", "pressure", "constant")


@dataclass(frozen=True)
class CalibrationResult:
    """The fitted parameters and the residuals (model − thesis, s) at each speed of table 6-4."""

    frontal_area: float
    driveline_efficiency: float
    rolling_model: str
    times: dict[str, float]
    residuals: dict[str, float]

    @property
    def rms(self) -> float:
        """Root-mean-square residual, s."""
        return math.sqrt(sum(r * r for r in self.residuals.values()) / len(self.residuals))

    @property
    def worst(self) -> float:
        """Largest absolute residual, s."""
        return max(abs(r) for r in self.residuals.values())


def thesis_program(pt: Powertrain) -> Powertrain:
    """The powertrain run as the thesis's program runs it (the ``thesis`` variant)."""
    return apply_variant(pt, "thesis")


def with_unknowns(pt: Powertrain, area: float, eta: float, rolling: str) -> Powertrain:
    """``pt`` with the thesis's unknowns set: frontal area, driveline efficiency product, rolling form.

    ``eta`` is ``eitaf · eitagear``; each is set to ``sqrt(eta)`` (final drive, every five-speed
    gear, and the CVPST's step-up mesh).
    """
    each = math.sqrt(eta)
    return dataclasses.replace(
        pt,
        vehicle=dataclasses.replace(
            pt.vehicle, frontal_area=area, final_drive_efficiency=each, rolling_model=rolling
        ),
        gearbox=dataclasses.replace(pt.gearbox, efficiencies=(each,) * len(pt.gearbox.ratios)),
        cvpst=dataclasses.replace(pt.cvpst, step_up_efficiency=each),
    )


def five_speed_times(pt: Powertrain) -> dict[str, float]:
    """Times to table 6-4's speeds of the five-speed torque-limited run (thesis program mode)."""
    run = thesis_program(dataclasses.replace(pt, transmission="step"))
    traj = simulate(run, schedules.StepTorqueLimited(), target_speed=120.0 / 3.6, t_max=40.0)
    return {k: (v if v is not None else math.inf) for k, v in traj.times_to_speed().items()}


def residuals(pt: Powertrain) -> dict[str, float]:
    """Model − thesis times (s) for the five-speed torque-limited row."""
    times = five_speed_times(pt)
    ref = TABLE_6_4["manual5_tla"]
    return {f"{s:g}": times[f"{s:g}"] - ref[i] for i, s in enumerate(THRESHOLDS_KMH)}


def calibrate(
    pt: Powertrain,
    areas: tuple[float, ...] = tuple(np.round(np.arange(1.6, 2.61, 0.1), 3)),
    etas: tuple[float, ...] = tuple(np.round(np.arange(0.88, 1.0001, 0.02), 3)),
    rolling_forms=ROLLING_FORMS,
    refine: int = 3,
) -> CalibrationResult:
    """Least-squares fit of (area, efficiency product, rolling form) on a grid, then refined.

    Each refinement halves the grid spacing around the best point (a 3 × 3 pattern search).
    """
    best: tuple[float, float, float, str] | None = None
    for rolling in rolling_forms:
        for area, eta in itertools.product(areas, etas):
            res = residuals(with_unknowns(pt, float(area), float(eta), rolling))
            sse = sum(r * r for r in res.values())
            if best is None or sse < best[0]:
                best = (sse, float(area), float(eta), rolling)
    assert best is not None
    _, area, eta, rolling = best
    da = float(areas[1] - areas[0]) if len(areas) > 1 else 0.1
    de = float(etas[1] - etas[0]) if len(etas) > 1 else 0.01
    for _ in range(refine):
        da, de = da / 2, de / 2
        cands = [(area + i * da, min(eta + j * de, 1.0)) for i in (-1, 0, 1) for j in (-1, 0, 1)]
        scored = []
        for a, e in cands:
            res = residuals(with_unknowns(pt, a, e, rolling))
            scored.append((sum(r * r for r in res.values()), a, e))
        _, area, eta = min(scored)
    area, eta = round(area, 3), round(eta, 4)
    fitted = with_unknowns(pt, area, eta, rolling)
    return CalibrationResult(area, eta, rolling, five_speed_times(fitted), residuals(fitted))
