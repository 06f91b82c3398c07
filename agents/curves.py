"""Learning curves and seed statistics of training runs: ``python -m agents.curves RUN [RUN ...]``.

Each run directory of ``cvpst train`` holds its checkpoints (``checkpoints/<algo>_<steps>_steps.zip``,
``algo`` ppo, sac or td3, with the VecNormalize statistics beside them) and ``config.yml``, written
when the run started (with ``algo``: the class each checkpoint is loaded with).
For every checkpoint this module drives the task's **nominal episode** (on Cycle-v0: the whole
cycle the run's best model was selected on, its ``eval_env_kwargs``) with the checkpoint's
deterministic policy (loaded as ``cvpst evaluate`` loads it: :class:`agents.load.ModelAgent`,
with that checkpoint's VecNormalize statistics) and scores it with
:mod:`agents.metrics` — the same numbers ``cvpst evaluate`` reports — and, where a shipped optimum
exists, as a fraction of it (:mod:`agents.optimize.reference`). Wall-clock time is the checkpoint
file's modification time less the run's start (``versions.json``'s, written once when the run
starts; ``config.yml`` is rewritten when a run ends).

Outputs (``--out DIR``): ``curves.json`` (per run: steps, wall time, metric, success, violation steps,
fraction of optimum; and the final checkpoint's statistics over seeds: mean, standard deviation,
IQM and a 95 % bootstrap interval of the mean) and ``learning_curves.png`` (the metric against env
steps and against wall-clock time, one line per seed, the optimum dashed).

``--from-json OLD/curves.json`` instead of run directories re-scores an earlier ``curves.json``
against today's shipped optimum (:func:`rescore`) and draws it again: for when an optimum moves and
the runs are no longer at hand. The episodes are not driven again.
"""

from __future__ import annotations

import argparse
import json
import re
from pathlib import Path
from typing import Any

import numpy as np

from cvpst_gym import strict_json

CHECKPOINT = re.compile(r"^(?P<algo>[a-z0-9]+)_(?P<steps>\d+)_steps\.zip$")  # ppo_, sac_, td3_


def checkpoints(run: Path) -> list[tuple[int, Path]]:
    """The run's checkpoints by step: ``(steps, model.zip)``."""
    found = ((CHECKPOINT.match(p.name), p) for p in (run / "checkpoints").glob("*_steps.zip"))
    return sorted((int(m["steps"]), p) for m, p in found if m is not None)


def run_curve(run: Path, env_id: str) -> dict[str, Any]:
    """Every checkpoint of ``run`` on the nominal episode of ``env_id`` (module docstring).

    Each checkpoint is evaluated as ``cvpst evaluate --agents <algo>:CHECKPOINT`` would:
    :class:`agents.load.ModelAgent` reads its metadata from the run directory (the checkpoint's own
    VecNormalize statistics, the residual if any, the algorithm: :mod:`agents.model_meta`).
    """
    from agents.evaluate import gym_task
    from agents.load import ModelAgent
    from agents.optimize.reference import fraction_of_optimum
    from agents.runner import run_episodes

    task = gym_task(env_id)
    # The run's start: versions.json is written once then; config.yml is rewritten when a run ends.
    start = min((run / f).stat().st_mtime for f in ("versions.json", "config.yml") if (run / f).exists())
    cycle = selection_cycle(run) if task == "cycle" else None
    kwargs = {"cycle": cycle} if cycle else None
    rows = []
    for steps, model in checkpoints(run):
        (rec,) = run_episodes(env_id, lambda p, model=model: ModelAgent(model, p), 1, 0, kwargs)
        s = rec.summary()
        rows.append({
            "steps": steps,
            "wall_s": model.stat().st_mtime - start,
            "time_to_target_s": s.get("time_to_target_s"),
            "fuel_g": s.get("fuel_g"),
            "success": s.get("success"),  # none on a drive cycle (no target to reach)
            "violation_steps": s.get("violation_steps"),
            "time_in_band": s.get("time_in_band"),
            "fraction_of_optimum": fraction_of_optimum(task, s, cycle),
        })  # fmt: skip
    return {"run": str(run), "checkpoints": rows, "cycle": cycle}


def selection_cycle(run: Path) -> str:
    """The whole cycle a Cycle-v0 run's best model was selected on (its ``eval_env_kwargs``; UDDS)."""
    import yaml

    cfg = yaml.safe_load((run / "config.yml").read_text()) or {}
    cycle = (cfg.get("eval_env_kwargs") or {}).get("cycle", "udds")
    return cycle if isinstance(cycle, str) else "udds"


