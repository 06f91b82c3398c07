"""The sweep YAML: read, validated field by field, and expanded into trials.

A design sweep (``kind: design``; the shipped ``sweep_design.yml``)::

    kind: design
    seed: 0                 # the draw of the designs
    num_samples: 64         # designs drawn from `search` (--num-samples overrides)
    include_thesis: true    # the thesis's car (cvpst.yml) as a trial of its own
    designs: []             # explicit designs besides the drawn ones: mappings of design inputs
    search:                 # design inputs: a value, a list (one drawn per design), or
      belt_share: {uniform: [0.25, 0.65]}   # {uniform: [lo, hi]}, {choice: [...]}
    controllers: [redline, ool]             # each design runs under each controller
    tasks: [accel, ecoaccel, udds, hwfet]
    optimal: {effort: 1.0, dp_ratio_points: 21}    # the `optimal` controller's search effort
    trials_per_task: 8      # most trials one Tune task runs in a row (fewer at the end of the sweep)

A training sweep (``kind: train``; ``sweep_train.yml``)::

    kind: train
    env: cvpst_gym/Accel-v0
    seeds: [1, 2, 3]
    timesteps: 30000
    algos: {ppo: {config: ppo_scratch.yml}, sac: {config: sac.yml}}
    search: {ppo: {learning_rate: [3.0e-4, 1.0e-3]}}   # per algorithm: hyperparameters
    num_samples: 1          # hyperparameter draws per algorithm and seed
    checkpoint_freq: 30000  # checkpoints for learning curves (python -m agents.curves); default: the end

Every bad field is one ``ValueError`` naming the file, the field, the value and the rule; the CLI
prints it and exits with status 2 before Ray starts. The expansion into trials
(:func:`design_trials`, :func:`train_trials`) is deterministic: the same file and seed give the
same trials in the same order, so a resumed sweep and a direct run agree.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from agents.algos import ALGOS, allowed_keys
from agents.hyperparams import check_section

__all__ = [
    "DESIGN_FIELDS",
    "SweepConfig",
    "TASKS",
    "design_trials",
    "load_sweep",
    "train_trials",
]

KINDS = ("design", "train")
TASKS = ("accel", "ecoaccel", "udds", "hwfet")
"""What a design trial drives: the 0–100 km/h run (Accel-v0), the EcoAccel-v0 run, whole UDDS and
HWFET (Cycle-v0)."""
CONTROLLERS = ("redline", "ool", "thesis-bfe", "optimal")
"""Controllers of a design trial: a reach-speed baseline (the cycles are then driven by the
cycle tracker) or ``optimal`` (shooting on the reach-speed runs, DP on the cycles)."""

DESIGN_FIELDS: dict[str, tuple[str, str]] = {
    "rt_max": ("number", "largest CVPST ratio"),
    "rt_min": ("number", "smallest CVPST ratio (design case 0 only)"),
    "rc_max": ("number", "largest variator ratio"),
    "rc_min": ("number", "smallest variator ratio"),
    "crossover": ("number", "crossover coefficient c0, 0 < c0 < 1"),
    "belt_share": ("number", "belt torque share at rc_max, 0 < Tb% < 1"),
    "belt_torque": ("number", "belt torque capacity, N·m (the design's Tbmax and the car's belt)"),
    "rto_max": ("number", "largest overall ratio"),
    "rto_min": ("number", "smallest overall ratio (overdrive step-up mode)"),
    "final_drive": ("number", "final drive ratio (the design's and the car's)"),
    "max_speed_kmh": ("number", "target speed of the cruise step-up mode, km/h"),
    "step_up_mode": ("text", "overdrive or cruise"),
    "continuity_remedy": ("text", "raise_rst2 or lower_rt_min"),
}
"""The design inputs a sweep may set (:class:`cvpst_gym.design.DesignInput`'s, in the YAML's units)."""
OPTIONAL_FIELDS = ("crossover", "belt_share", "belt_torque")
"""Design inputs that may be null: not given, which picks the appendix-A design case without them."""

DESIGN_KEYS = ("kind", "seed", "num_samples", "include_thesis", "designs", "search", "controllers",
               "tasks", "optimal", "max_concurrent_trials", "trials_per_task")  # fmt: skip
TRAIN_KEYS = ("kind", "seed", "env", "seeds", "timesteps", "algos", "search", "num_samples",
              "eval_episodes", "n_envs", "checkpoint_freq", "max_concurrent_trials",
              "trials_per_task")  # fmt: skip


@dataclass(frozen=True)
class SweepConfig:
    """A validated sweep file (module docstring); ``trials`` are its expanded trial configs."""

    kind: str
    path: Path
    raw: dict[str, Any]
    trials: list[dict[str, Any]] = field(default_factory=list)
    max_concurrent_trials: int | None = None
    """At most this many Tune tasks at once (None: as many as there are CPUs)."""
    trials_per_task: int = 1
    """Trials one Tune task runs one after the other (design sweeps default to 8)."""


def _where(path: Path | str, key: str) -> str:
    return f"{path}: {key}"


def _is_number(x: Any) -> bool:
    return isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x)


def _int(cfg: Mapping[str, Any], key: str, path: Path, default: int, lo: int) -> int:
    value = cfg.get(key, default)
    if isinstance(value, bool) or not isinstance(value, int) or value < lo:
        raise ValueError(f"{_where(path, key)} must be an integer >= {lo}, got {key}={value!r}")
    return int(value)


def _list(cfg: Mapping[str, Any], key: str, path: Path, allowed: tuple[str, ...] | None = None) -> list[Any]:
    value = cfg.get(key)
    if not isinstance(value, list) or not value:
        raise ValueError(f"{_where(path, key)} must be a non-empty list, got {key}={value!r}")
    if allowed is not None:
        for item in value:
            if item not in allowed:
                raise ValueError(f"{_where(path, key)} entries must be among {list(allowed)}, got {item!r}")
        if len(set(value)) != len(value):
            raise ValueError(f"{_where(path, key)} must not repeat an entry, got {value!r}")
    return value


def _check_value(name: str, value: Any, kind: str, where: str) -> None:
    if kind == "number" and not _is_number(value):
        raise ValueError(f"{where} must be a finite number, got {name}={value!r}")
    if kind == "text" and not isinstance(value, str):
        raise ValueError(f"{where} must be a string, got {name}={value!r}")


def _check_space(name: str, spec: Any, kind: str, where: str) -> None:
    """A search entry: a value, a list of values, ``{uniform: [lo, hi]}`` or ``{choice: [...]}``."""
    if isinstance(spec, Mapping):
        if set(spec) == {"uniform"}:
            lohi = spec["uniform"]
            ok = isinstance(lohi, list) and len(lohi) == 2 and all(_is_number(v) for v in lohi)
            if kind != "number" or not ok or not lohi[0] < lohi[1]:
                raise ValueError(
                    f"{where}.uniform must be [low, high], two finite numbers with low < high, "
                    f"for a numeric field, got {name}={dict(spec)!r}"
                )
            return
        if set(spec) == {"choice"}:
            spec = spec["choice"]
            if not isinstance(spec, list) or not spec:
                raise ValueError(f"{where}.choice must be a non-empty list, got {name}={spec!r}")
        else:
            raise ValueError(
                f"{where} must be a value, a list, {{uniform: [lo, hi]}} or {{choice: [...]}}, "
                f"got {name}={dict(spec)!r}"
            )
    for value in spec if isinstance(spec, list) else [spec]:
        if value is None and name in OPTIONAL_FIELDS:
            continue  # not given: the design case without it
        _check_value(name, value, kind, where)


def _draw(spec: Any, rng: np.random.Generator) -> Any:
    if isinstance(spec, Mapping) and "uniform" in spec:
        lo, hi = spec["uniform"]
        return float(rng.uniform(lo, hi))
    if isinstance(spec, Mapping):
        spec = spec["choice"]
    if isinstance(spec, list):
        return spec[int(rng.integers(len(spec)))]
    return spec


def _check_design(design: Any, where: str) -> None:
    if not isinstance(design, Mapping):
        raise ValueError(f"{where} must be a mapping of design inputs, got {design!r}")
    for name, value in design.items():
        if name == "name":
            if not isinstance(value, str):
                raise ValueError(f"{where}.name must be a string, got name={value!r}")
            continue
        if name not in DESIGN_FIELDS:
            raise ValueError(f"{where}: unknown design input {name!r}; known: {sorted(DESIGN_FIELDS)}")
        if value is None and name in OPTIONAL_FIELDS:
            continue
        _check_value(name, value, DESIGN_FIELDS[name][0], f"{where}.{name}")


def _round(value: Any) -> Any:
    """Drawn numbers to 6 significant digits: a trial's config reads and reruns as written."""
    return float(f"{value:.6g}") if isinstance(value, float) else value


