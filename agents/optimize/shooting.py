"""Accel-v0 and EcoAccel-v0: the nominal episode's optimum by cross-entropy shooting on the actions.

The decision is the whole action sequence of the nominal episode (one ``(ratio rate, pedal)`` row
per 0.1 s step). Shooting starts from the best of the baselines' own sequences (each baseline
driven once in the env, its actions recorded) and of the ``extra_starts`` (shorter EcoAccel
budgets' optima, the episodes of agents given with ``cvpst optimize --start``), and improves it
with the cross-entropy method (CEM): each iteration draws a population of sequences around the
current mean, scores every one in one batch of the native vector env (the same compiled step as
``gym.make``), and moves the mean to the elite. The perturbation lives on knots every
``knot_steps`` steps, linear in between, so a population of a few hundred explores a smooth,
low-dimensional family; a last pass refines single steps. The best sequence ever scored is kept,
so the result is never worse than the start.

Scores (lower is better), from the env's own ``info`` at the step the episode ends:

* Accel: the located time to the target (``info["target_time_s"]``), plus one second per step
  with a violation (engine over the redline or belt slip), plus 100 s if the target is missed;
* EcoAccel: the fuel to the target in g, plus 10 g per violation step, plus 1000 g for a miss of
  the budget (the env's ``time_limit_s``).

The EcoAccel fuel-vs-time front repeats the optimisation for a list of budgets
(:func:`agents.optimize.run.front_points`).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

Progress = Callable[[int, int], None]
"""``progress(done, total)``, called after each CEM iteration."""

VIOLATION_COST = {"accel": 1.0, "eco_accel": 10.0}
MISS_COST = {"accel": 100.0, "eco_accel": 1000.0}


@dataclass
class Scores:
    """Per-sequence results of one batch, taken at the step each episode ended."""

    time_s: np.ndarray
    fuel_g: np.ndarray
    violations: np.ndarray
    success: np.ndarray
    steps: np.ndarray

    def objective(self, task: str) -> np.ndarray:
        """The score CEM minimises (module docstring)."""
        base = np.where(self.success, self.time_s if task == "accel" else self.fuel_g, 0.0)
        return base + VIOLATION_COST[task] * self.violations + MISS_COST[task] * (~self.success)


@dataclass
class ShootingResult:
    """The best sequence found and how it was found."""

    actions: np.ndarray
    objective: float
    start: str
    start_objective: float
    history: list[float] = field(default_factory=list)
    evaluations: int = 0


def make_vec(env_id: str, n: int, env_kwargs: dict[str, Any] | None = None) -> Any:
    """The native vector env of ``env_id`` with ``n`` cars."""
    import gymnasium as gym

    import cvpst_gym  # noqa: F401

    return gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", **(env_kwargs or {}))


def score_batch(venv: Any, actions: np.ndarray, seed: int = 0) -> Scores:
    """Drive ``actions`` ``(T, n, 2)`` through the ``n`` cars of ``venv`` from one nominal reset.

    Each car's episode ends at its first terminated/truncated step; its row past ``T`` repeats
    the last action (an episode longer than the sequence).
    """
    n = venv.num_envs
    steps_max = venv.unwrapped.params.max_episode_steps
    _, info = venv.reset(seed=seed)
    time_s = np.full(n, np.nan)
    fuel = np.zeros(n)
    viol = np.zeros(n)
    success = np.zeros(n, dtype=bool)
    steps = np.zeros(n, dtype=np.int64)
    done = np.zeros(n, dtype=bool)
    fuel0 = np.asarray(info["fuel_g"], dtype=float).copy()
    for t in range(steps_max + 1):
        a = actions[min(t, len(actions) - 1)]
        _, _, term, trunc, info = venv.step(a)
        live = ~done
        viol += live & ((info["constraint_overspeed"] > 0) | (info["belt_slip"] > 0))
        end = live & (term | trunc)
        if end.any():
            reached = end & (info["target_reached"] > 0)
            time_s[reached] = info["target_time_s"][reached]
            success |= reached
            fuel[end] = info["fuel_g"][end] - fuel0[end]
            steps[end] = t + 1
            done |= end
        if done.all():
            break
    return Scores(time_s, fuel, viol, success, steps)


def record_controller(env_id: str, controller: Any, env_kwargs: dict[str, Any] | None = None) -> np.ndarray:
    """The action sequence ``(T, 2)`` a controller plays on the nominal episode (until it ends)."""
    venv = make_vec(env_id, 1, env_kwargs)
    obs, _ = venv.reset(seed=0)
    rows = []
    for _ in range(venv.unwrapped.params.max_episode_steps + 1):
        a, _ = controller.predict(obs, deterministic=True)
        a = np.asarray(a, dtype=np.float32).reshape(1, 2)
        rows.append(a[0].copy())
        obs, _, term, trunc, _ = venv.step(a)
        if term[0] or trunc[0]:
            break
    venv.close()
    return np.array(rows, dtype=np.float32)


def knot_basis(n_steps: int, knot_steps: int) -> np.ndarray:
    """Piecewise-linear interpolation matrix ``(n_steps, n_knots)`` with knots every ``knot_steps``."""
    knots = np.arange(0, n_steps - 1 + knot_steps, knot_steps, dtype=float)
    knots[-1] = max(knots[-1], n_steps - 1)
    eye = np.eye(len(knots))
    t = np.arange(n_steps, dtype=float)
    return np.stack([np.interp(t, knots, eye[k]) for k in range(len(knots))], axis=1)


def cem(
    env_id: str,
    task: str,
    start: np.ndarray,
    *,
    env_kwargs: dict[str, Any] | None = None,
    free: tuple[bool, bool] = (True, True),
    knot_steps: int = 5,
    sigma: float = 0.15,
    population: int = 128,
    iterations: int = 30,
    elite_frac: float = 0.125,
    seed: int = 0,
    progress: Progress | None = None,
    venv: Any = None,
    window: tuple[int, int] | None = None,
    deadline: float | None = None,
) -> tuple[np.ndarray, float, list[float], int]:
    """Cross-entropy method around ``start`` ``(T, 2)``; the best sequence and its score.

    ``free`` says which action component is perturbed (ratio rate, pedal), ``window`` which steps
    ``[first, last)`` (default all); past ``deadline`` (``time.perf_counter()``) it stops after
    at least 4 iterations. Returns
    ``(best actions, best objective, best objective after each iteration, sequences scored)``.
    """
    rng = np.random.default_rng(seed)
    start = np.asarray(start, dtype=np.float64)
    lo, hi = window or (0, len(start))
    lo, hi = max(0, lo), min(len(start), hi)
    basis = np.zeros((len(start), 0))
    if hi > lo:
        sub = knot_basis(hi - lo, knot_steps)
        basis = np.zeros((len(start), sub.shape[1]))
        basis[lo:hi] = sub
    dims = [j for j in (0, 1) if free[j]]
    mean = np.zeros((basis.shape[1], len(dims)))
    std = np.full_like(mean, sigma)
    own = venv is None
    venv = venv or make_vec(env_id, population, env_kwargs)
    n_elite = max(2, int(round(elite_frac * population)))
    best, best_obj, history, scored = start.copy(), np.inf, [], 0
    for it in range(iterations):
        z = mean[None] + std[None] * rng.standard_normal((population, *mean.shape))
        z[0] = mean  # the mean itself is always scored
        if it == 0:
            z[0] = 0.0  # ... and, first, the start unperturbed
        seq = np.repeat(start[None], population, axis=0)
        seq[:, :, dims] += np.einsum("tk,pkd->ptd", basis, z)
        seq = np.clip(seq, -1.0, 1.0)
        obj = score_batch(venv, np.ascontiguousarray(seq.transpose(1, 0, 2)).astype(np.float32)).objective(
            task
        )
        scored += population
        order = np.argsort(obj)
        if obj[order[0]] < best_obj:
            best_obj, best = float(obj[order[0]]), seq[order[0]].copy()
        elite = z[order[:n_elite]]
        mean = elite.mean(axis=0)
        std = np.maximum(elite.std(axis=0), 0.1 * sigma)
        history.append(best_obj)
        if progress is not None:
            progress(it + 1, iterations)
        if deadline is not None and it >= 3 and time.perf_counter() > deadline:
            break
    if own:
        venv.close()
    return best.astype(np.float32), best_obj, history, scored


REDLINE_MARGINS_RPM = (10.0, 20.0, 30.0, 50.0, 80.0)
"""Further starts: the redline hold this far under the redline. On a car the redline hold was not
tuned on, its hold crosses the redline for a step or two (a violation), and a violation-free start
close to it lets the search keep its speed (the design sweep's designs, docs/sweeps.md)."""


def starts(
    env_id: str, env_kwargs: dict[str, Any] | None = None, redline_margins: bool = False
) -> dict[str, np.ndarray]:
    """Every reach-speed baseline's recorded sequence on the nominal episode, by name.

    With ``redline_margins`` (Accel-v0), also the redline hold at each margin of
    :data:`REDLINE_MARGINS_RPM` under the redline. Not for EcoAccel-v0: there the best start by
    objective is not the best place to search from (tried: the front fell at some budgets and rose
    at 10 s, 35.44 g against 34.73 g), so its starts stay the baselines, the shorter budgets and
    the agents given with ``cvpst optimize --start``.
    """
    from agents.baselines import BASELINES, RedlineHold
    from cvpst_gym.units import RAD_S_PER_RPM

    venv = make_vec(env_id, 1, env_kwargs)
    params = venv.unwrapped.params
    venv.close()
    out = {name: record_controller(env_id, cls(params), env_kwargs) for name, cls in BASELINES.items()}
    redline_rpm = params.powertrain.engine.max_speed / RAD_S_PER_RPM
    for margin in REDLINE_MARGINS_RPM if redline_margins else ():
        hold = RedlineHold(params, engine_speed_rpm=redline_rpm - margin)
        out[f"redline-{margin:g}rpm"] = record_controller(env_id, hold, env_kwargs)
    return out


PASSES = {
    "accel": ((15, 1, 0.6, 60), (30, 1, 0.1, 40), (0, 5, 0.03, 30)),
    "eco_accel": ((0, 10, 0.3, 60), (0, 5, 0.1, 60), (0, 1, 0.03, 40)),
}
"""CEM passes per task: (steps perturbed, counted from the end, 0 = all; knot spacing; σ; iterations).

Accel: the redline hold is right until the last ~1.5 s (notes/optimum.md), where dropping the
ratio hands the engine's kinetic energy to the car; so the tail first, then small changes
everywhere. EcoAccel: the whole throttle and ratio sequence, coarse to fine."""


def optimize_reach(
    env_id: str,
    *,
    env_kwargs: dict[str, Any] | None = None,
    budget_s: float | None = None,
    effort: float = 1.0,
    population: int = 128,
    seed: int = 0,
    progress: Progress | None = None,
    extra_starts: dict[str, np.ndarray] | None = None,
) -> ShootingResult:
    """The nominal episode's optimum of Accel-v0 or EcoAccel-v0 (module docstring).

    ``extra_starts`` are further candidate starts beside the baselines (e.g. the optima of shorter
    EcoAccel budgets, feasible for a longer one).

    Starts from the baseline with the best score and runs the CEM passes of :data:`PASSES` (their
    iterations times ``effort``, at least 4 each). The result depends only on the inputs and
    ``seed``; ``budget_s``, if given, caps the wall time (each pass gets its share; then the
    result depends on the machine's speed).
    """
    venv = make_vec(env_id, population, env_kwargs)
    task = str(venv.unwrapped.params.task.name)
    if task not in VIOLATION_COST:
        venv.close()
        raise ValueError(f"shooting optimises Accel-v0 and EcoAccel-v0, got {env_id!r} (task {task!r})")
    seqs = starts(env_id, env_kwargs, redline_margins=task == "accel")
    seqs.update({k: np.array(v, dtype=np.float32) for k, v in (extra_starts or {}).items()})  # copies
    if task == "accel":
        for seq in seqs.values():
            seq[:, 1] = 1.0  # wide open throttle throughout: traction control trims the torque
    first = {}
    for name, seq in seqs.items():
        batch = np.repeat(seq[:, None, :], population, axis=1)
        first[name] = float(score_batch(venv, batch).objective(task)[0])
    name0 = min(first, key=lambda k: first[k])
    best = seqs[name0]
    free = (True, False) if task == "accel" else (True, True)
    passes = PASSES[task]
    iters = [max(4, int(round(n * effort))) for *_, n in passes]
    total = sum(iters)
    start = time.perf_counter()
    history: list[float] = []
    scored, obj, done = 0, first[name0], 0
    for k, ((tail, knot_steps, sigma, _), n_iter) in enumerate(zip(passes, iters, strict=True)):

        def tick(i: int, n: int, done: int = done) -> None:
            if progress is not None:
                progress(done + i, total)

        window = (len(best) - tail, len(best)) if tail else None
        deadline = None if budget_s is None else start + budget_s * (k + 1) / len(passes)
        best, obj, hist, n = cem(
            env_id, task, best, free=free, knot_steps=knot_steps, sigma=sigma, population=population,
            iterations=n_iter, seed=seed + k, progress=tick, venv=venv, window=window, deadline=deadline,
        )  # fmt: skip
        history += hist
        scored += n
        done += n_iter
    venv.close()
    return ShootingResult(best, obj, name0, first[name0], history, scored)