def iqm(values: np.ndarray) -> float:
    """Interquartile mean: the mean after dropping the lowest and highest quarter (⌊n/4⌋ each side)."""
    v = np.sort(np.asarray(values, dtype=float))
    if v.size == 0:
        return float("nan")
    k = v.size // 4
    return float(v[k : v.size - k].mean())


def bootstrap_ci(values: np.ndarray, n: int = 10_000, seed: int = 0) -> tuple[float, float]:
    """95 % percentile-bootstrap interval of the mean."""
    v = np.asarray(values, dtype=float)
    if v.size == 0:
        return float("nan"), float("nan")
    rng = np.random.default_rng(seed)
    means = rng.choice(v, (n, v.size), replace=True).mean(axis=1)
    lo, hi = np.percentile(means, [2.5, 97.5])
    return float(lo), float(hi)


def seed_statistics(values: list[float]) -> dict[str, Any]:
    """Mean, standard deviation, IQM and the bootstrap interval over seeds (finite values only)."""
    v = np.array([x for x in values if x is not None and np.isfinite(x)], dtype=float)
    lo, hi = bootstrap_ci(v)
    return {
        "n": int(v.size),
        "mean": float(v.mean()) if v.size else float("nan"),
        "std": float(v.std(ddof=1)) if v.size > 1 else float("nan"),
        "iqm": iqm(v),
        "ci95": [lo, hi],
        "values": v.tolist(),
    }


def _seed(run: Path) -> int | None:
    """The seed a run's ``config.yml`` records (None if it cannot be read)."""
    import yaml

    try:
        seed = (yaml.safe_load((run / "config.yml").read_text()) or {}).get("seed")
    except (OSError, yaml.YAMLError):
        return None
    return seed if isinstance(seed, int) else None