def design_trials(raw: Mapping[str, Any], path: Path, num_samples: int | None = None) -> list[dict[str, Any]]:
    """Every (design, controller) trial of a design sweep, in a fixed order."""
    seed = _int(raw, "seed", path, 0, 0)
    n = num_samples if num_samples is not None else _int(raw, "num_samples", path, 16, 0)
    search = raw.get("search", {}) or {}
    if not isinstance(search, Mapping):
        raise ValueError(f"{_where(path, 'search')} must be a mapping of design inputs, got {search!r}")
    for name, spec in search.items():
        if name not in DESIGN_FIELDS:
            raise ValueError(
                f"{_where(path, 'search')}: unknown design input {name!r}; known: {sorted(DESIGN_FIELDS)}"
            )
        _check_space(name, spec, DESIGN_FIELDS[name][0], f"{path}: search.{name}")
    explicit = raw.get("designs", []) or []
    if not isinstance(explicit, list):
        raise ValueError(f"{_where(path, 'designs')} must be a list of mappings, got {explicit!r}")
    for i, d in enumerate(explicit):
        _check_design(d, f"{path}: designs[{i}]")
    include_thesis = raw.get("include_thesis", True)
    if not isinstance(include_thesis, bool):
        raise ValueError(f"{_where(path, 'include_thesis')} must be true or false, got {include_thesis!r}")
    controllers = _list(raw, "controllers", path, CONTROLLERS)
    tasks = _list(raw, "tasks", path, TASKS) if "tasks" in raw else list(TASKS)
    optimal = raw.get("optimal", {}) or {}
    if not isinstance(optimal, Mapping) or set(optimal) - {"effort", "dp_ratio_points", "population"}:
        raise ValueError(
            f"{_where(path, 'optimal')} must be a mapping of effort, dp_ratio_points, population, "
            f"got {optimal!r}"
        )
    effort = optimal.get("effort", 1.0)
    if not _is_number(effort) or not 0.0 < effort <= 4.0:
        raise ValueError(
            f"{_where(path, 'optimal.effort')} must be a number in (0, 4], got effort={effort!r}"
        )
    points = _int(optimal, "dp_ratio_points", path, 21, 3)
    population = _int(optimal, "population", path, 64, 8)

    designs: list[dict[str, Any]] = []
    if include_thesis:
        designs.append({"name": "thesis"})
    designs += [dict(d, name=d.get("name", f"design-{i}")) for i, d in enumerate(explicit)]
    rng = np.random.default_rng(seed)
    for i in range(n):
        drawn = {name: _round(_draw(spec, rng)) for name, spec in search.items()}
        designs.append({"name": f"sample-{i}", **drawn})
    opts = {
        "tasks": tasks,
        "optimal": {"effort": float(effort), "dp_ratio_points": points, "population": population},
    }
    return [{"kind": "design", "design": d, "controller": c, **opts} for d in designs for c in controllers]


