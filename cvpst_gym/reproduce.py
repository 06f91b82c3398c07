"""Reproduction of the thesis's table 6-4: the runs, and ours beside the thesis's numbers.

Every run uses the thesis car (the shipped ``thesis_vehicle.yml``, unknowns calibrated on the
five-speed column only, docs/calibration.md). Two model variants are run:

``thesis``
    as the thesis's program: rigid launch (engine tied to the wheels from standstill, WOT curve
    extrapolated below idle), Gillespie's mass factor ``k = 1.04 + 0.0025 rtf²`` at every instant;
``consistent``
    the physically consistent model: explicit inertias with the ratio-change term (the engine's
    inertia drops out while it is held at the redline), and a slipping launch clutch.

The rows (keys of :data:`cvpst_gym.thesis_data.TABLE_6_4`):

* ``manual5_tla`` — five-speed, WOT, shifts at 3500 rpm (the calibration row);
* ``cvpst_tla`` — the CVPST's three stages at WOT;
* ``manual5_148`` — the second block's first column, read as the five-speed on the BFEA torque
  line (82 → 148 N·m) shifting at 3500 rpm (an interpretation: the thesis does not say);
* ``cvpst_bfea`` — the CVPST's stages on the BFEA torque line;
* ``automatic5_bfea`` — the automatic on the same torque line in every gear with upshifts at
  2000 rpm (assumed: the thesis's other four BFEA lines are lost) — approximate.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from cvpst_gym import schedules
from cvpst_gym.config import configs_dir, load_powertrain
from cvpst_gym.powertrain import Powertrain
from cvpst_gym.simulator import THRESHOLDS_KMH, Trajectory, simulate
from cvpst_gym.thesis_data import TABLE_6_4, TABLE_6_4_LABELS
from cvpst_gym.variants import apply_variant

ROWS: dict[str, tuple[str, type]] = {
    "manual5_tla": ("step", schedules.StepTorqueLimited),
    "cvpst_tla": ("cvpst", schedules.CVPSTTorqueLimited),
    "manual5_148": ("step", schedules.StepBestFuel),
    "cvpst_bfea": ("cvpst", schedules.CVPSTBestFuel),
    "automatic5_bfea": ("step", schedules.StepBestFuel),
}
"""Row key → (transmission, schedule class)."""

VARIANTS = ("thesis", "consistent")
"""The variants table 6-4 is run in, the thesis's first."""


def thesis_car(path=None) -> Powertrain:
    """The thesis car as configured (default: the shipped ``thesis_vehicle.yml``)."""
    return load_powertrain(path or configs_dir() / "thesis_vehicle.yml")


variant = apply_variant
"""The powertrain in a model variant (:func:`cvpst_gym.variants.apply_variant`)."""


def schedule_for_row(row: str):
    """The schedule object of a table 6-4 row."""
    if row == "manual5_148":
        return schedules.StepBestFuel(upshift_rpm=3500.0)
    if row == "automatic5_bfea":
        return schedules.StepBestFuel(upshift_rpm=2000.0)
    return ROWS[row][1]()


def run_row(pt: Powertrain, row: str, target_kmh: float = 120.0) -> Trajectory:
    """Simulate one table 6-4 row on ``pt`` (already in the wanted variant)."""
    if row not in ROWS:
        raise ValueError(f"row must be one of {sorted(ROWS)}, got row={row!r}")
    transmission = ROWS[row][0]
    return simulate(
        dataclasses.replace(pt, transmission=transmission),
        schedule_for_row(row),
        target_speed=target_kmh / 3.6,
        t_max=60.0,
    )


@dataclass
class Reproduction:
    """All rows in all variants, with their trajectories."""

    runs: dict[str, dict[str, Trajectory]]

    def table(self, variant_name: str = "thesis") -> list[dict]:
        """Rows of thesis time, our time and difference at each speed, for one variant."""
        out = []
        for row, ref in TABLE_6_4.items():
            ours = self.runs[variant_name][row].times_to_speed()
            cells = []
            for s, t_ref in zip(THRESHOLDS_KMH, ref, strict=True):
                t = ours[f"{s:g}"]
                cells.append({"kmh": s, "thesis": t_ref, "ours": t, "diff": None if t is None else t - t_ref})
            out.append({"row": row, "label": TABLE_6_4_LABELS[row], "cells": cells})
        return out


