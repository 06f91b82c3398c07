"""Reports of an evaluation: Markdown tables, ``results.json`` and the plots, written whole.

:func:`format_markdown` turns :func:`agents.evaluate.evaluate`'s results into one table per episode
set (or per drive cycle), mean ± std over episodes; :func:`write_outputs` writes ``results.json``
(strict JSON, :mod:`cvpst_gym.strict_json`), ``results.md`` and the PNGs into a staging folder
swapped in whole (:func:`cvpst_gym.atomic.output_dir`); :func:`update_markdown` replaces one env's
section of a Markdown file between markers (``--results-md``).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from agents.metrics import CYCLE_SUMMARY_KEYS, PHASE_KEYS, PHASE_SLOPE, SUMMARY_KEYS
from cvpst_gym import strict_json
from cvpst_gym.atomic import write_text

__all__ = [
    "CYCLE_KEYS", "CYCLE_TABLE_KEYS", "FRACTION", "JSON_REASONS", "LABELS", "TABLE_KEYS",
    "format_cycle_markdown", "format_markdown", "update_markdown", "write_outputs",
]  # fmt: skip

FRACTION = "fraction_of_optimum"
"""The column every agent gets (:func:`agents.optimize.reference.fraction_of_optimum`): 1 is the
optimum; null (—) where none is defined (randomised starts, a missed target, no shipped optimum)."""
TABLE_KEYS = (*SUMMARY_KEYS, FRACTION)
"""Columns of the reach-speed tables (and the metrics aggregated per agent)."""
CYCLE_TABLE_KEYS = (*CYCLE_SUMMARY_KEYS, FRACTION)
"""Columns of the drive-cycle tables."""
CYCLE_KEYS = (*CYCLE_TABLE_KEYS, *PHASE_KEYS)
"""The metrics aggregated per agent on a drive cycle: the table's, then where the fuel goes."""

LABELS = {
    "time_to_target_s": ("time to target", "s", 2),
    "success": ("success", "—", 2),
    "fuel_g": ("fuel", "g", 2),
    "fuel_l_per_100km": ("fuel", "L/100 km", 1),
    "engine_efficiency": ("engine eff.", "—", 3),
    "rms_jerk": ("RMS jerk", "m/s³", 2),
    "violation_steps": ("violations", "steps", 1),
    "belt_zone_steps": ("belt > 90 %", "steps", 1),
    "stop_steps": ("stop cmds", "steps", 1),
    "max_engine_speed_rpm": ("max engine", "rpm", 0),
    "belt_power_share": ("belt power", "share", 3),
    "fuel_mpg": ("fuel economy", "mpg US", 1),
    "tracking_rms_kmh": ("tracking RMS", "km/h", 3),
    "time_in_band": ("in ±2 km/h band", "%", 2),
    "shift_count": ("step-up shifts", "—", 0),
    "distance_km": ("distance", "km", 2),
    "fraction_of_optimum": ("of optimum", "—", 3),
    "fuel_accel_g": ("trace accelerating", "g", 1),
    "fuel_cruise_g": ("cruising", "g", 1),
    "fuel_decel_g": ("decelerating", "g", 1),
    "fuel_stop_g": ("at rest", "g", 1),
    "closed_throttle_cut": ("closed-throttle steps with fuel cut", "%", 1),
}
"""Column label, unit and decimals per metric."""
CYCLE_DECIMALS = {"fuel_l_per_100km": 2, "fuel_g": 1}
"""Decimals of the drive-cycle tables where they differ from :data:`LABELS` (agents differ by ~1 %)."""
PERCENT = ("time_in_band", "closed_throttle_cut")
"""Metrics stored as fractions and shown in %."""
JSON_REASONS = {
    "time_to_target_s": "target speed not reached",
    "fuel_l_per_100km": "no distance driven",
    "engine_efficiency": "no fuel burnt",
    "belt_power_share": "engine never delivered power",
    "fraction_of_optimum": "no optimum for this episode (randomised start, missed target or none shipped)",
    "closed_throttle_cut": "the throttle was never closed while the car moved",
    "mean": "no episode has a finite value (n = 0)",
    "std": "no episode has a finite value (n = 0)",
}
"""Why a metric of results.json can be ``null`` (strict JSON: :mod:`cvpst_gym.strict_json`)."""


def write_outputs(
    out: Path,
    results: dict[str, Any],
    md: str,
    traces: dict[str, dict[str, dict[str, np.ndarray]]] | None,
    cycle_env: bool,
) -> None:
    """Write results.json/.md and the plots into a staging folder swapped in as ``out`` when done."""
    from cvpst_gym.atomic import output_dir, save_figure

    env_id = results["env_id"]
    with output_dir(out, "cvpst evaluate") as staging:
        (staging / "results.json").write_text(strict_json.dumps(results, JSON_REASONS) + "\n")
        (staging / "results.md").write_text(md + "\n")
        if traces is not None and cycle_env:
            from agents.plots import plot_cycle_trajectories

            for cycle, tr in traces.items():
                fig = plot_cycle_trajectories(tr, env_id, cycle, results["cycle_band_kmh"])
                save_figure(fig, staging / f"trajectories_{cycle}.png", dpi=110)
        elif traces is not None:
            from agents.plots import plot_operating_points, plot_trajectories

            save_figure(plot_trajectories(traces["nominal"], env_id), staging / "trajectories.png", dpi=110)
            save_figure(
                plot_operating_points(traces["nominal"], env_id), staging / "operating_points.png", dpi=110
            )


