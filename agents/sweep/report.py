"""A finished sweep's reports: the table (JSON, CSV, Markdown), the front and the ratio maps.

``DIR`` of ``cvpst sweep --out DIR`` gets:

* ``results.json`` — a list of trials, each with ``index``, ``config`` (the trial as expanded from
  the sweep file), ``status`` (``"ok"``, ``"rejected"`` or ``"error"``), ``reason`` (why, if not
  ok), ``metrics`` and, for a design, the ``design`` outputs, the ``car``, its ``warnings`` (the
  design procedure's messages) and ``notes`` (runs that could not finish, and why);
* ``results.csv`` and ``results.md`` — one row per trial;
* ``summary.json`` — the run (wall time, trials by status) and, for a design sweep, the front
  per controller and the thesis design's place on it (:func:`thesis_on_front`);
* design sweeps: ``front.png`` (0–100 km/h time against UDDS fuel, the Pareto front, the
  thesis's design and the five-speed marked) and ``ratio_maps.png`` (overall ratio and belt power
  share against the variator ratio, for the thesis's design and the front's designs).
"""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path
from typing import Any

import numpy as np

from cvpst_gym import atomic, strict_json

__all__ = ["five_speed_reference", "pareto_front", "thesis_on_front", "write_reports"]

DESIGN_COLUMNS = (
    ("name", "design"), ("controller", "controller"), ("status", "status"),
    ("accel_time_s", "0–100 km/h s"), ("ecoaccel_fuel_g", "EcoAccel g"), ("ecoaccel_time_s", "EcoAccel s"),
    ("udds_l_per_100km", "UDDS L/100 km"), ("hwfet_l_per_100km", "HWFET L/100 km"),
    ("max_belt_torque_nm", "max belt N·m"), ("max_belt_power_share", "max belt share"),
    ("violation_steps", "violations"), ("rg", "rg"), ("rcg", "rcg"), ("rst1", "rst1"), ("rst2", "rst2"),
    ("final_drive", "rf"), ("n_warnings", "warnings"), ("reason", "reason"),
)  # fmt: skip
"""Columns of a design sweep's table: (key, Markdown header)."""
FRONT_COLUMNS = (
    ("name", "design"), ("controller", "controller"), ("accel_time_s", "0–100 km/h s"),
    ("udds_l_per_100km", "UDDS L/100 km"), ("hwfet_l_per_100km", "HWFET L/100 km"),
    ("ecoaccel_fuel_g", "EcoAccel g"), ("max_belt_torque_nm", "max belt N·m"),
    ("max_belt_power_share", "max belt share"), ("violation_steps", "violations"), ("rg", "rg"),
    ("rcg", "rcg"), ("rst1", "rst1"), ("rst2", "rst2"), ("final_drive", "rf"),
)  # fmt: skip
"""Columns of the front table: the thesis's designs and each controller's Pareto front."""
TRAIN_COLUMNS = (
    ("algo", "algo"), ("seed", "seed"), ("hyperparameters", "hyperparameters"), ("status", "status"),
    ("success", "reached target"), ("time_to_target_s", "time to target s"), ("fuel_g", "fuel g"),
    ("fuel_l_per_100km", "L/100 km"), ("time_in_band", "in band"), ("violation_steps", "violations"),
    ("fraction_of_optimum", "of optimum"), ("timesteps_done", "steps"), ("train_time_s", "train s"),
    ("reason", "reason"),
)  # fmt: skip
"""Columns of a training sweep's table."""


def _flat(rec: dict[str, Any]) -> dict[str, Any]:
    """One table row: the record's metrics, design and car fields side by side."""
    row: dict[str, Any] = {k: v for k, v in rec.items() if not isinstance(v, dict | list)}
    row.update(rec.get("metrics") or {})
    cfg = rec.get("config") or {}
    if cfg.get("kind") == "train":
        row.update(algo=cfg["algo"], seed=cfg["seed"], hyperparameters=_hyper(cfg["hyperparameters"]))
    row.update(
        {k: v for k, v in (rec.get("car") or {}).items() if k in ("rg", "rcg", "rst1", "rst2", "final_drive")}
    )
    row["n_warnings"] = len(rec.get("warnings") or [])
    if not row.get("reason") and rec.get("notes"):
        row["reason"] = "; ".join(rec["notes"])
    return row


