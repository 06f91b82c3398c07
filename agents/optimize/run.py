"""``cvpst optimize``: the optimum of a task's nominal episode, replayed, written to a folder.

``optimize(env_id, cycle=None, budget_s=None, out=DIR)`` checks its inputs before any work (one
``ValueError`` naming the field, the value and the rule; the command exits 2), runs the method of
the task (:mod:`agents.optimize.shooting`, :mod:`agents.optimize.cycle_dp`), replays the sequence
in the env (:func:`agents.optimize.replay.replay`) and writes :mod:`agents.optimize.result`'s
folder. The value a user reads is always the replay's.
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path
from typing import Any

import numpy as np

from agents.optimize import result as res
from agents.optimize import shooting as sh
from agents.optimize.bounds import accel_time_bound
from agents.optimize.replay import replay

FRONT_BUDGETS_S = (9.0, 10.0, 11.0, 12.0, 13.0, 14.0, 15.0)
"""Time budgets of the EcoAccel fuel-vs-time front, s."""

SHOOTING_ASSUMPTIONS = (
    "nominal episode only (standstill, level road, the registered wind and payload): the env is "
    "deterministic, so one action sequence is the whole policy",
    "decision: one (ratio rate, pedal) action per 0.1 s step, held over the step, as any agent acts",
    "method: cross-entropy shooting started from the best of the baselines' own sequences (and of the "
    "agents given with --start); the value is the sequence replayed in the env, an upper bound on "
    "the true optimum",
    "lower bound: Accel, the relaxation of agents.optimize.bounds (grip; at each speed the most power "
    "any ratio and gear passes at full load; the storable rotational energy given back where a joule "
    "saves the most time, each joule once); EcoAccel: none",
    "a step with the engine over the redline or belt slip is penalised (1 s or 10 g each), so the "
    "optimum has none",
)
ACCEL_ASSUMPTIONS = (
    "Accel: wide-open throttle throughout (traction control trims torque at the grip limit)",
)


def task_name(env_id: str) -> str:
    """The task of a registered cvpst_gym id (ValueError for any other id)."""
    from agents.evaluate import gym_task
    from cvpst_gym.envs.registration import CYCLE_ENV_IDS, ENV_IDS

    ids = {**ENV_IDS, **CYCLE_ENV_IDS}
    if env_id not in ids:
        raise ValueError(f"--env must be one of {sorted(ids)}, got {env_id!r}")
    return gym_task(env_id)


def check_inputs(
    env_id: str, cycle: str | None, budget_s: float | None, out: str | Path | None, start: str | None = None
) -> str:
    """Validate every input before any work; returns the task."""
    task = task_name(env_id)
    if start is not None:
        if task == "cycle":
            raise ValueError(
                f"--start applies to the shooting of Accel-v0 and EcoAccel-v0 (the cycle DP searches every "
                f"state), got --start {start} for {env_id}"
            )
        from agents.load import parse_agents

        try:
            parse_agents(start)
        except ValueError as exc:
            msg = str(exc).replace("--agents", "--start")
            raise ValueError(msg if msg.startswith("--start") else f"--start: {msg}") from None
    if task == "cycle":
        from cvpst_gym.cycles import CYCLES as CYCLE_NAMES

        if cycle is None:
            raise ValueError(f"--cycle is required on {env_id}: one of {list(CYCLE_NAMES)}")
        if cycle not in CYCLE_NAMES:
            raise ValueError(f"--cycle must be one of {list(CYCLE_NAMES)}, got {cycle!r}")
    elif cycle is not None:
        raise ValueError(f"--cycle applies to cvpst_gym/Cycle-v0 only, got --cycle {cycle} for {env_id}")
    if budget_s is not None and task == "cycle":
        raise ValueError(
            f"--budget-s applies to the shooting of Accel-v0 and EcoAccel-v0 (the cycle DP runs over its "
            f"whole grid, ~4 min for UDDS on 2 cores), got --budget-s {budget_s:g} for {env_id}"
        )
    if budget_s is not None and not (math.isfinite(budget_s) and budget_s > 0):
        raise ValueError(f"--budget-s must be a finite number > 0, got {budget_s}")
    if out is not None:
        from cvpst_gym.cli import checks

        checks.output_folder("--out", out)
    return task


def agent_starts(env_id: str, spec: str | None) -> dict[str, np.ndarray]:
    """The nominal episode's action sequence of each agent of ``spec`` (``cvpst evaluate``'s ``--agents``).

    Keyed ``name`` or ``name:PATH``: further starts of the shooting beside the baselines (a learnt
    policy can sit nearer the optimum than any baseline, as the evolution strategy's EcoAccel
    policies did). Models are loaded and checked as ``cvpst evaluate`` loads them.
    """
    if spec is None:
        return {}
    from agents.load import load_models, make_agent, parse_agents

    parsed = parse_agents(spec)
    loaded = load_models(env_id, parsed)
    params = sh.make_vec(env_id, 1).unwrapped.params
    return {
        name if arg is None else f"{name}:{arg}": sh.record_controller(
            env_id, make_agent(name, arg, params, loaded)
        )
        for name, arg in parsed
    }


def _bar(total: int, desc: str, enabled: bool) -> Any:
    if not enabled:
        return None
    from tqdm.auto import tqdm

    return tqdm(total=total, desc=desc, unit="it")


def _ticker(bar: Any) -> sh.Progress | None:
    if bar is None:
        return None

    def tick(done: int, total: int) -> None:
        bar.total = total
        bar.n = done
        bar.refresh()

    return tick


def optimize_shooting(
    env_id: str,
    task: str,
    budget_s: float | None,
    progress: bool,
    effort: float = 1.0,
    population: int = 128,
    starts: dict[str, np.ndarray] | None = None,
) -> tuple[dict[str, Any], np.ndarray, dict[str, Any]]:
    """Accel/EcoAccel: the optimum, its sequence and (EcoAccel) the front's files.

    EcoAccel's optimum is the front's point at the registered budget (15 s). ``budget_s`` caps the
    wall time (EcoAccel: shared by the front's budgets). ``starts`` (:func:`agent_starts`) are
    candidate starts beside the baselines, for every budget.
    """
    t0 = time.perf_counter()
    params = sh.make_vec(env_id, 1).unwrapped.params  # the registered (nominal) task's
    extra: dict[str, Any] = {}
    if task == "eco_accel":
        each = None if budget_s is None else budget_s / len(FRONT_BUDGETS_S)
        pts, results = front_points(env_id, each, progress, effort, population, starts)
        if params.task.time_limit in results:
            r = results[params.task.time_limit]
        else:
            r = sh.optimize_reach(
                env_id, budget_s=each, effort=effort, population=population, extra_starts=starts
            )
        extra["front.json"] = res.strict_json.dumps(pts) + "\n"
        from agents.plots import plot_front

        base = {k: (v["time_to_target_s"], v["fuel_g"]) for k, v in baseline_metrics(env_id).items()}
        extra["front.png"] = plot_front(pts, env_id, base)
    else:
        bar = _bar(1, f"optimize {env_id}", progress)
        r = sh.optimize_reach(
            env_id, budget_s=budget_s, effort=effort, population=population, progress=_ticker(bar),
            extra_starts=starts,
        )  # fmt: skip
        if bar is not None:
            bar.close()
    metrics, _ = replay(env_id, r.actions)
    metric = res.METRICS[task]
    bound = None
    if task == "accel":
        bound = accel_time_bound(params)
    lb = None if bound is None else bound["time_s"]
    optimum: dict[str, Any] = {
        "env_id": env_id,
        "task": task,
        "metric": metric,
        "lower_bound": lb,
        "lower_bound_method": None if bound is None else {"relaxation (agents.optimize.bounds)": bound},
        "replayed": metrics[metric],
        "gap": None if lb is None else metrics[metric] / lb - 1.0,
        "method": f"cross-entropy shooting from the {r.start!r} start ({r.evaluations} sequences scored)",
        "start": {"agent": r.start, "objective": r.start_objective},
        "objective": r.objective,
        "assumptions": [*SHOOTING_ASSUMPTIONS, *(ACCEL_ASSUMPTIONS if task == "accel" else ())],
        "metrics": metrics,
        "env_kwargs": {},
    }
    if task == "eco_accel":
        optimum["front_file"] = "front.json"
    optimum["wall_time_s"] = time.perf_counter() - t0
    return optimum, r.actions, extra


def baseline_metrics(env_id: str) -> dict[str, dict[str, float]]:
    """Each reach-speed baseline's replayed metrics on the nominal episode."""
    return {name: replay(env_id, seq)[0] for name, seq in sh.starts(env_id).items()}


def front_points(
    env_id: str,
    budget_s: float | None,
    progress: bool,
    effort: float = 1.0,
    population: int = 128,
    starts: dict[str, np.ndarray] | None = None,
) -> tuple[list[dict[str, Any]], dict[float, sh.ShootingResult]]:
    """The EcoAccel front: for each budget of :data:`FRONT_BUDGETS_S`, the replayed optimum.

    Budgets run from the shortest; each also starts from the optima of the shorter ones (feasible
    for it), so a longer budget never ends with more fuel, and from ``starts``. Returns the points
    and the results.
    """
    bar = _bar(len(FRONT_BUDGETS_S), f"front {env_id}", progress)
    pts, results = [], {}
    found: dict[str, np.ndarray] = dict(starts or {})
    for b in FRONT_BUDGETS_S:
        kw = {"time_limit_s": b}
        r = sh.optimize_reach(
            env_id, env_kwargs=kw, budget_s=budget_s, effort=effort, population=population, extra_starts=found
        )
        m, _ = replay(env_id, r.actions, kw)
        ok = m["success"] > 0 and m["violation_steps"] == 0
        if ok:
            found[f"front {b:g} s"] = r.actions
        results[b] = r
        pts.append({
            "budget_s": b,
            "time_s": m["time_to_target_s"] if ok else None,
            "fuel_g": m["fuel_g"] if ok else None,
            "start": r.start,
            "violation_steps": m["violation_steps"],
        })  # fmt: skip
        if bar is not None:
            bar.update(1)
    if bar is not None:
        bar.close()
    return pts, results


def optimize_cycle(
    env_id: str, cycle: str, progress: bool
) -> tuple[dict[str, Any], np.ndarray, dict[str, Any]]:
    """Cycle-v0: the DP optimum of one whole cycle, replayed (over its whole grid: no time budget)."""
    from agents.optimize import cycle_dp

    t0 = time.perf_counter()
    bar = _bar(1, f"optimize {env_id} {cycle}", progress)
    r = cycle_dp.optimize_cycle(cycle, progress=_ticker(bar))
    if bar is not None:
        bar.close()
    kw = {"cycle": cycle}
    metrics, _ = replay(env_id, r["actions"], kw)
    dp_value = float(r["fuel_g"])
    optimum = {
        "env_id": env_id,
        "task": "cycle",
        "cycle": cycle,
        "metric": "fuel_g",
        "lower_bound": None,
        "dp_value": dp_value,
        "dp_replay_difference": metrics["fuel_g"] / dp_value - 1.0 if dp_value > 0 else None,
        "replayed": metrics["fuel_g"],
        "gap": None,
        "method": "dynamic programming with the trace imposed, the env's own step as stage model "
        "(agents.optimize.cycle_dp); its value is a real trajectory's fuel, an upper bound on the "
        "true optimum, so there is no lower bound",
        "assumptions": list(r["assumptions"]),
        "metrics": metrics,
        "env_kwargs": kw,
        "dp": {k: v for k, v in r.items() if k not in ("actions", "lower_bound", "fuel_g", "assumptions")},
        "wall_time_s": time.perf_counter() - t0,
    }
    return optimum, np.asarray(r["actions"], dtype=np.float32), {}


def optimize(
    env_id: str,
    cycle: str | None = None,
    budget_s: float | None = None,
    out: str | Path | None = None,
    progress: bool = False,
    effort: float = 1.0,
    population: int = 128,
    start: str | None = None,
) -> dict[str, Any]:
    """Optimise, replay and (with ``out``) write the folder; returns ``optimum.json``'s content.

    ``effort`` scales the shooting's iterations and ``population`` is its batch (tests use small
    ones); ``budget_s`` caps the
    wall time (None: no cap, and the result is the same on every machine). ``start`` names agents
    (``cvpst evaluate``'s ``--agents`` syntax) whose nominal episodes are further starts of the
    shooting (:func:`agent_starts`).
    """
    task = check_inputs(env_id, cycle, budget_s, out, start)
    if not (math.isfinite(effort) and effort > 0):
        raise ValueError(f"effort must be a finite number > 0, got effort={effort}")
    if task == "cycle":
        assert cycle is not None
        optimum, actions, extra = optimize_cycle(env_id, cycle, progress)
    else:
        starts = agent_starts(env_id, start)  # models loaded and checked before the search
        optimum, actions, extra = optimize_shooting(
            env_id, task, budget_s, progress, effort, population, starts
        )
        optimum["extra_starts"] = sorted(starts)
    if out is not None:
        res.write(out, optimum, actions, extra)
    return {**optimum, "actions_file": res.ACTIONS_FILE}


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The arguments of ``cvpst optimize``."""
    p.add_argument(
        "--env", required=True, help="cvpst_gym/Accel-v0, cvpst_gym/EcoAccel-v0 or cvpst_gym/Cycle-v0"
    )
    p.add_argument("--cycle", default=None, help="drive cycle (Cycle-v0 only): udds, hwfet, us06, wltc_3b")
    p.add_argument(
        "--budget-s",
        type=float,
        default=None,
        help="cap on the shooting's wall time on Accel-v0 and EcoAccel-v0, s (default: none; the result is "
        "then machine-independent; the Cycle-v0 DP has no cap)",
    )
    p.add_argument(
        "--start",
        default=None,
        metavar="AGENTS",
        help="Accel/EcoAccel: agents (as evaluate's --agents, e.g. es:agents/models/es_ecoaccel.zip) "
        "whose nominal episodes the shooting may also start from, beside the baselines",
    )
    p.add_argument("--out", required=True, help="output folder (replaced atomically when done)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def run_from_args(args: argparse.Namespace) -> int:
    """Run ``cvpst optimize``; print the optimum's line; return the exit code."""
    opt = optimize(
        args.env, args.cycle, args.budget_s, args.out, progress=not args.no_progress, start=args.start
    )
    what = opt["metric"]
    lb = "none" if opt["lower_bound"] is None else f"{opt['lower_bound']:.4g}"
    print(f"{opt['env_id']}{' ' + opt['cycle'] if opt.get('cycle') else ''}: {what} replayed "
          f"{opt['replayed']:.4g}, lower bound {lb}; wrote {args.out}")  # fmt: skip
    return 0