def _cell(stat: dict[str, float], decimals: int, factor: float = 1.0) -> str:
    if not np.isfinite(stat["mean"]):
        return "—"
    mean, std = factor * stat["mean"], factor * stat["std"]
    if std > 0.5 * 10 ** (-decimals):
        return f"{mean:.{decimals}f} ± {std:.{decimals}f}"
    return f"{mean:.{decimals}f}"


def _table(entry: dict[str, Any], keys: tuple[str, ...], decimals: dict[str, int] | None = None) -> list[str]:
    head = "| agent | " + " | ".join(f"{LABELS[k][0]} ({LABELS[k][1]})" for k in keys) + " |"
    lines = [head, "|---|" + "---|" * len(keys)]
    digits = {k: LABELS[k][2] for k in keys} | (decimals or {})
    for label, res in entry["agents"].items():
        s = res["summary"]
        cells = [_cell(s[k], digits[k], 100.0 if k in PERCENT else 1.0) for k in keys]
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    return lines


def _has_optimum(entry: dict[str, Any]) -> bool:
    """True if the set's fractions of the optimum are defined (the optimal agent need not be a row)."""
    if "optimal" in entry["agents"]:
        return True
    means = [res["summary"].get(FRACTION, {}).get("mean") for res in entry["agents"].values()]
    return any(m is not None and np.isfinite(m) for m in means)


def format_cycle_markdown(results: dict[str, Any]) -> str:
    """The drive-cycle tables of ``results`` (one per cycle)."""
    band = results["cycle_band_kmh"]
    lines = [f"### {results['env_id']}", ""]
    for cycle, entry in results["sets"].items():
        n = entry["episodes"]
        runs = "1 run" if n == 1 else f"{n} runs, seeds {results['seed']}…{results['seed'] + n - 1}"
        lines += [
            f"**{cycle}** — the whole cycle from its start, {runs} (registered car and road). "
            f"Band ±{band:g} km/h at every 0.1 s step end; violations are steps over a hard limit."
            + (
                ""
                if _has_optimum(entry)
                else " No optimum is shipped for this cycle "
                "(`cvpst optimize --cycle`): the optimal agent and the fractions are undefined (—)."
            ),
            "",
            *_table(entry, CYCLE_TABLE_KEYS, CYCLE_DECIMALS),
            "",
        ]
        lines += [
            f"Where the fuel goes on {cycle}: each step by what the trace does in it (at rest; "
            f"rising or falling by more than {PHASE_SLOPE:g} m/s²; else cruising), and the share "
            "of the steps with the throttle closed on a moving car in which the engine's overrun "
            "fuel cut burnt nothing (an engine let down to idle speed burns its idle fuel).",
            "",
            *_table(entry, PHASE_KEYS),
            "",
        ]
    return "\n".join(lines).rstrip()


def format_markdown(results: dict[str, Any]) -> str:
    """The tables of ``results`` (one per episode set or cycle), mean ± std over episodes."""
    if "cycle_band_kmh" in results:
        return format_cycle_markdown(results)
    lines = [f"### {results['env_id']}", ""]
    for set_name, entry in results["sets"].items():
        what = "registered default task" if set_name == "nominal" else (
            "default task, start randomised: "
            + ", ".join(f"{k} ∈ [{lo:g}, {hi:g}]" for k, (lo, hi) in results["randomize"].items())
        )  # fmt: skip
        lines += [
            f"**{set_name}** — {entry['episodes']} episodes, seeds {results['seed']}…"
            f"{results['seed'] + entry['episodes'] - 1} ({what}). Time to target over the episodes "
            "that reached it; success is the fraction that did."
            + ("" if set_name == "nominal" else " The optimum (and the optimal agent) is one action "
               "sequence for the nominal episode: undefined here (—)."),
            "",
        ]  # fmt: skip
        lines += _table(entry, TABLE_KEYS)
        lines.append("")
    return "\n".join(lines).rstrip()


def update_markdown(path: Path, env_id: str, md: str) -> None:
    """Write ``md`` between this env's markers in ``path`` (created if missing), keeping the rest."""
    begin, end = f"<!-- cvpst evaluate {env_id}: begin -->", f"<!-- cvpst evaluate {env_id}: end -->"
    block = f"{begin}\n{md}\n{end}"
    text = path.read_text() if path.exists() else "# Results\n\nGenerated by `cvpst evaluate --results-md`.\n"
    if begin in text and end in text:
        pre, rest = text.split(begin, 1)
        _, post = rest.split(end, 1)
        text = pre + block + post
    else:
        text = text.rstrip() + "\n\n" + block + "\n"
    path.parent.mkdir(parents=True, exist_ok=True)
    write_text(path, text)