def _hyper(h: dict[str, Any]) -> str:
    return ", ".join(f"{k}={v}" for k, v in h.items()) or "config"


def _cell(v: Any) -> str:
    if v is None:
        return "—"
    if isinstance(v, float):
        if not math.isfinite(v):
            return "—"
        return f"{v:.4g}"
    text = str(v).replace("|", "\\|").replace("\n", " ")
    return text if len(text) <= 90 else text[:87] + "..."


def table_md(records: list[dict[str, Any]], columns: tuple[tuple[str, str], ...]) -> str:
    """The Markdown table of ``records``."""
    rows = [_flat(r) for r in records]
    lines = ["| " + " | ".join(h for _, h in columns) + " |", "|" + "---|" * len(columns)]
    lines += ["| " + " | ".join(_cell(row.get(k)) for k, _ in columns) + " |" for row in rows]
    return "\n".join(lines) + "\n"


def table_csv(records: list[dict[str, Any]], columns: tuple[tuple[str, str], ...]) -> str:
    """The CSV table of ``records`` (header: the keys; empty where a value is missing or not finite)."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow([k for k, _ in columns])
    for row in (_flat(r) for r in records):
        cells = []
        for k, _ in columns:
            v = row.get(k)
            cells.append("" if v is None or (isinstance(v, float) and not math.isfinite(v)) else v)
        w.writerow(cells)
    return buf.getvalue()


def _point(rec: dict[str, Any]) -> tuple[float, float] | None:
    """(0–100 km/h time, UDDS L/100 km) of an ok trial with both finite, else None."""
    m = rec.get("metrics") or {}
    t, f = m.get("accel_time_s"), m.get("udds_l_per_100km")
    if rec.get("status") != "ok" or t is None or f is None or not (math.isfinite(t) and math.isfinite(f)):
        return None
    return float(t), float(f)


def pareto_front(records: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The trials no other trial beats on both 0–100 km/h time and UDDS fuel, fastest first.

    Only ok trials with both numbers finite take part: a design whose belt slips for longer than
    the env allows never reaches 100 km/h and drops out. Constraint violations short of that (the
    rev limiter touched for a step, a belt over capacity briefly) are counted in the table and drawn
    hollow in ``front.png``, not excluded.
    """
    pts = [(p, r) for r in records if (p := _point(r)) is not None]
    front = []
    for p, r in pts:
        dominated = any(q[0] <= p[0] and q[1] <= p[1] and (q[0] < p[0] or q[1] < p[1]) for q, _ in pts)
        if not dominated:
            front.append((p, r))
    front.sort(key=lambda pr: pr[0])
    return [r for _, r in front]


def thesis_on_front(records: list[dict[str, Any]]) -> dict[str, Any]:
    """Per controller: the thesis design against the front of the same controller's trials.

    ``slower_than_fastest_at_equal_fuel``: the thesis's time over the fastest trial's with no more
    UDDS fuel, minus 1; ``more_fuel_than_best_at_equal_time``: the thesis's UDDS fuel over the most
    frugal trial's at no more time, minus 1 (0 where the thesis design is on the front).
    """
    out: dict[str, Any] = {}
    for controller in sorted({r.get("controller") for r in records if r.get("controller")}):
        group = [r for r in records if r.get("controller") == controller]
        thesis = next((r for r in group if r.get("name") == "thesis"), None)
        front = pareto_front(group)
        entry: dict[str, Any] = {
            "front": [{"name": r["name"], "index": r["index"], "accel_time_s": r["metrics"]["accel_time_s"],
                       "udds_l_per_100km": r["metrics"]["udds_l_per_100km"],
                       "violation_steps": r["metrics"]["violation_steps"]} for r in front],
            "trials_on_front": len(front),
            "trials_compared": sum(_point(r) is not None for r in group),
        }  # fmt: skip
        tp = _point(thesis) if thesis else None
        if tp is not None:
            pts = [p for r in group if (p := _point(r)) is not None]
            faster = [p[0] for p in pts if p[1] <= tp[1]]
            frugal = [p[1] for p in pts if p[0] <= tp[0]]
            entry.update(
                thesis_accel_time_s=tp[0],
                thesis_udds_l_per_100km=tp[1],
                slower_than_fastest_at_equal_fuel=tp[0] / min(faster) - 1.0,
                more_fuel_than_best_at_equal_time=tp[1] / min(frugal) - 1.0,
                fastest_overall_s=min(p[0] for p in pts),
                most_frugal_overall_l_per_100km=min(p[1] for p in pts),
                thesis_on_front=any(r.get("name") == "thesis" for r in front),
            )
        out[controller] = entry
    return out


