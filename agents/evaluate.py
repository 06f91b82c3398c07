"""Evaluate agents on the same episodes: ``cvpst evaluate`` (or ``python -m agents.evaluate``).

Every agent (a baseline of :mod:`agents.baselines` or a trained PPO model) acts through SB3's
``predict`` on the registered env's **default task**, in the native vector env with one car per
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
tracking RMS, time inside the ±2 km/h band, engine efficiency, step-up shifts, constraint counts).

Outputs in ``--out``: ``results.json`` (per-episode metrics and mean ± std, :mod:`agents.metrics`),
``results.md`` (the tables), ``trajectories.png`` (speed, engine speed, variator ratio, throttle
against time, first nominal episode of each agent) and ``operating_points.png`` (the same
episodes on the BSFC map); on a drive cycle ``trajectories_<cycle>.png`` per cycle (target and
agents' speed, tracking error, engine speed and total ratio against time). ``--results-md FILE``
writes/updates this env's section of a Markdown file (``docs/results.md``) between markers,
leaving the rest of the file alone.

The ``--out`` folder is assembled beside its target and swapped in whole
(:func:`cvpst_gym.atomic.output_dir`), so a killed run leaves the previous complete output or
none, and a rerun never mixes new tables with old plots; ``results.json`` is strict JSON (a
metric that is NaN, e.g. the time to target of a miss, is ``null`` with a ``<key>_reason``).
"""

from __future__ import annotations

import argparse
import operator
import sys
from pathlib import Path
from typing import Any

import numpy as np

from agents.metrics import CYCLE_SUMMARY_KEYS, SUMMARY_KEYS, TRACE_KEYS, EpisodeRecorder
from agents.model_meta import ModelMeta, check_compatible, read_model_meta
from cvpst_gym import strict_json
from cvpst_gym.atomic import write_text

RANDOMIZE: dict[str, list[float]] = {
    "grade_percent": [-3.0, 5.0],
    "payload_kg": [0.0, 300.0],
    "wind_kmh": [-20.0, 30.0],
    "initial_speed_kmh": [0.0, 30.0],
}
"""Ranges of the randomised episodes (reset options of the env, drawn uniformly). Rolling starts
below ~6 km/h begin at rc_max in first gear (``cvpst_gym.envs.state.initial_ratio``)."""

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
}
"""Column label, unit and decimals per metric."""
CYCLE_DECIMALS = {"fuel_l_per_100km": 2, "fuel_g": 1}
"""Decimals of the drive-cycle tables where they differ from :data:`LABELS` (agents differ by ~1 %)."""
PERCENT = ("time_in_band",)
"""Metrics stored as fractions and shown in %."""
JSON_REASONS = {
    "time_to_target_s": "target speed not reached",
    "fuel_l_per_100km": "no distance driven",
    "engine_efficiency": "no fuel burnt",
    "belt_power_share": "engine never delivered power",
    "mean": "no episode has a finite value (n = 0)",
    "std": "no episode has a finite value (n = 0)",
}
"""Why a metric of results.json can be ``null`` (strict JSON: :mod:`cvpst_gym.strict_json`)."""
DEFAULT_AGENTS = {"reach": "redline,thesis-bfe,ool", "cycle": "cycle-tracker"}
"""``--agents`` when not given, per kind of env."""


