"""Evaluate agents on the same episodes: ``cvpst evaluate`` (or ``python -m agents.evaluate``).

Every agent (a baseline of :mod:`agents.baselines`, or a trained PPO, SAC, TD3 or ES model acting
through :class:`agents.act.DeterministicActor`, SB3's deterministic ``predict`` without its per-call
checks) acts on the registered env's **default task**, in the native vector env with one car per
episode: episode ``i`` is reset with seed ``seed + i``, so every agent sees the same episodes. Two
sets are run:

* ``nominal`` — the task as registered (standstill, level road, 10 km/h headwind, no payload; the
  env is deterministic, so all nominal episodes are the same);
* ``randomized`` — the same task with the start drawn at each reset (:data:`RANDOMIZE`: grade,
  payload, wind and initial speed), the draws fixed by the seeds.

On the drive-cycle env (``cvpst_gym/Cycle-v0``) the sets are the cycles instead (``--cycles``,
default all four shipped): each agent drives each **whole** cycle from its start, the registered
car and road (the env is deterministic, so one episode per cycle is the default), and the table
per cycle has the drive-cycle metrics (:data:`agents.metrics.CYCLE_SUMMARY_KEYS`: L/100 km, mpg,
tracking RMS, time inside the ±2 km/h band, engine efficiency, step-up shifts, constraint counts),
and a second table says where the fuel goes (:func:`agents.metrics.fuel_by_phase`: the fuel burnt
while the trace rises, cruises, falls and rests, and how often a closed throttle got the fuel cut).

Outputs in ``--out``: ``results.json`` (per-episode metrics and mean ± std, :mod:`agents.metrics`),
``results.md`` (the tables), ``trajectories.png`` (speed, engine speed, variator ratio, throttle
against time, first nominal episode of each agent) and ``operating_points.png`` (the same
episodes on the BSFC map); on a drive cycle ``trajectories_<cycle>.png`` per cycle (target and
agents' speed, tracking error, engine speed and total ratio against time). ``--results-md FILE``
writes/updates this env's section of a Markdown file (``docs/results.md``) between markers,
leaving the rest of the file alone.

The pieces live in their own modules, re-exported here: :mod:`agents.load` (the ``--agents``
list, trained models and :class:`~agents.load.ModelAgent`), :mod:`agents.runner` (the episodes:
:func:`~agents.runner.run_episodes`, :func:`~agents.runner.run_agent`,
:func:`~agents.runner.aggregate`) and :mod:`agents.report` (tables, JSON, plots). This module is the
command: the episode sets, the checks of its input, and the loop over sets and agents.

The ``--out`` folder is assembled beside its target and swapped in whole
(:func:`cvpst_gym.atomic.output_dir`), so a killed run leaves the previous complete output or
none, and a rerun never mixes new tables with old plots; ``results.json`` is strict JSON (a
metric that is NaN, e.g. the time to target of a miss, is ``null`` with a ``<key>_reason``).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

import numpy as np

from agents.load import ModelAgent, agent_labels, load_models, make_agent, parse_agents
from agents.optimize.reference import fraction_of_optimum
from agents.optimize.reference import load as load_optimum
from agents.report import (
    CYCLE_KEYS,
    FRACTION,
    JSON_REASONS,
    LABELS,
    TABLE_KEYS,
    format_markdown,
    update_markdown,
    write_outputs,
)  # fmt: skip
from agents.runner import aggregate, run_agent, run_episodes

__all__ = [
    "DEFAULT_AGENTS", "JSON_REASONS", "LABELS", "RANDOMIZE", "ModelAgent", "aggregate", "evaluate",
    "format_markdown", "load_models", "main", "make_agent", "parse_agents", "run_agent", "run_episodes",
    "update_markdown", "write_outputs",
]  # fmt: skip

RANDOMIZE: dict[str, list[float]] = {
    "grade_percent": [-3.0, 5.0],
    "payload_kg": [0.0, 300.0],
    "wind_kmh": [-20.0, 30.0],
    "initial_speed_kmh": [0.0, 30.0],
}
"""Ranges of the randomised episodes (reset options of the env, drawn uniformly). Rolling starts
below ~6 km/h begin at rc_max in first gear (``cvpst_gym.envs.state.initial_ratio``)."""

DEFAULT_AGENTS = {"reach": "redline,thesis-bfe,ool", "cycle": "cycle-tracker"}
"""``--agents`` when not given, per kind of env."""


def gym_task(env_id: str) -> str:
    """The task keyword ``env_id`` is registered with (``accel``, ``eco_accel``, ``cycle``)."""
    import gymnasium as gym

    import cvpst_gym  # noqa: F401

    return str(gym.spec(env_id).kwargs.get("task"))


def is_cycle_env(env_id: str) -> bool:
    """True if ``env_id`` is registered with the drive-cycle task."""
    return gym_task(env_id) == "cycle"


def parse_cycles(spec: str | None) -> list[str]:
    """``"udds,us06"`` → ``["udds", "us06"]`` (None: all four shipped cycles)."""
    from cvpst_gym.cycles import CYCLES

    if spec is None:
        return list(CYCLES)
    names = list(dict.fromkeys(s.strip() for s in spec.split(",") if s.strip()))
    bad = [n for n in names if n not in CYCLES]
    if bad or not names:
        raise ValueError(f"cycles must be a comma list of {list(CYCLES)}, got {spec!r}")
    return names


def check_inputs(
    env_id: str, seed: int, out: str | Path | None, results_md: str | Path | None, random_episodes: int | None
) -> None:
    """Refuse a bad env id, seed or output path before any episode runs (named as the CLI options)."""
    from cvpst_gym.cli import checks

    checks.env_id("--env", env_id)
    checks.int_in_range("--seed", seed, 0, 2**31 - 1)
    if random_episodes is not None:
        checks.int_at_least("--random-episodes", random_episodes, 0)
    if out is not None:
        checks.output_folder("--out", out)
    if results_md is not None:
        checks.output_file("--results-md", results_md)


def evaluate(
    env_id: str,
    agents: str | None = None,
    episodes: int | None = None,
    seed: int = 0,
    out: str | Path | None = None,
    random_episodes: int | None = None,
    results_md: str | Path | None = None,
    plots: bool = True,
    progress: bool = True,
    cycles: str | None = None,
    env_kwargs: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """Evaluate every agent of ``agents`` on the same episodes (module docstring).

    Reach-speed envs: ``episodes`` nominal (default 10) and ``random_episodes`` randomised
    (default ``episodes``). Drive-cycle env: ``episodes`` whole runs (default 1) of each cycle of
    ``cycles`` (default all four); no randomised set. ``env_kwargs`` are added to every set's env
    (e.g. ``{"window_s": 20.0}``: the first 20 s of each cycle, for quick checks).
    """
    check_inputs(env_id, seed, out, results_md, random_episodes)
    cycle_env = is_cycle_env(env_id)
    if not cycle_env and cycles is not None:
        raise ValueError(f"cycles apply to a drive-cycle env (cvpst_gym/Cycle-v0), got env {env_id!r}")
    if episodes is None:
        episodes = 1 if cycle_env else 10
    if episodes < 1:
        raise ValueError(f"episodes must be >= 1, got episodes={episodes}")
    parsed = parse_agents(agents or DEFAULT_AGENTS["cycle" if cycle_env else "reach"])
    sets: dict[str, tuple[dict[str, Any], int]]
    if cycle_env:
        if random_episodes:
            raise ValueError(
                f"random_episodes applies to the reach-speed envs, got random_episodes={random_episodes} "
                f"for {env_id!r}"
            )
        sets = {name: ({"cycle": name}, episodes) for name in parse_cycles(cycles)}
    else:
        n_rand = episodes if random_episodes is None else random_episodes
        sets = {"nominal": ({}, episodes)}
        if n_rand > 0:
            sets["randomized"] = ({"randomize": RANDOMIZE}, n_rand)
    loaded = load_models(env_id, parsed, env_kwargs)
    # The optimum is one sequence for the episode it was optimised on: none for randomised starts,
    # none for a cycle without a shipped optimum (the table says so instead of a row).
    task = gym_task(env_id)

    def optimised(set_name: str) -> bool:
        """True if the set's episodes are those an optimum is for (registered, not randomised)."""
        return set_name != "randomized" and not env_kwargs

    def defined(set_name: str, name: str) -> bool:
        if name != "optimal":
            return True
        return optimised(set_name) and load_optimum(task, set_name if cycle_env else None) is not None

    labels = dict(zip(parsed, agent_labels(parsed), strict=True))
    jobs = [(s, name, arg) for s in sets for name, arg in parsed if defined(s, name)]
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=len(jobs), desc=f"evaluate {env_id}", unit="run")
    results: dict[str, Any] = {"env_id": env_id, "seed": seed, "sets": {}}
    if cycle_env:
        from agents.obs_map import training_params

        results["cycle_band_kmh"] = training_params(env_id, {}).task.band * 3.6
    else:
        results["randomize"] = RANDOMIZE
    keys = CYCLE_KEYS if cycle_env else TABLE_KEYS
    traces: dict[str, dict[str, dict[str, np.ndarray]]] = {}
    for set_name, name, arg in jobs:
        kwargs, n = sets[set_name]
        label = labels[(name, arg)]
        recs, summaries = run_agent(env_id, name, arg, n, seed, {**(env_kwargs or {}), **kwargs}, loaded)
        for s in summaries:  # of the optimum: nominal episodes and whole cycles as registered only
            f = fraction_of_optimum(task, s, set_name if cycle_env else None) if optimised(set_name) else None
            s[FRACTION] = float("nan") if f is None else f
        entry = results["sets"].setdefault(set_name, {"episodes": n, "agents": {}})
        entry["agents"][label] = {"summary": aggregate(summaries, keys), "episodes": summaries}
        if set_name != "randomized":
            traces.setdefault(set_name, {})[label] = recs[0].trace()
        if bar is not None:
            bar.update(1)
    if bar is not None:
        bar.close()
    md = format_markdown(results)
    if out is not None:
        write_outputs(Path(out), results, md, traces if plots else None, cycle_env)
    if results_md is not None:
        update_markdown(Path(results_md), env_id, md)
    results["markdown"] = md
    return results


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The evaluation command's arguments (``cvpst evaluate`` and ``python -m agents.evaluate``)."""
    p.add_argument("--env", required=True, help="env id, e.g. cvpst_gym/Accel-v0")
    p.add_argument(
        "--agents",
        default=None,
        help="comma list of redline, thesis-bfe, ool (reach-speed envs), cycle-tracker (Cycle-v0), "
        "optimal (the shipped optimum, nominal episodes and whole cycles), ppo:PATH, sac:PATH, td3:PATH, "
        "es:PATH (a trained model of that algorithm; default: the env's baselines)",
    )
    p.add_argument(
        "--episodes", type=int, default=None, help="nominal episodes per agent (default 10; 1 per cycle)"
    )
    p.add_argument(
        "--random-episodes", type=int, default=None, help="randomised episodes (default --episodes; Accel)"
    )
    p.add_argument(
        "--cycles", default=None, help="Cycle-v0: comma list of udds, hwfet, us06, wltc_3b (default all)"
    )
    p.add_argument("--seed", type=int, default=0, help="episode i uses seed + i")
    p.add_argument("--out", default=None, help="directory for results.json/.md and the PNGs")
    p.add_argument("--results-md", default=None, help="also write/update this env's section of this file")
    p.add_argument("--no-plots", action="store_true")
    p.add_argument("--no-progress", action="store_true")


def run_from_args(args: argparse.Namespace) -> int:
    """Run :func:`evaluate` from parsed arguments and print the tables."""
    res = evaluate(
        args.env,
        args.agents,
        episodes=args.episodes,
        seed=args.seed,
        out=args.out,
        random_episodes=args.random_episodes,
        results_md=args.results_md,
        plots=not args.no_plots,
        progress=not args.no_progress,
        cycles=args.cycles,
    )
    print(res["markdown"])
    return 0


def main(argv: list[str] | None = None) -> int:
    """``python -m agents.evaluate``."""
    p = argparse.ArgumentParser(prog="python -m agents.evaluate", description=__doc__.splitlines()[0])
    add_arguments(p)
    return run_from_args(p.parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