def five_speed_reference() -> dict[str, Any]:
    """The five-speed manual car's 0–100 km/h run (thesis redline schedule ``tla``, clutch launch).

    As ``cvpst simulate --transmission manual5 --schedule tla --launch clutch --target-speed 100``;
    the project has no drive-cycle model of the five-speed, so it has no UDDS fuel.
    """
    import dataclasses

    from cvpst_gym import reproduce as rp
    from cvpst_gym.variants import DEFAULT_VARIANT

    car = dataclasses.replace(rp.variant(rp.thesis_car(), DEFAULT_VARIANT), launch="clutch")
    tr = rp.run_row(car, "manual5_tla", target_kmh=100.0)
    s = tr.summary()
    return {
        "transmission": "manual5",
        "schedule": "tla",
        "accel_time_s": s["times_to_speed_s"]["100"],
        "fuel_g": s["fuel_g"],
        "command": "cvpst simulate --transmission manual5 --schedule tla --launch clutch --target-speed 100",
    }


def _draw_front(ax: Any, records: list[dict[str, Any]], five: dict[str, Any], legend: bool) -> list[float]:
    """Every controller's trials, front and thesis star on ``ax``; return the fronts' times."""
    markers = {"redline": "o", "ool": "s", "thesis-bfe": "^", "optimal": "D"}
    colors = {"redline": "tab:orange", "ool": "tab:blue", "thesis-bfe": "tab:green", "optimal": "tab:red"}
    front_times: list[float] = []
    for controller in sorted({r.get("controller") for r in records if r.get("controller")}):
        group = [r for r in records if r.get("controller") == controller]
        m, c = markers.get(controller, "o"), colors.get(controller, "tab:gray")
        ok = [r for r in group if _point(r) is not None]
        xs = np.array([r["metrics"]["accel_time_s"] for r in ok], dtype=float)
        ys = np.array([r["metrics"]["udds_l_per_100km"] for r in ok], dtype=float)
        viol = np.array([r["metrics"].get("violation_steps", 0.0) > 0 for r in ok], dtype=bool)
        ax.plot(xs[~viol], ys[~viol], m, ms=5, alpha=0.6, color=c, label=f"{controller}: no violation")
        ax.plot(xs[viol], ys[viol], m, ms=5, mfc="none", color=c, alpha=0.6,
                label=f"{controller}: constraint violations")  # fmt: skip
        front = pareto_front(group)
        if front:
            fx = [r["metrics"]["accel_time_s"] for r in front]
            fy = [r["metrics"]["udds_l_per_100km"] for r in front]
            front_times += fx
            ax.step(fx, fy, where="post", color=c, lw=1.5, label=f"{controller}: Pareto front")
        thesis = next((r for r in ok if r.get("name") == "thesis"), None)
        if thesis is not None:
            ax.plot(thesis["metrics"]["accel_time_s"], thesis["metrics"]["udds_l_per_100km"], "*", ms=16,
                    color=c, mec="k", label=f"thesis design ({controller})")  # fmt: skip
    t5 = five.get("accel_time_s")
    if t5 is not None:
        ax.axvline(t5, color="0.3", ls="--", lw=1, label=f"five-speed manual: {t5:.2f} s (no cycle model)")
    ax.set_xlabel("0–100 km/h time, s (Accel-v0)")
    ax.set_ylabel("UDDS fuel, L/100 km (Cycle-v0, whole cycle)")
    ax.grid(alpha=0.3)
    if legend:
        ax.legend(fontsize=7, loc="upper right")
    return front_times