class PPOAgent:
    """A trained PPO model with its observation normalisation (and residual baseline, if any).

    The metadata (:mod:`agents.model_meta`) comes from the ``<model>.json`` sidecar written by
    :func:`agents.train.export_model` or from the model's run directory (``config.yml``,
    ``best_vecnormalize.pkl``); a model with neither is refused.
    """

    def __init__(
        self, path: str | Path, params: Any, model: Any = None, meta: ModelMeta | None = None
    ) -> None:
        """Load ``path`` (.zip or run directory) for the env described by ``params``.

        ``model`` and ``meta``, if given, are the loaded model and its metadata (not read again).
        The policy sees the observation on its training env's scaling (:mod:`agents.obs_map`:
        a Cycle-v0 model trained on windows, evaluated on whole cycles); the residual baseline
        acts on the env's own observation.
        """
        from agents.obs_map import ObservationMap, training_params

        self.meta = meta or read_model_meta(path)
        if model is None:
            from stable_baselines3 import PPO

            model = PPO.load(str(self.meta.path), device="cpu")
        self.model = model
        self._map = ObservationMap(params, training_params(self.meta.env_id, self.meta.env_kwargs))
        norm = self.meta.obs_normalization
        self._norm = None
        if norm:
            self._norm = (
                np.asarray(norm["obs_mean"]),
                np.sqrt(np.asarray(norm["obs_var"]) + norm["epsilon"]),
                norm["clip_obs"],
            )
        self.residual = None
        if self.meta.residual:
            from agents.residual import Residual

            self.residual = Residual(self.meta.residual, params, self.meta.residual_scale)
        self.name = "ppo"

    def normalize(self, observation: np.ndarray) -> np.ndarray:
        """The observation as the policy saw it in training (VecNormalize statistics)."""
        if self._norm is None:
            return observation
        mean, std, clip = self._norm
        return np.clip((observation - mean) / std, -clip, clip).astype(np.float32)

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        """Env actions for raw observations (SB3's signature)."""
        obs = np.atleast_2d(np.asarray(observation, dtype=np.float32))
        seen = obs if self._map is None else self._map(obs)
        a, state = self.model.predict(self.normalize(seen), state, episode_start, deterministic)
        if self.residual is not None:
            a = self.residual.compose(obs, a, episode_start)
        a = np.clip(a, -1.0, 1.0).astype(np.float32)
        return (a[0] if np.ndim(observation) == 1 else a), state


def parse_agents(spec: str) -> list[tuple[str, str | None]]:
    """``"redline,ool,ppo:PATH"`` → ``[("redline", None), ("ool", None), ("ppo", "PATH")]``."""
    from agents.baselines import AGENTS as BASELINES

    out: list[tuple[str, str | None]] = []
    for item in (s.strip() for s in spec.split(",")):
        if not item:
            continue
        if item.startswith("ppo:"):
            out.append(("ppo", item[4:]))
        elif item in BASELINES:
            out.append((item, None))
        else:
            raise ValueError(f"agent must be one of {sorted(BASELINES)} or ppo:PATH, got {item!r}")
    if not out:
        raise ValueError("--agents must name at least one agent")
    return out


def make_agent(name: str, arg: str | None, params: Any, loaded: dict[str, Any] | None = None) -> Any:
    """The agent object for a parsed ``--agents`` entry (``loaded``: :func:`load_models`'s result)."""
    from agents.baselines import make_baseline

    if name != "ppo":
        return make_baseline(name, params)
    model, meta = (loaded or {}).get(arg, (None, None))
    return PPOAgent(arg, params, model, meta)


def load_models(
    env_id: str, parsed: list[tuple[str, str | None]], env_kwargs: dict[str, Any] | None = None
) -> dict[str, Any]:
    """Load every PPO model of ``parsed`` with its metadata, checked against ``env_id``'s spaces.

    Returns ``{PATH: (model, meta)}``; raises ``ValueError`` before any episode runs if a model
    has no metadata or was trained for another env id or other spaces.
    """
    paths = [arg for name, arg in parsed if name == "ppo" and arg is not None]
    if not paths:
        return {}
    metas = {p: read_model_meta(p) for p in paths}  # no metadata → refused before torch loads
    import gymnasium as gym
    from stable_baselines3 import PPO

    import cvpst_gym  # noqa: F401

    venv = gym.make_vec(env_id, num_envs=1, vectorization_mode="vector_entry_point", **(env_kwargs or {}))
    obs_space, act_space = venv.single_observation_space, venv.single_action_space
    venv.close()
    loaded = {}
    for p, meta in metas.items():
        model = PPO.load(str(meta.path), device="cpu")
        check_compatible(meta, model, env_id, obs_space, act_space)
        loaded[p] = (model, meta)
    return loaded