def train_trials(raw: Mapping[str, Any], path: Path, num_samples: int | None = None) -> list[dict[str, Any]]:
    """Every (algorithm, hyperparameters, seed) trial of a training sweep, in a fixed order."""
    from agents.evaluate import gym_task
    from cvpst_gym.cli.checks import config_file

    env = raw.get("env")
    if not isinstance(env, str):
        raise ValueError(f"{_where(path, 'env')} must be an env id, got env={env!r}")
    try:
        gym_task(env)
    except Exception as exc:  # an unregistered id
        raise ValueError(
            f"{_where(path, 'env')} must be a registered cvpst_gym env id, got env={env!r}"
        ) from exc
    seed = _int(raw, "seed", path, 0, 0)
    n = num_samples if num_samples is not None else _int(raw, "num_samples", path, 1, 1)
    seeds = _list(raw, "seeds", path)
    for s in seeds:
        if isinstance(s, bool) or not isinstance(s, int) or s < 0:
            raise ValueError(f"{_where(path, 'seeds')} entries must be integers >= 0, got {s!r}")
    timesteps = _int(raw, "timesteps", path, 30_000, 1)
    episodes = _int(raw, "eval_episodes", path, 1, 1)
    checkpoint_freq = _int(raw, "checkpoint_freq", path, timesteps, 1)
    n_envs = raw.get("n_envs")
    if n_envs is not None:
        n_envs = _int(raw, "n_envs", path, 1, 1)
    algos = raw.get("algos")
    if not isinstance(algos, Mapping) or not algos:
        raise ValueError(
            f"{_where(path, 'algos')} must map algorithms ({list(ALGOS)}) to settings, got {algos!r}"
        )
    search = raw.get("search", {}) or {}
    if not isinstance(search, Mapping):
        raise ValueError(f"{_where(path, 'search')} must map algorithms to hyperparameters, got {search!r}")
    for algo in search:
        if algo not in algos:
            raise ValueError(
                f"{_where(path, 'search')}: {algo!r} is not one of the sweep's algos {list(algos)}"
            )
    trials: list[dict[str, Any]] = []
    rng = np.random.default_rng(seed)
    for algo, settings in algos.items():
        if algo not in ALGOS:
            raise ValueError(f"{_where(path, 'algos')}: algorithm must be one of {list(ALGOS)}, got {algo!r}")
        if not isinstance(settings, Mapping) or set(settings) - {"config"}:
            raise ValueError(
                f"{_where(path, f'algos.{algo}')} must be a mapping with a config, got {settings!r}"
            )
        try:
            cfg_file = config_file(f"algos.{algo}.config", settings.get("config", f"{algo}.yml"))
        except ValueError as exc:
            raise ValueError(f"{path}: {exc}") from None
        if algo == "es" and n_envs is not None:
            raise ValueError(
                f"{_where(path, 'n_envs')} does not apply to algos.es (its cars are its population), "
                f"got n_envs={n_envs}: leave it out of a sweep with es"
            )
        space = search.get(algo, {}) or {}
        if not isinstance(space, Mapping):
            raise ValueError(
                f"{_where(path, f'search.{algo}')} must map hyperparameters to values, got {space!r}"
            )
        for name, spec in space.items():
            kind = "number" if not isinstance(spec, str | bool) and name != "policy_kwargs" else "any"
            if kind == "number":
                _check_space(name, spec, "number", f"{path}: search.{algo}.{name}")
        allowed = set(allowed_keys(algo)) | {"n_timesteps", "normalize", "policy", "env_kwargs"}
        if algo != "es":
            allowed.add("n_envs")
        for name in space:
            if name not in allowed:
                raise ValueError(
                    f"{_where(path, f'search.{algo}')}: {name!r} is not a {algo} hyperparameter; "
                    f"known: {sorted(allowed)}"
                )
        for k in range(n):
            hyper = {name: _round(_draw(spec, rng)) for name, spec in space.items()}
            where = f"{path}: search.{algo} (draw {k})"
            check_section(hyper, where, algo)
            _check_trial_section(cfg_file, env, algo, hyper, where)
            for s in seeds:
                trials.append({
                    "kind": "train", "env": env, "algo": algo, "config_file": str(cfg_file), "seed": int(s),
                    "timesteps": timesteps, "hyperparameters": hyper, "sample": k, "eval_episodes": episodes,
                    "n_envs": n_envs, "checkpoint_freq": checkpoint_freq,
                })  # fmt: skip
    return trials