def _front_figure(records: list[dict[str, Any]], five: dict[str, Any]) -> Any:
    from agents.plots import _figure

    fig = _figure(figsize=(13, 5.5))
    a1, a2 = fig.subplots(1, 2)
    times = _draw_front(a1, records, five, legend=True)
    _draw_front(a2, records, five, legend=False)
    a1.set_title("every design that reached 100 km/h")
    pts = [p for r in records if (p := _point(r)) is not None]
    if times and pts:  # the zoom: from the fastest trial to 3 % past the slowest front point
        x0, x1 = min(p[0] for p in pts), max(times) * 1.03
        inside = [p[1] for p in pts if p[0] <= x1]
        dx = (x1 - x0) * 0.05 or 0.05
        dy = (max(inside) - min(inside)) * 0.05 or 0.01
        a2.set_xlim(x0 - dx, x1 + dx)
        a2.set_ylim(min(inside) - dy, max(inside) + dy)
    a2.set_title("zoom on the Pareto fronts")
    fig.suptitle("CVPST designs: 0–100 km/h time against UDDS fuel (hollow: runs with constraint violations)")
    return fig


def _ratio_figure(records: list[dict[str, Any]]) -> Any:
    from agents.plots import _figure
    from cvpst_gym.physics.cvpst import belt_power_share, cvpst_ratio

    chosen: list[dict[str, Any]] = []
    seen: set[tuple] = set()
    thesis = next((r for r in records if r.get("name") == "thesis" and r.get("car")), None)
    front = pareto_front(
        [r for r in records if r.get("controller") == (thesis or {}).get("controller", "redline")]
    )
    if len(front) > 4:  # fastest, most frugal and two between
        idx = np.unique(np.linspace(0, len(front) - 1, 4).round().astype(int))
        front = [front[i] for i in idx]
    for r in ([thesis] if thesis else []) + front:
        key = tuple(sorted((r.get("car") or {}).items()))
        if key and key not in seen:
            seen.add(key)
            chosen.append(r)
    fig = _figure(figsize=(11, 4.5))
    a1, a2 = fig.subplots(1, 2)
    for r in chosen:
        c = r["car"]
        rc = np.linspace(c["rc_min"], c["rc_max"], 200)
        rt = np.asarray(cvpst_ratio(rc, c["rg"], c["rcg"]), dtype=float)
        label = f"{r['name']} (rg {c['rg']:.3f}, rcg {c['rcg']:.3f})"
        (ln,) = a1.plot(rc, rt * c["rst1"] * c["final_drive"], lw=2, label=f"{label}, step-up 1")
        a1.plot(rc, rt * c["rst2"] * c["final_drive"], lw=1.2, ls="--", color=ln.get_color())
        a2.plot(
            rc,
            np.asarray(belt_power_share(rc, c["rg"], c["rcg"]), dtype=float),
            color=ln.get_color(),
            label=label,
        )
    a1.set_xlabel("variator ratio rc")
    a1.set_ylabel("overall ratio engine → wheel (rst · rt · rf)")
    a1.set_title("Ratio maps (solid: step-up 1, dashed: step-up 2)")
    a2.set_xlabel("variator ratio rc")
    a2.set_ylabel("belt share of the input power (eq. 4-9)")
    a2.set_title("Belt power share")
    for a in (a1, a2):
        a.grid(alpha=0.3)
    a1.legend(fontsize=7)
    fig.suptitle("The thesis's design and the Pareto front's designs")
    return fig


def _train_summary(records: list[dict[str, Any]]) -> dict[str, Any]:
    """Per algorithm: the mean and spread of the main metric (time to target; fuel on a cycle)."""
    out: dict[str, Any] = {}
    for algo in sorted({r["config"]["algo"] for r in records}):
        mine = [r for r in records if r["config"]["algo"] == algo]
        ok = [r.get("metrics") or {} for r in mine if r.get("status") == "ok"]
        key = "fuel_l_per_100km" if any("time_in_band" in m for m in ok) else "time_to_target_s"
        vals = [v for v in (m.get(key) for m in ok) if v is not None and math.isfinite(v)]
        out[algo] = {
            "trials": len(mine),
            f"{key}_mean": float(np.mean(vals)) if vals else None,
            f"{key}_std": float(np.std(vals)) if vals else None,
            "n": len(vals),
        }
    return out