def plot_curves(curves: list[dict[str, Any]], env_id: str, metric: str, optimum: float | None) -> Any:
    """The metric against env steps and against wall-clock time, one line per run."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(11.0, 4.5), layout="constrained")
    ax_s, ax_w = fig.subplots(1, 2, sharey=True)
    for c in curves:
        # EcoAccel's fuel of an episode that stopped short of the target is not a point on its curve.
        rows = [
            r
            for r in c["checkpoints"]
            if r[metric] is not None and np.isfinite(r[metric]) and r.get("success") != 0.0
        ]
        name = Path(c["run"]).name
        seed = _seed(Path(c["run"]))
        if seed is not None and f"s{seed}" not in name and f"seed{seed}" not in name:
            name = f"{name} (seed {seed})"
        ax_s.plot([r["steps"] for r in rows], [r[metric] for r in rows], "o-", ms=3, lw=1.2, label=name)
        ax_w.plot([r["wall_s"] / 60 for r in rows], [r[metric] for r in rows], "o-", ms=3, lw=1.2, label=name)
    for ax in (ax_s, ax_w):
        if optimum is not None:
            ax.axhline(optimum, color="k", ls="--", lw=1.0, label=f"optimum {optimum:.3f}")
        ax.grid(True, lw=0.3, alpha=0.6)
    ax_s.set_xlabel("env steps")
    ax_w.set_xlabel("wall-clock time (min, 2 shared cores)")
    cycle = next((c.get("cycle") for c in curves if c.get("cycle")), None)
    where = f"the whole {cycle.upper()}" if cycle else "the nominal episode (reached only)"
    ax_s.set_ylabel(f"{metric} on {where}")
    ax_s.legend(fontsize=8)
    fig.suptitle(f"{env_id}: learning curves of each seed (every checkpoint, deterministic policy)")
    return fig


SCORED = ("time_to_target_s", "fuel_g", "success", "violation_steps")
"""The stored metrics of a checkpoint that its fraction of the optimum is computed from."""


def curves_json_problem(data: Any) -> str | None:
    """What makes ``data`` unusable as a ``curves.json`` for :func:`rescore` (None: nothing)."""
    if not isinstance(data, dict) or not isinstance(data.get("env_id"), str):
        return "it must be an object with an env_id"
    runs = data.get("runs")
    if not (isinstance(runs, list) and runs and all(isinstance(r, dict) for r in runs)):
        return "runs must be a non-empty list of runs"
    for r in runs:
        rows = r.get("checkpoints")
        if not (isinstance(r.get("run"), str) and isinstance(rows, list) and rows):
            return "every run needs its run directory and a non-empty list of checkpoints"
        for row in rows:
            if not (isinstance(row, dict) and _is_number(row.get("steps")) and _is_number(row.get("wall_s"))):
                return "every checkpoint needs its steps and wall_s"
            bad = [k for k in SCORED if not (row.get(k) is None or _is_number(row[k]))]
            if bad:
                return f"{bad[0]} must be a number or null, got {row[bad[0]]!r} (at {row['steps']} steps)"
    return None


def _is_number(x: Any) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def rescore(curves: list[dict[str, Any]], env_id: str) -> list[dict[str, Any]]:
    """``curves`` (a ``curves.json``'s ``runs``) with every checkpoint's fraction of today's shipped optimum.

    The episodes are not driven again: each checkpoint's stored metrics are scored against the
    optimum as :func:`run_curve` scores them (for figures whose runs are gone when an optimum moves).
    """
    from agents.evaluate import gym_task
    from agents.optimize.reference import fraction_of_optimum

    task = gym_task(env_id)
    out = []
    for c in curves:
        rows = []
        for r in c["checkpoints"]:
            m = {k: float("nan") if r.get(k) is None else float(r[k]) for k in SCORED}
            rows.append({**r, "fraction_of_optimum": fraction_of_optimum(task, m, c.get("cycle"))})
        out.append({**c, "checkpoints": rows})
    return out


def main(argv: list[str] | None = None) -> int:
    """Curves and seed statistics of the given runs."""
    p = argparse.ArgumentParser(prog="python -m agents.curves", description=__doc__.splitlines()[0])
    p.add_argument("runs", nargs="*", help="run directories of cvpst train (one per seed)")
    p.add_argument("--env", required=True)
    p.add_argument("--out", required=True)
    p.add_argument(
        "--from-json",
        default=None,
        metavar="CURVES_JSON",
        help="instead of runs: the curves of an earlier curves.json, re-scored against today's shipped "
        "optimum (the episodes are not driven again)",
    )
    args = p.parse_args(argv)
    if bool(args.runs) == (args.from_json is not None):
        p.error(f"give run directories or --from-json, not both or neither (got runs={args.runs}, "
                f"--from-json={args.from_json})")  # fmt: skip
    from agents.evaluate import gym_task
    from agents.optimize.reference import load
    from cvpst_gym.atomic import output_dir, save_figure

    task = gym_task(args.env)
    metric = "time_to_target_s" if task == "accel" else "fuel_g"
    if args.from_json is not None:
        try:
            old = json.loads(Path(args.from_json).read_text())
        except (OSError, ValueError) as exc:
            p.error(f"--from-json must be a readable curves.json, got {args.from_json} ({exc})")
        problem = curves_json_problem(old)
        if problem:
            p.error(f"--from-json {args.from_json} is not a curves.json of agents.curves: {problem}")
        if old["env_id"] != args.env:
            p.error(f"--from-json {args.from_json} holds curves of {old['env_id']!r}, not --env {args.env}")
        curves = rescore(old["runs"], args.env)
    else:
        for r in args.runs:  # each run must have a curve to draw before any episode is driven
            if not checkpoints(Path(r)):
                p.error(
                    f"run {r} has no checkpoints ({Path(r) / 'checkpoints'}/<algo>_<steps>_steps.zip): "
                    f"train it with --checkpoint-freq below its --timesteps"
                )
        curves = [run_curve(Path(r), args.env) for r in args.runs]
    finals = [c["checkpoints"][-1] for c in curves if c["checkpoints"]]
    summary = {
        "env_id": args.env,
        "metric": metric,
        "final": {k: seed_statistics([f[k] for f in finals]) for k in (metric, "fraction_of_optimum")},
        "final_success": [f["success"] for f in finals],
        "final_violation_steps": [f["violation_steps"] for f in finals],
        "final_time_in_band": [f.get("time_in_band") for f in finals],
        "runs": curves,
    }
    opt = load(task, next((c["cycle"] for c in curves if c.get("cycle")), None))
    with output_dir(Path(args.out), "python -m agents.curves") as staging:
        (staging / "curves.json").write_text(strict_json.dumps(summary) + "\n")
        fig = plot_curves(curves, args.env, metric, None if opt is None else float(opt[0]["replayed"]))
        save_figure(fig, staging / "learning_curves.png", dpi=110)
    print(json.dumps(summary["final"], indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