def _check_trial_section(cfg_file: Path, env: str, algo: str, hyper: dict[str, Any], where: str) -> None:
    """The config a trial trains, resolved as ``cvpst train`` resolves it, and checked.

    The trial's config is :func:`agents.sweep.train_trial.trial_config`'s (``hyper`` over the env's
    section, or over ``default:`` where the file has none), resolved by
    :func:`agents.train.resolve_config`. An es draw's settings are checked merged
    (:func:`agents.es.check_settings`), and its env keywords and symlog entries on the env
    (:func:`agents.es.policy_sizes`), so that a name the observation does not have is one error at
    load, not one failure in every trial.
    """
    from agents.sweep.train_trial import trial_config
    from agents.train import resolve_config

    trial = {"config_file": str(cfg_file), "env": env, "hyperparameters": hyper}
    try:
        cfg = resolve_config(trial_config(trial), cfg_file, env, algo)
    except ValueError as exc:
        raise ValueError(f"{where}: {exc}") from None
    if algo != "es":
        return
    from agents.es import check_settings, policy_sizes

    check_settings(cfg, where)
    try:
        policy_sizes(env, cfg)
    except ValueError as exc:
        raise ValueError(f"{where}: {exc}") from None


def load_sweep(path: str | Path, num_samples: int | None = None) -> SweepConfig:
    """Read and validate a sweep file (a path or a shipped config's name); expand its trials.

    Raises:
        ValueError: naming the file, the field, its value and the rule, for the first bad field.
    """
    from cvpst_gym.cli.checks import config_file

    file = config_file("--config", path)
    try:
        raw = yaml.safe_load(file.read_text())
    except yaml.YAMLError as exc:
        raise ValueError(f"--config {file} is not valid YAML: {exc}") from None
    if not isinstance(raw, dict):
        raise ValueError(
            f"{file} must be a mapping with a kind ({' or '.join(KINDS)}), got {type(raw).__name__}"
        )
    kind = raw.get("kind")
    if kind not in KINDS:
        raise ValueError(f"{_where(file, 'kind')} must be one of {list(KINDS)}, got kind={kind!r}")
    allowed = DESIGN_KEYS if kind == "design" else TRAIN_KEYS
    unknown = sorted(set(raw) - set(allowed))
    if unknown:
        raise ValueError(f"{file}: unknown key {unknown[0]!r} in a {kind} sweep; known: {list(allowed)}")
    if num_samples is not None and (isinstance(num_samples, bool) or num_samples < 0):
        raise ValueError(f"--num-samples must be an integer >= 0, got --num-samples={num_samples}")
    concurrent = raw.get("max_concurrent_trials")
    if concurrent is not None:
        concurrent = _int(raw, "max_concurrent_trials", file, 1, 1)
    per_task = _int(raw, "trials_per_task", file, 8 if kind == "design" else 1, 1)
    trials = (
        design_trials(raw, file, num_samples) if kind == "design" else train_trials(raw, file, num_samples)
    )
    if not trials:
        raise ValueError(f"{file}: the sweep has no trials (num_samples 0 and no explicit designs)")
    return SweepConfig(kind, file, raw, trials, concurrent, per_task)