def reproduce(pt: Powertrain | None = None) -> Reproduction:
    """Run every row of table 6-4 in both model variants."""
    pt = pt or thesis_car()
    runs = {v: {row: run_row(variant(pt, v), row) for row in ROWS} for v in VARIANTS}
    return Reproduction(runs)


def format_table(rep: Reproduction, variant_name: str = "thesis") -> str:
    """Table 6-4 as Markdown: thesis / ours / difference in every cell (seconds)."""
    head = "| run | " + " | ".join(f"0–{s} km/h" for s in THRESHOLDS_KMH) + " |"
    sep = "|---|" + "---|" * len(THRESHOLDS_KMH)
    lines = [head, sep]
    for r in rep.table(variant_name):
        cells = []
        for c in r["cells"]:
            if c["ours"] is None:
                cells.append(f"{c['thesis']:g} / — / —")
            else:
                cells.append(f"{c['thesis']:g} / {c['ours']:.2f} / {c['diff']:+.2f}")
        lines.append(f"| {r['label']} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def implied_mass_factor(pt: Powertrain, speed_kmh: float, accel: float) -> float:
    """Mass factor k that makes the engine at the redline produce ``accel`` at ``speed_kmh``.

    The CVPST held at the redline in first step-up gear: ``k M a = Pe η / V − R`` solved for k,
    with this project's efficiency and road load (calibrated on the five-speed).
    """
    from cvpst_gym.physics import engine as eng
    from cvpst_gym.physics import vehicle as veh

    v = speed_kmh / 3.6
    w = pt.engine.max_speed
    rtf = w * pt.vehicle.wheel_radius / v
    rc = float(pt.variator_ratio_for_total(rtf, 0))
    eta = float(pt.transmission_efficiency(rc, 0))
    power = float(eng.wot_torque(w, pt.engine)) * w
    load = float(veh.road_load(v, pt.vehicle))
    return (power * eta / v - load) / (pt.vehicle.mass * accel)


def required_wheel_power(pt: Powertrain, speed_kmh: float, accel: float, k: float = 1.04) -> float:
    """Wheel power (W) needed for ``accel`` at ``speed_kmh`` with mass factor ``k`` and this road load.

    ``k = 1.04`` counts only the wheel-side inertia (Gillespie's 0.04): the least any model with the
    engine held at constant speed can have.
    """
    from cvpst_gym.physics import vehicle as veh

    v = speed_kmh / 3.6
    return (k * pt.vehicle.mass * accel + float(veh.road_load(v, pt.vehicle))) * v


def consistency_checks(pt: Powertrain | None = None) -> dict:
    """The numbers behind docs/thesis-differences.md, computed from appendix B and our car."""
    from cvpst_gym.physics import engine as eng
    from cvpst_gym.thesis_data import APPENDIX_B_CVPST_TLA as B

    pt = pt or thesis_car()
    s2, at100 = B["stage_ii_start"], B["at_100_kmh"]
    w = pt.engine.max_speed
    rtf_ii = w * pt.vehicle.wheel_radius / (s2["speed_kmh"] / 3.6)
    p_max = float(eng.wot_torque(w, pt.engine)) * w
    p_need = required_wheel_power(pt, at100["speed_kmh"], at100["accel_m_s2"])
    return {
        "stage_ii_implied_mass_factor": implied_mass_factor(pt, s2["speed_kmh"], s2["accel_m_s2"]),
        "stage_ii_gillespie_mass_factor": 1.04 + 0.0025 * rtf_ii**2,
        "stage_ii_wheel_side_only_mass_factor": 1.04,
        "engine_power_at_redline_kw": p_max / 1e3,
        "wheel_power_needed_at_100_kmh_kw": p_need / 1e3,
        "efficiency_needed_at_100_kmh": p_need / p_max,
    }