def write_reports(
    out: Path, sweep: Any, records: list[dict[str, Any]], run: dict[str, Any]
) -> dict[str, Any]:
    """Write every report of the module docstring into ``out``; return ``summary.json``'s content."""
    records = sorted(records, key=lambda r: r["index"])
    by_status: dict[str, int] = {}
    for r in records:
        by_status[r["status"]] = by_status.get(r["status"], 0) + 1
    times = [r["trial_time_s"] for r in records if r.get("trial_time_s") is not None]
    summary: dict[str, Any] = {
        "config_file": str(sweep.path),
        "kind": sweep.kind,
        "trials": len(records),
        "by_status": by_status,
        "trial_time_s_sum": float(sum(times)),
        **run,
    }
    columns = DESIGN_COLUMNS if sweep.kind == "design" else TRAIN_COLUMNS
    counts = ", ".join(f"{v} {k}" for k, v in by_status.items())
    md = [f"# Sweep {sweep.path.name}: {len(records)} trials ({counts})\n"]
    if sweep.kind == "design":
        five = five_speed_reference()
        summary["five_speed"] = five
        summary["thesis_on_front"] = thesis_on_front(records)
        for controller, e in summary["thesis_on_front"].items():
            if "slower_than_fastest_at_equal_fuel" in e:
                md.append(
                    f"- {controller}: the thesis's design ({e['thesis_accel_time_s']:.3f} s, "
                    f"{e['thesis_udds_l_per_100km']:.3f} L/100 km on UDDS) is "
                    f"{e['slower_than_fastest_at_equal_fuel']:.1%} slower than the fastest design at "
                    f"equal or lower UDDS fuel and uses {e['more_fuel_than_best_at_equal_time']:.1%} more "
                    f"UDDS fuel than the most frugal design at equal or better time; "
                    f"{e['trials_on_front']} of "
                    f"{e['trials_compared']} designs are on the front.\n"
                )
        md.append(f"- five-speed manual (tla, clutch launch): 0–100 km/h in {five['accel_time_s']:.3f} s.\n")
        on_front = {(f["index"]) for e in summary["thesis_on_front"].values() for f in e["front"]}
        chosen = [r for r in records if r["index"] in on_front or str(r.get("name", "")).startswith("thesis")]
        md.append("\n## The thesis's designs and each controller's Pareto front\n\n")
        md.append(table_md([r for r in chosen if r.get("status") == "ok"], FRONT_COLUMNS))
        md.append("\n## Every trial\n")
    else:
        summary["by_algo"] = _train_summary(records)
        for algo, a in summary["by_algo"].items():
            if "fuel_l_per_100km_mean" in a:
                mean = a["fuel_l_per_100km_mean"]
                tail = f": {mean:.3f} ± {a['fuel_l_per_100km_std']:.3f} L/100 km" if mean is not None else ""
                md.append(f"- {algo}: {a['n']} of {a['trials']} trials drove the selection cycle{tail}.\n")
                continue
            mean = a["time_to_target_s_mean"]
            tail = f", {mean:.3f} ± {a['time_to_target_s_std']:.3f} s over those" if mean is not None else ""
            md.append(f"- {algo}: {a['n']} of {a['trials']} trials reached the target{tail}.\n")
    md.append("\n" + table_md(records, columns))
    atomic.write_text(out / "results.json", strict_json.dumps(records, indent=2) + "\n")
    atomic.write_text(out / "results.csv", table_csv(records, columns))
    atomic.write_text(out / "results.md", "".join(md))
    atomic.write_text(out / "summary.json", strict_json.dumps(summary, indent=2) + "\n")
    if sweep.kind == "design":
        atomic.save_figure(_front_figure(records, summary["five_speed"]), out / "front.png", dpi=110)
        atomic.save_figure(_ratio_figure(records), out / "ratio_maps.png", dpi=110)
    return summary