def run_episodes(
    env_id: str, agent_factory: Any, episodes: int, seed: int, env_kwargs: dict[str, Any] | None = None
) -> list[EpisodeRecorder]:
    """Run ``episodes`` episodes (one car each, seeds ``seed + i``) and record every step's info.

    ``agent_factory(params)`` builds the agent from the env's parameters. Each step copies only
    the quantities the recorders keep (:data:`agents.metrics.TRACE_KEYS`) into one preallocated
    array, so the loop costs little beside the env's step and the agent's ``predict``.
    """
    import gymnasium as gym

    import cvpst_gym  # noqa: F401

    venv = gym.make_vec(
        env_id, num_envs=episodes, vectorization_mode="vector_entry_point", **(env_kwargs or {})
    )
    params = venv.unwrapped.params
    agent = agent_factory(params)
    obs, info = venv.reset(seed=seed)
    keys = [k for k in TRACE_KEYS if k in info]
    values = operator.itemgetter(*keys)
    limit = params.max_episode_steps + 1
    trace = np.empty((limit + 1, len(keys), episodes))  # step (the reset first), quantity, episode
    trace[0] = values(info)
    length = np.ones(episodes, dtype=np.int64)  # rows of each episode: up to and with its last step
    done = np.zeros(episodes, dtype=bool)
    for t in range(1, limit + 1):
        action, _ = agent.predict(obs, deterministic=True)
        obs, _, term, trunc, info = venv.step(action)
        trace[t] = values(info)
        length += ~done
        done |= term | trunc
        if done.all():
            break
    venv.close()
    return [
        EpisodeRecorder.from_arrays(dict(zip(keys, trace[: length[i], :, i].T, strict=True)))
        for i in range(episodes)
    ]


def run_agent(
    env_id: str,
    name: str,
    arg: str | None,
    episodes: int,
    seed: int,
    env_kwargs: dict[str, Any] | None = None,
    loaded: dict[str, Any] | None = None,
) -> tuple[list[EpisodeRecorder], list[dict[str, float]]]:
    """One agent of ``--agents`` on one episode set: its episodes and their metrics.

    What :func:`evaluate` does for each row of its tables (``benchmarks/bench_cycle.py`` times it).
    ``name``/``arg`` are an entry of :func:`parse_agents`, ``loaded`` :func:`load_models`'s result.
    """
    recs = run_episodes(env_id, lambda p: make_agent(name, arg, p, loaded), episodes, seed, env_kwargs)
    return recs, [r.summary() for r in recs]


def aggregate(
    summaries: list[dict[str, float]], keys: tuple[str, ...] = SUMMARY_KEYS
) -> dict[str, dict[str, float]]:
    """Mean and standard deviation of each metric over episodes (NaNs, e.g. misses, left out)."""
    out = {}
    for k in keys:
        v = np.array([s[k] for s in summaries], dtype=float)
        f = v[np.isfinite(v)]
        out[k] = {
            "mean": float(f.mean()) if f.size else float("nan"),
            "std": float(f.std()) if f.size else float("nan"),
            "n": int(f.size),
        }
    return out


def is_cycle_env(env_id: str) -> bool:
    """True if ``env_id`` is registered with the drive-cycle task."""
    import gymnasium as gym

    import cvpst_gym  # noqa: F401

    return gym.spec(env_id).kwargs.get("task") == "cycle"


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
    jobs = [(s, name, arg) for s in sets for name, arg in parsed]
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
    keys = CYCLE_SUMMARY_KEYS if cycle_env else SUMMARY_KEYS
    traces: dict[str, dict[str, dict[str, np.ndarray]]] = {}
    for set_name, name, arg in jobs:
        kwargs, n = sets[set_name]
        label = name if arg is None else f"ppo ({Path(arg).name})"
        recs, summaries = run_agent(env_id, name, arg, n, seed, {**(env_kwargs or {}), **kwargs}, loaded)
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


def format_cycle_markdown(results: dict[str, Any]) -> str:
    """The drive-cycle tables of ``results`` (one per cycle)."""
    band = results["cycle_band_kmh"]
    lines = [f"### {results['env_id']}", ""]
    for cycle, entry in results["sets"].items():
        n = entry["episodes"]
        runs = "1 run" if n == 1 else f"{n} runs, seeds {results['seed']}…{results['seed'] + n - 1}"
        lines += [
            f"**{cycle}** — the whole cycle from its start, {runs} (registered car and road). "
            f"Band ±{band:g} km/h at every 0.1 s step end; violations are steps over a hard limit.",
            "",
            *_table(entry, CYCLE_SUMMARY_KEYS, CYCLE_DECIMALS),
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
            "that reached it; success is the fraction that did.",
            "",
        ]
        lines += _table(entry, SUMMARY_KEYS)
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


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The evaluation command's arguments (``cvpst evaluate`` and ``python -m agents.evaluate``)."""
    p.add_argument("--env", required=True, help="env id, e.g. cvpst_gym/Accel-v0")
    p.add_argument(
        "--agents",
        default=None,
        help="comma list of redline, thesis-bfe, ool (reach-speed envs), cycle-tracker (Cycle-v0), "
        "ppo:PATH (default: the env's baselines)",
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
