"""Train PPO, SAC, TD3 or ES on the native vector env: ``python -m agents.train`` or ``cvpst train``.

``--algo`` (:data:`agents.algos.ALGOS`, default ``ppo``) picks SB3's algorithm, or ``es``, the
evolution strategy of :mod:`agents.es` (its own run loop, the same run directory and export; the
rest of this docstring is about the SB3 algorithms). The configuration
is rl-zoo3's YAML (default: the algorithm's shipped ``ppo.yml``, ``sac.yml`` or ``td3.yml``,
:func:`agents.algos.default_config`): one section per env id, a ``default:`` section merged under
it, ``n_timesteps``, ``n_envs``, ``policy``, ``normalize``, ``env_kwargs``, ``env_wrapper`` (the
residual, :data:`RESIDUAL_WRAPPER`, or the engine-speed action, :data:`SETPOINT_WRAPPER`),
``callback`` and the algorithm's keyword arguments
(:data:`agents.algos.KEYS`; SAC and TD3 also rl-zoo3's ``noise_type``/``noise_std``); rl-zoo3
trains the same agent from the same file (README). The cars of one run step together in
:class:`~cvpst_gym.envs.vector_env.CVPSTVectorEnv` behind :class:`~cvpst_gym.wrappers.sb3.SB3VecEnv`,
with SB3's ``VecNormalize`` (observation and reward; SAC's and TD3's replay buffer keeps the raw
transitions and normalises the sampled ones), and the policy's action, if configured, as a
residual on a baseline (:class:`~agents.residual.ResidualVecEnv`, the vector form of the zoo's
:class:`~agents.residual.ResidualWrapper`; an env wrapper, so for every algorithm) or as a target
engine speed (:class:`agents.setpoint.EngineSpeedAction` in the same VecEnv wrapper, the vector
form of :class:`~agents.setpoint.EngineSpeedWrapper`). During training:

* ``EvalCallback`` on the registered env's *default* task (no ``env_kwargs``; or the config's
  ``agents: {env: {eval_env_kwargs: ...}}``), deterministic, saving ``best_model.zip``
  (+ ``best_vecnormalize.pkl``);
* ``CheckpointCallback`` every ``--checkpoint-freq`` steps (``checkpoints/<algo>_<steps>_steps.zip``
  + VecNormalize statistics), which ``--resume`` continues from. SAC's and TD3's replay buffer is
  not saved (``buffer_size`` transitions, hundreds of MB): a resumed SAC/TD3 run starts with an
  empty buffer, and updates as soon as it has collected its first transitions;
* :class:`~agents.callbacks.PhysicsMetricsCallback` logging ``cvpst/*`` physics metrics;
* tensorboard logs under ``<out>/tb`` (run ``<algo>_1``), SB3's progress bar.

Every model, statistics file, config and evaluation log is saved under a temporary name and
renamed onto its own (:mod:`agents.saving`; tensorboard's event files are appended in place), and
a Ctrl-C waits until a model and its statistics are both saved: a run killed at any moment leaves
each of those files whole, old or new.

At the end the run directory holds ``final_model.zip``, ``best_model.zip``, their VecNormalize
statistics, ``config.yml`` (the resolved configuration, with ``algo``) and ``versions.json``.
``--export PATH.zip`` copies the best model to ``PATH.zip`` with ``PATH.yml`` (resolved config) and
``PATH.json`` (``algo``, versions and the observation-normalisation statistics that
:mod:`agents.evaluate` applies).
"""

from __future__ import annotations

import argparse
import json
import platform
import re
import sys
import time
from pathlib import Path
from typing import Any

import yaml

from agents import algos
from agents.hyperparams import check_section
from cvpst_gym import atomic

RUN_KEYS = ("n_timesteps", "n_envs", "policy", "normalize", "env_kwargs", "env_wrapper", "callback")
"""rl-zoo3's run keys (not passed to the algorithm). ``env_wrapper`` may name only :data:`RESIDUAL_WRAPPER`
or :data:`SETPOINT_WRAPPER`, one of them (applied here as :class:`~agents.residual.ResidualVecEnv` on
the native vector env), ``callback`` only :data:`PHYSICS_CALLBACK` (which ``cvpst train`` always adds)."""
RESIDUAL_WRAPPER = "agents.residual.ResidualWrapper"
"""rl-zoo3's ``env_wrapper`` that makes the policy a residual on a baseline:
``{base: NAME, scale: [s0, s1]}``."""
SETPOINT_WRAPPER = "agents.setpoint.EngineSpeedWrapper"
"""rl-zoo3's ``env_wrapper`` that makes the policy's first action a target engine speed
(:mod:`agents.setpoint`): ``{low_rpm: X, high_rpm: Y, lookahead: B}``, each optional. The resolved
config and the model's metadata record it as
``action_map: {name: engine_speed, low_rpm, high_rpm, lookahead}``."""
PHYSICS_CALLBACK = "agents.callbacks.PhysicsMetricsCallback"
"""rl-zoo3's ``callback`` that logs the ``cvpst/*`` physics metrics."""
AGENT_KEYS = ("residual", "residual_scale", "eval_env_kwargs")
"""Keys of the top-level ``agents:`` section (per env id; rl-zoo3 ignores it): ``eval_env_kwargs``
are the keywords of the ``EvalCallback``'s env (default none: the registered task), e.g. whole
training cycles for Cycle-v0, whose registered default (all four whole cycles) would select the
model on held-out ones. ``residual``/``residual_scale`` are the residual's former place (configs
written before ``env_wrapper``); a section may not set both."""
DEFAULT_CONFIG = algos.default_config("ppo")
"""PPO's shipped configuration (package data): ``--config ppo.yml`` from any working directory."""


def parse_hyperparams(items: list[str] | None, algo: str = "ppo") -> dict[str, Any]:
    """``--hyperparams KEY:VALUE ...`` (rl-zoo3's option) as a mapping, each value read as YAML.

    ``learning_rate:lin_1e-4 n_timesteps:5e6 policy_kwargs:"{net_arch: [128, 128]}"``: numbers in
    exponent form without a dot (``5e6``, which YAML 1.1 reads as text) are numbers here. Refused
    (``ValueError``): an item without ``:``, a key that is neither a run key nor ``algo``'s, a value
    outside its rule (:mod:`agents.hyperparams`).
    """
    out: dict[str, Any] = {}
    for item in items or []:
        key, sep, text = item.partition(":")
        key = key.strip()
        if not sep or not key:
            raise ValueError(f"--hyperparams items must be KEY:VALUE, got {item!r}")
        if key not in set(algos.allowed_keys(algo)) | set(RUN_KEYS):
            raise ValueError(f"--hyperparams: {key!r} is not a key of a {algo} config section, got {item!r}")
        try:
            value = yaml.safe_load(text)
        except yaml.YAMLError:
            raise ValueError(f"--hyperparams: the value of {key} must be YAML, got {item!r}") from None
        if isinstance(value, str) and re.fullmatch(r"[+-]?\d+(\.\d*)?[eE][+-]?\d+", value):
            value = float(value)  # 5e6: a number, as in rl-zoo3 (YAML 1.1 reads it as text)
        out[key] = value
    check_section(out, "--hyperparams", algo)
    return out


def load_config(
    path: str | Path, env_id: str, algo: str = "ppo", overrides: dict[str, Any] | None = None
) -> dict[str, Any]:
    """The resolved section for ``env_id`` of the config file ``path`` (:func:`resolve_config`)."""
    path = Path(path)
    with path.open(encoding="utf-8") as fh:
        raw = yaml.safe_load(fh)
    return resolve_config(raw, path, env_id, algo, overrides)


def resolve_config(
    raw: Any, path: str | Path, env_id: str, algo: str = "ppo", overrides: dict[str, Any] | None = None
) -> dict[str, Any]:
    """The resolved section for ``env_id`` of a config's content ``raw``: ``default:`` updated by the env's.

    ``path`` is the file ``raw`` comes from, which the errors name.
    The section may set the run keys and ``algo``'s keys (:func:`agents.algos.allowed_keys`).
    ``overrides`` (checked by :func:`parse_hyperparams`) replace the section's values last; a
    ``policy_kwargs`` or ``env_kwargs`` override replaces the whole mapping, as in rl-zoo3.
    """
    path = Path(path)
    if not isinstance(raw, dict) or env_id not in raw:
        keys = sorted(raw) if isinstance(raw, dict) else []
        raise ValueError(f"{path}: no section for env {env_id!r} (sections: {keys})")
    cfg = dict(raw.get("default") or {})
    cfg.update(raw[env_id] or {})
    cfg.update(overrides or {})
    agent = (raw.get("agents") or {}).get(env_id) or {}
    if agent and not (isinstance(agent, dict) and set(agent) <= set(AGENT_KEYS)):
        raise ValueError(f"{path}: agents[{env_id!r}] may only set {', '.join(AGENT_KEYS)}, got {agent!r}")
    unknown = sorted(set(cfg) - set(algos.allowed_keys(algo)) - set(RUN_KEYS))
    if unknown:
        raise ValueError(f"{path}: unknown keys in section {env_id!r} for algo {algo}: {unknown}")
    check_section(cfg, f"{path}: section {env_id!r}", algo)
    wrapper_where = "--hyperparams" if "env_wrapper" in (overrides or {}) else f"{path}: section {env_id!r}"
    residual, action_map = _wrapper(cfg.get("env_wrapper"), wrapper_where)
    _check_callback(cfg.get("callback"), f"{path}: section {env_id!r}")
    if residual is not None and "residual" in agent:
        raise ValueError(
            f"{path}: the residual of {env_id!r} must be set once, in env_wrapper, got env_wrapper and "
            f"agents[{env_id!r}].residual"
        )
    if residual is not None:
        agent = {**agent, "residual": residual["base"], "residual_scale": residual.get("scale", [0.5, 0.5])}
    if algo == "es":  # its cars are its population; it runs no SB3 callbacks (progress.csv instead)
        for key, why in (("n_envs", "its cars are 2 x pairs + 1 policies times a generation's episodes"),
                         ("callback", "it logs progress.csv and runs no SB3 callbacks")):  # fmt: skip
            if key in cfg:
                where = (
                    "--hyperparams"
                    if key in (overrides or {})
                    else f"{path}: section {env_id!r}"
                    if key in (raw[env_id] or {})
                    else f"{path}: section 'default'"
                )
                raise ValueError(f"{where}: {key} does not apply to algo es ({why}), got {key}={cfg[key]!r}")
    else:
        cfg.setdefault("n_envs", 16)
        cfg["n_envs"] = int(cfg["n_envs"])
    cfg.setdefault("n_timesteps", 1e5)
    cfg.setdefault("policy", "MlpPolicy")
    cfg.setdefault("normalize", algo != "es")  # es ranks returns of observations already in [-1, 1]
    cfg.setdefault("env_kwargs", {})
    cfg["residual"] = agent.get("residual")
    cfg["residual_scale"] = list(agent.get("residual_scale", [0.5, 0.5]))
    if action_map is not None and cfg["residual"] is not None:
        raise ValueError(
            f"{path}: section {env_id!r} sets the engine-speed action and agents[{env_id!r}].residual; "
            f"a policy is either a residual on a baseline or sets the engine speed, not both"
        )
    cfg["action_map"] = action_map
    cfg["eval_env_kwargs"] = dict(agent.get("eval_env_kwargs") or {})
    cfg["n_timesteps"] = int(float(cfg["n_timesteps"]))
    if not isinstance(cfg["env_kwargs"], dict):
        raise ValueError(f"env_kwargs must be a mapping, got {cfg['env_kwargs']!r}")
    return cfg


def _zoo_entries(value: Any, key: str, where: str) -> list[tuple[str, dict[str, Any]]]:
    """rl-zoo3's ``env_wrapper``/``callback`` forms (a name, ``{name: kwargs}``, or a list) as pairs."""
    items = value if isinstance(value, list) else [value]
    out = []
    for item in items:
        if isinstance(item, str):
            out.append((item, {}))
        elif isinstance(item, dict) and len(item) == 1 and isinstance(next(iter(item)), str):
            name, kwargs = next(iter(item.items()))
            if not isinstance(kwargs, dict | None):
                raise ValueError(f"{where}: {key} {name} takes a mapping of keywords, got {kwargs!r}")
            out.append((name, dict(kwargs or {})))
        else:
            rule = "a name, {name: keywords} or a list of them"
            raise ValueError(f"{where}: {key} must be {rule}, got {item!r}")
    return out


def _wrapper(value: Any, where: str) -> tuple[dict[str, Any] | None, dict[str, Any] | None]:
    """``(residual keywords, action map)`` of ``env_wrapper`` (None, None: no wrapper).

    The residual's keywords are ``base`` (and ``scale``); the action map is
    ``{name: engine_speed, low_rpm, high_rpm, lookahead}`` (None for a default). Any other wrapper is refused.
    """
    if value is None:
        return None, None
    entries = _zoo_entries(value, "env_wrapper", where)
    if len(entries) != 1 or entries[0][0] not in (RESIDUAL_WRAPPER, SETPOINT_WRAPPER):
        names = [name for name, _ in entries]
        raise ValueError(
            f"{where}: env_wrapper must be one of {RESIDUAL_WRAPPER} or {SETPOINT_WRAPPER}, alone, "
            f"got {names}"
        )
    name, kwargs = entries[0]
    if name == SETPOINT_WRAPPER:
        from agents.setpoint import action_map_spec

        try:
            return None, action_map_spec(kwargs)
        except ValueError as exc:
            raise ValueError(f"{where}: {SETPOINT_WRAPPER} {exc}") from None
    if "base" not in kwargs or not set(kwargs) <= {"base", "scale"}:
        raise ValueError(f"{where}: {RESIDUAL_WRAPPER} takes base (and scale), got {sorted(kwargs)}")
    return kwargs, None


def _check_callback(value: Any, where: str) -> None:
    """``callback`` may name only the physics-metrics callback (``cvpst train`` always adds it)."""
    if value is None:
        return
    names = [name for name, _ in _zoo_entries(value, "callback", where)]
    if set(names) != {PHYSICS_CALLBACK}:
        raise ValueError(f"{where}: callback must be {PHYSICS_CALLBACK}, got {names}")


def versions() -> dict[str, str]:
    """Versions of Python and the packages that make a run reproducible."""
    import gymnasium
    import numpy
    import stable_baselines3
    import torch

    import cvpst_gym

    return {
        "python": platform.python_version(),
        "platform": platform.platform(),
        "numpy": numpy.__version__,
        "gymnasium": gymnasium.__version__,
        "stable_baselines3": stable_baselines3.__version__,
        "torch": torch.__version__,
        "cvpst_gym": getattr(cvpst_gym, "__version__", "0.1.0"),
    }


def make_vec_env(
    env_id: str,
    n_envs: int,
    env_kwargs: dict[str, Any],
    seed: int | None,
    residual: str | None = None,
    residual_scale: list[float] | None = None,
    policy_params: Any = None,
    action_map: dict[str, Any] | None = None,
) -> Any:
    """The native vector env of ``env_id`` behind the SB3 adapter and ``VecMonitor``, seeded ``seed + i``.

    ``policy_params`` (the training env's parameters) puts the observations the policy sees on
    that env's scaling (:mod:`agents.obs_map`; the evaluation env of a windowed training run).
    """
    import gymnasium as gym
    from stable_baselines3.common.vec_env import VecMonitor

    import cvpst_gym  # noqa: F401  (registers the ids)
    from cvpst_gym.wrappers.sb3 import SB3VecEnv

    venv = gym.make_vec(env_id, num_envs=n_envs, vectorization_mode="vector_entry_point", **env_kwargs)
    env = VecMonitor(SB3VecEnv(venv))
    if seed is not None:
        env.seed(seed)
    params = getattr(venv, "unwrapped", venv).params
    if residual is not None:
        from agents.residual import Residual, ResidualVecEnv

        # The baseline acts on the registered task definition (its time budget, target), which
        # env_kwargs that only reshape the reward leave unchanged.
        env = ResidualVecEnv(env, Residual(residual, params, residual_scale or (0.5, 0.5)))
    if action_map is not None:
        from agents.residual import ResidualVecEnv
        from agents.setpoint import make_action_map

        env = ResidualVecEnv(env, make_action_map(action_map, params))
    if policy_params is not None:
        from agents.obs_map import MappedObservationVecEnv, ObservationMap

        mapping = ObservationMap(params, policy_params)
        if not mapping.identity:
            env = MappedObservationVecEnv(env, mapping)
    return env


def _normalize_kwargs(normalize: Any, gamma: float) -> dict[str, Any] | None:
    if normalize is False or normalize is None:
        return None
    kw: dict[str, Any] = {"norm_obs": True, "norm_reward": True}
    if isinstance(normalize, dict):
        kw.update(normalize)
    kw["gamma"] = gamma
    return kw


def _vecnormalize_for(checkpoint: Path) -> Path | None:
    """The VecNormalize statistics saved with a checkpoint, best or final model, if any."""
    name = checkpoint.name
    m = re.fullmatch(r"(.*)_(\d+)_steps\.zip", name)
    candidates = []
    if m:
        candidates.append(checkpoint.with_name(f"{m.group(1)}_vecnormalize_{m.group(2)}_steps.pkl"))
    stem = checkpoint.stem.replace("_model", "")
    candidates += [checkpoint.with_name(f"{stem}_vecnormalize.pkl"), checkpoint.with_name("vecnormalize.pkl")]
    return next((c for c in candidates if c.exists()), None)


EVAL_FREQ = 10_000
"""The least ``--eval-freq`` by default, env steps (:func:`default_eval_freq`)."""
EVAL_SHARE_STEPS = 10
"""By default the evaluation runs every this many eval episodes' worth of steps, at least."""
ES_EVAL_SCALE = 50
"""``--algo es``: the default evaluation interval is this many times SB3's (:func:`default_eval_freq`).

A step of the evolution strategy's population costs ~1/50 of an evaluation step: on Cycle-v0 a
generation of 258,000 car-steps (129 policies × four 50 s windows) took 1.4 s in one vector env
(5.4 µs a car-step), the whole-UDDS evaluation of one policy (13,690 sequential steps, acting
through :mod:`agents.act`) 3.5 s alone (256 µs a step) and 4.3 s inside a run. At SB3's
interval it evaluated after every generation, most of the run; at 50 times it, every 6,845,000
steps, the evaluation is ~9–11 % of it."""


def default_eval_freq(env_id: str, eval_env_kwargs: dict[str, Any] | None, algo: str = "ppo") -> int:
    """``--eval-freq``'s default: every :data:`EVAL_FREQ` steps, or ten eval episodes' length if longer.

    An eval episode of Accel/EcoAccel is at most 300/150 steps (10,000 then). Cycle-v0 evaluates on
    the whole UDDS, 13,690 steps: evaluated every 10,000 steps, a run spent most of its time
    evaluating; every 136,900 steps the evaluation is about a tenth of it. ``es`` steps are
    cheaper (:data:`ES_EVAL_SCALE` times the interval: 500,000 steps on Accel, 6,845,000 on Cycle-v0).
    """
    from agents.obs_map import training_params

    steps = training_params(env_id, eval_env_kwargs).max_episode_steps
    return max(EVAL_FREQ, EVAL_SHARE_STEPS * steps) * (ES_EVAL_SCALE if algo == "es" else 1)


def check_inputs(
    env_id: str,
    config: str | Path | None,
    out: str | Path | None,
    seed: int,
    timesteps: int | None,
    n_envs: int | None,
    resume: str | Path | None,
    eval_freq: int | None,
    eval_episodes: int,
    checkpoint_freq: int,
    threads: int,
    export: str | Path | None,
    algo: str = "ppo",
    hyperparams: list[str] | None = None,
) -> dict[str, Any]:
    """Check every input before anything is created; return the resolved config section.

    ``config`` is a file or a shipped config's name (:func:`cvpst_gym.cli.checks.config_file`;
    None: ``algo``'s shipped config); the section's ``config_file`` is the file read.

    Refused (``ValueError`` naming the option, value and rule): an unknown env id or algorithm, a
    missing or invalid config (keys of another algorithm, values out of range, NaN:
    :mod:`agents.hyperparams`), counts below one, ``--timesteps`` below one rollout (PPO:
    ``n_steps × n_envs``) or not past ``learning_starts`` (SAC, TD3: no update), a ``--resume``
    that is not an SB3 model of ``algo`` or has another ``n_envs``, and output paths that cannot be
    written.
    """
    from cvpst_gym.cli import checks

    checks.env_id("--env", env_id)
    algo = algos.check_algo("--algo", algo)
    config = checks.config_file("--config", algos.default_config(algo) if config is None else config)
    checks.int_in_range("--seed", seed, 0, 2**31 - 1 - 10_000)  # the eval env uses seed + 10000
    for option, value in (("--eval-freq", eval_freq), ("--eval-episodes", eval_episodes),
                          ("--checkpoint-freq", checkpoint_freq), ("--threads", threads)):  # fmt: skip
        if value is not None:
            checks.int_at_least(option, value, 1)
    overrides = parse_hyperparams(hyperparams, algo)
    cfg = load_config(config, env_id, algo, overrides)
    cfg["config_file"] = str(Path(config).absolute())  # recorded in the run's config.yml
    if overrides:
        cfg["hyperparams"] = list(hyperparams or [])  # recorded too: the file alone no longer says it
    if algo == "es":
        from agents.es import check_settings

        where = f"{config}: section {env_id!r}"
        if overrides:  # the value at fault may be the override's: name both sources
            where += f" with --hyperparams {' '.join(hyperparams or [])}"
        check_settings(cfg, where)
        if n_envs is not None:
            raise ValueError(
                f"--n-envs does not apply to --algo es (its cars are 2 x pairs + 1 policies times the "
                f"episodes of a generation), got --n-envs={n_envs}"
            )
    if n_envs is not None:
        cfg["n_envs"] = checks.int_at_least("--n-envs", n_envs, 1)
    if timesteps is not None:
        cfg["n_timesteps"] = checks.int_at_least("--timesteps", timesteps, 1)
    if eval_freq is None:
        cfg["eval_freq"] = default_eval_freq(env_id, cfg["eval_env_kwargs"], algo)
    else:
        cfg["eval_freq"] = eval_freq
    if algo == "es":
        from agents.es import check_resume, policy_sizes

        try:
            policy_sizes(env_id, cfg)  # the env keywords and symlog entries, before anything is written
        except ValueError as exc:
            raise ValueError(f"{where}: {exc}") from None
        if resume is not None:
            check_resume(Path(resume), cfg, env_id)
    else:
        _check_updates(cfg, algo)
        if resume is not None:
            _check_resume(Path(resume), cfg, algo)
    if cfg.get("action_map") is not None:
        _check_action_map(env_id, cfg, f"{config}: section {env_id!r}")
    if resume is not None:
        _check_resume_action_map(Path(resume), cfg)
    checks.writable_folder("--out", Path(out) if out is not None else Path("runs"))
    if export is not None:
        checks.output_file("--export", export, suffix=".zip")
    return cfg


def _check_action_map(env_id: str, cfg: dict[str, Any], where: str) -> None:
    """The engine-speed action's range on the training env's car (a default end against a given one)."""
    import gymnasium as gym

    import cvpst_gym  # noqa: F401
    from agents.setpoint import make_action_map

    env = gym.make_vec(env_id, num_envs=1, vectorization_mode="vector_entry_point", **cfg["env_kwargs"])
    try:
        make_action_map(cfg["action_map"], env.unwrapped.params)
    except ValueError as exc:
        raise ValueError(f"{where}: {SETPOINT_WRAPPER}: {exc}") from None
    finally:
        env.close()


def _check_resume_action_map(path: Path, cfg: dict[str, Any]) -> None:
    """A ``--resume`` goes on in the action coordinates it was trained in (its run's ``action_map``)."""
    from agents.model_meta import read_model_meta, recorded_action_map

    try:
        meta = read_model_meta(path)
    except ValueError:  # a checkpoint without its run's record: nothing to compare
        return
    if meta.action_map != recorded_action_map(cfg.get("action_map")):
        raise ValueError(
            f"--resume {path} was trained with action_map={meta.action_map} ({meta.source}); the section's "
            f"env_wrapper must give the same, got action_map={cfg.get('action_map')}"
        )


def _check_updates(cfg: dict[str, Any], algo: str) -> None:
    """``--timesteps`` must reach the first update: one PPO rollout; past SAC's/TD3's ``learning_starts``."""
    if algo in algos.OFF_POLICY:
        starts = int(cfg.get("learning_starts", 100))  # SB3's default
        if cfg["n_timesteps"] <= starts:
            raise ValueError(
                f"--timesteps must exceed learning_starts ({starts}, the steps before the first update), "
                f"got --timesteps={cfg['n_timesteps']}"
            )
        return
    rollout = int(cfg.get("n_steps", 2048)) * cfg["n_envs"]
    if cfg["n_timesteps"] < rollout:
        raise ValueError(
            f"--timesteps must be at least one rollout (n_steps {cfg.get('n_steps', 2048)} x n_envs "
            f"{cfg['n_envs']} = {rollout}), got --timesteps={cfg['n_timesteps']}"
        )


def _check_resume(path: Path, cfg: dict[str, Any], algo: str) -> None:
    """A ``--resume`` checkpoint must be an SB3 zip of ``algo`` for the same ``n_envs``, with steps left."""
    import zipfile

    from cvpst_gym.cli import checks

    checks.input_file("--resume", path)
    try:
        with zipfile.ZipFile(path) as zf:
            data = json.loads(zf.read("data"))
    except (zipfile.BadZipFile, KeyError, ValueError):
        raise ValueError(f"--resume must be a model .zip saved by SB3, got --resume={path}") from None
    saved = algos.saved_algo(data)
    if saved != algo:
        raise ValueError(
            f"--resume {path} was trained with {saved or 'another algorithm'}; --algo must match it, "
            f"got --algo={algo}"
        )
    if int(data.get("n_envs", cfg["n_envs"])) != cfg["n_envs"]:
        raise ValueError(
            f"--resume {path} was trained with n_envs={data['n_envs']}; n_envs must match, "
            f"got n_envs={cfg['n_envs']}"
        )
    done = int(data.get("num_timesteps", 0))
    if cfg["n_timesteps"] <= done:
        raise ValueError(
            f"--timesteps must exceed the {done} steps --resume {path} has done, "
            f"got --timesteps={cfg['n_timesteps']}"
        )


def train(
    env_id: str,
    config: str | Path | None = None,
    out: str | Path | None = None,
    seed: int = 0,
    timesteps: int | None = None,
    n_envs: int | None = None,
    resume: str | Path | None = None,
    eval_freq: int | None = None,
    eval_episodes: int = 4,
    checkpoint_freq: int = 50_000,
    threads: int = 1,
    progress_bar: bool = True,
    tensorboard: bool = True,
    export: str | Path | None = None,
    verbose: int = 0,
    algo: str = "ppo",
    hyperparams: list[str] | None = None,
) -> Path:
    """Train ``algo`` (ppo, sac, td3) on ``env_id`` as configured; return the run directory (module doc).

    ``config`` None is ``algo``'s shipped config (:func:`agents.algos.default_config`);
    ``hyperparams`` (``KEY:VALUE`` strings, :func:`parse_hyperparams`) override its section.

    Every input is checked first (:func:`check_inputs`). Ctrl-C saves ``interrupted_model.zip``,
    ``interrupted_vecnormalize.pkl`` and ``timesteps_done`` in ``config.yml``, then re-raises
    ``KeyboardInterrupt`` naming the saved model (``--resume`` continues from it). A resumed run
    appends to ``eval/evaluations.npz``, keeps ``best_model.zip`` unless an evaluation beats its
    score, and continues the tensorboard steps.
    """
    cfg = check_inputs(
        env_id, config, out, seed, timesteps, n_envs, resume, eval_freq, eval_episodes, checkpoint_freq,
        threads, export, algo, hyperparams,
    )  # fmt: skip
    import torch

    # Also for es, whose policy acts in torch when it is evaluated: with torch's default two threads
    # beside Numba's pool (libgomp's threads sleep when idle) each small op waited for a thread to
    # wake, ~120 µs a linear layer against ~12 µs, and an ES run's whole-UDDS evaluation took 9.3 s
    # instead of 4.3 s.
    torch.set_num_threads(threads)
    if algo == "es":
        return _train_es(env_id, cfg, out, seed, resume, eval_episodes, checkpoint_freq, progress_bar, export)
    from stable_baselines3.common.callbacks import CallbackList
    from stable_baselines3.common.vec_env import VecNormalize

    from agents.callbacks import (
        AtomicCheckpointCallback,
        PhysicsMetricsCallback,
        ResumableEvalCallback,
        SaveBestCallback,
    )
    from agents.saving import atomic_saving

    norm = _normalize_kwargs(cfg["normalize"], float(cfg.get("gamma", 0.99)))  # SB3's default gamma

    res = {
        "residual": cfg["residual"],
        "residual_scale": cfg["residual_scale"],
        "action_map": cfg["action_map"],
    }
    env = make_vec_env(env_id, cfg["n_envs"], cfg["env_kwargs"], seed, **res)
    from agents.obs_map import training_params

    eval_env = make_vec_env(
        env_id, eval_episodes, cfg["eval_env_kwargs"], seed + 10_000, **res,
        policy_params=training_params(env_id, cfg["env_kwargs"]),
    )  # fmt: skip
    if norm is not None:
        if resume is not None and (stats := _vecnormalize_for(Path(resume))) is not None:
            env = VecNormalize.load(str(stats), env)
            env.training = True
        else:
            env = VecNormalize(env, **norm)
        eval_env = VecNormalize(eval_env, training=False, norm_obs=norm["norm_obs"], norm_reward=False)

    run, resolved = _open_run(out, env_id, seed, algo, cfg)

    tb = str(run / "tb") if tensorboard else None
    cls = atomic_saving(algos.algo_class(algo))
    if resume is not None:
        model = cls.load(str(resume), env=env, device="cpu", tensorboard_log=tb)
        reset = False
    else:
        kwargs = algos.model_kwargs(algo, cfg, int(env.action_space.shape[0]))
        model = cls(
            cfg["policy"], env, seed=seed, device="cpu", tensorboard_log=tb, verbose=verbose, **kwargs
        )
        reset = True

    per_env = max(cfg["eval_freq"] // cfg["n_envs"], 1)
    callbacks = [
        PhysicsMetricsCallback(),
        ResumableEvalCallback(
            eval_env,
            n_eval_episodes=eval_episodes,
            eval_freq=per_env,
            best_model_save_path=None,  # SaveBestCallback saves the model with its statistics
            log_path=str(run / "eval"),
            deterministic=True,
            callback_on_new_best=SaveBestCallback(run),
            verbose=verbose,
        ),
        AtomicCheckpointCallback(
            save_freq=max(checkpoint_freq // cfg["n_envs"], 1),
            save_path=str(run / "checkpoints"),
            name_prefix=algo,
            save_vecnormalize=norm is not None,
            save_replay_buffer=False,  # module docstring: a resumed SAC/TD3 run refills its buffer
        ),
    ]
    if not tensorboard:
        # SB3 would configure its logger with no folder, making an empty SB3-<time> folder in the
        # temporary directory for every run (the test suite's training runs left dozens).
        from stable_baselines3.common.logger import HumanOutputFormat, Logger

        outputs = [HumanOutputFormat(sys.stdout)] if verbose else []
        model.set_logger(Logger(folder=None, output_formats=outputs))
    t0 = time.time()
    remaining = cfg["n_timesteps"] - (0 if reset else model.num_timesteps)
    try:
        model.learn(
            total_timesteps=max(remaining, 0),
            callback=CallbackList(callbacks),
            reset_num_timesteps=reset,
            progress_bar=progress_bar,
            tb_log_name=algo,
        )
    except KeyboardInterrupt:
        saved = _save_model(model, run, "interrupted")
        resolved.update(wall_time_s=round(time.time() - t0, 1), timesteps_done=int(model.num_timesteps))
        _write_config(run, resolved)
        env.close()
        eval_env.close()
        raise KeyboardInterrupt(
            f"saved {saved} at {model.num_timesteps} steps (continue with --resume {saved})"
        ) from None
    _save_model(model, run, "final")
    if not (run / "best_model.zip").exists():
        _save_model(model, run, "best")
    resolved["wall_time_s"] = round(time.time() - t0, 1)
    resolved["timesteps_done"] = int(model.num_timesteps)
    _write_config(run, resolved)
    if export is not None:
        export_model(run, export)
    env.close()
    eval_env.close()
    return run


def _train_es(
    env_id: str,
    cfg: dict[str, Any],
    out: str | Path | None,
    seed: int,
    resume: str | Path | None,
    eval_episodes: int,
    checkpoint_freq: int,
    progress_bar: bool,
    export: str | Path | None,
) -> Path:
    """:func:`train` for ``--algo es`` (:mod:`agents.es`): the same run directory, config and export."""
    from agents.es import train_es

    run, resolved = _open_run(out, env_id, seed, "es", cfg)
    train_es(
        env_id, cfg, run, seed, None if resume is None else Path(resume), cfg["eval_freq"], eval_episodes,
        checkpoint_freq, progress_bar, resolved,
    )  # fmt: skip
    if export is not None:
        export_model(run, export)
    return run


def _open_run(
    out: str | Path | None, env_id: str, seed: int, algo: str, cfg: dict[str, Any]
) -> tuple[Path, dict[str, Any]]:
    """Make the run directory (default ``runs/<env>-seed<seed>``) with ``config.yml`` and ``versions.json``.

    The half-written saves of a killed earlier run are deleted first, in the folders a run writes
    to. Returns the folder and the resolved configuration (``config.yml``'s content).
    """
    run = Path(out) if out else Path("runs") / f"{env_id.split('/')[-1]}-seed{seed}"
    run.mkdir(parents=True, exist_ok=True)
    atomic.remove_stale_temporaries(run, run / "checkpoints", run / "eval")
    resolved = {"env_id": env_id, "seed": seed, "algo": algo, **cfg}
    _write_config(run, resolved)
    atomic.write_text(run / "versions.json", json.dumps(versions(), indent=2) + "\n")
    return run, resolved


def _write_config(run: Path, resolved: dict[str, Any]) -> None:
    atomic.write_text(run / "config.yml", yaml.safe_dump(resolved, sort_keys=False))


def _save_model(model: Any, run: Path, which: str) -> Path:
    """Save ``<which>_model.zip`` with ``<which>_vecnormalize.pkl``, atomically and together (module doc)."""
    from agents.saving import save_with_statistics

    return save_with_statistics(model, run / f"{which}_model.zip", run / f"{which}_vecnormalize.pkl")


def export_model(run: str | Path, dest: str | Path, which: str = "best") -> Path:
    """Copy ``<which>_model.zip`` of ``run`` to ``dest`` (.zip) with its .yml config and .json metadata.

    The JSON holds the versions and the observation-normalisation statistics (``obs_mean``,
    ``obs_var``, ``clip_obs``, ``epsilon``) so that the shipped model needs no pickle.
    """
    from agents.model_meta import normalization_stats

    run = Path(run)
    dest = Path(dest)
    dest.parent.mkdir(parents=True, exist_ok=True)
    record = (run / "config.yml").read_text()
    cfg = yaml.safe_load(record)
    meta: dict[str, Any] = {
        "versions": json.loads((run / "versions.json").read_text()),
        "model": which,
        "algo": cfg.get("algo", "ppo"),  # run directories written before SAC and TD3 are PPO's
        "env_id": cfg["env_id"],
        "residual": cfg.get("residual"),
        "residual_scale": cfg.get("residual_scale"),
        "action_map": cfg.get("action_map"),
        "env_kwargs": cfg.get("env_kwargs") or {},
    }
    stats = run / f"{which}_vecnormalize.pkl"
    if stats.exists():
        meta["obs_normalization"] = normalization_stats(stats)
    shipped = _shipped_config_name(cfg.get("config_file"))
    if shipped is not None:  # a path of this machine, to the name any install resolves
        record = yaml.safe_dump({**cfg, "config_file": shipped}, sort_keys=False)
    # The sidecar first, the model last: a model file never appears without its metadata.
    atomic.write_text(dest.with_suffix(".json"), json.dumps(meta, indent=2) + "\n")
    atomic.write_text(dest.with_suffix(".yml"), record)
    atomic.write_bytes(dest, (run / f"{which}_model.zip").read_bytes())
    return dest


def _shipped_config_name(config_file: Any) -> str | None:
    """``es.yml`` for a run's ``config_file`` that is a path into the shipped configs, else None.

    A run records the absolute path it read (``/home/me/cvpst-gym/cvpst_gym/configs/es.yml``); a
    model exported to be shipped records the name, which ``--config`` resolves in any install. Runs
    written before 2026-12-21 may record a path relative to the directory they were started in
    (``cvpst_gym/configs/es.yml``): it is resolved against the directory the export runs in, so
    export those from there.
    """
    from cvpst_gym.config import configs_dir

    if not isinstance(config_file, str):
        return None
    path = Path(config_file).resolve()
    if path.is_file() and path.parent == configs_dir().resolve():
        return path.name
    return None


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The training command's arguments (shared by ``cvpst train`` and ``python -m agents.train``)."""
    p.add_argument("--env", required=True, help="env id, e.g. cvpst_gym/Accel-v0")
    algo_help = "SB3's ppo, sac, td3, or es (agents/es.py); default ppo"
    p.add_argument("--algo", choices=algos.ALGOS, default="ppo", help=algo_help)
    p.add_argument(
        "--config",
        default=None,
        help="rl-zoo3-style YAML: a file, or a shipped config by name (default: the shipped <algo>.yml)",
    )
    p.add_argument("--out", default=None, help="run directory (default runs/<env>-seed<seed>)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument(
        "--hyperparams",
        nargs="+",
        default=None,
        metavar="KEY:VALUE",
        help="override the config section's keys, as rl-zoo3's: learning_rate:lin_3e-4 n_timesteps:5e6",
    )
    p.add_argument("--timesteps", type=int, default=None, help="override n_timesteps")
    p.add_argument("--n-envs", type=int, default=None, help="override n_envs")
    p.add_argument("--resume", default=None, help="checkpoint .zip to continue from")
    p.add_argument(
        "--eval-freq",
        type=int,
        default=None,
        help="evaluate every N steps (default 10000, or ten eval episodes' steps if more: Cycle-v0 "
        "136900; for es 50 times that: 500000, Cycle-v0 6845000)",
    )
    p.add_argument("--eval-episodes", type=int, default=4)
    p.add_argument("--checkpoint-freq", type=int, default=50_000)
    p.add_argument("--threads", type=int, default=1, help="torch threads (default 1)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--no-tensorboard", action="store_true")
    p.add_argument("--export", default=None, help="copy the best model here (.zip, + .yml, .json)")
    p.add_argument("--verbose", type=int, default=0)


def run_from_args(args: argparse.Namespace) -> int:
    """Run :func:`train` from parsed arguments."""
    run = train(
        args.env,
        config=args.config,
        out=args.out,
        seed=args.seed,
        timesteps=args.timesteps,
        n_envs=args.n_envs,
        resume=args.resume,
        eval_freq=args.eval_freq,
        eval_episodes=args.eval_episodes,
        checkpoint_freq=args.checkpoint_freq,
        threads=args.threads,
        progress_bar=not args.no_progress,
        tensorboard=not args.no_tensorboard,
        export=args.export,
        verbose=args.verbose,
        algo=args.algo,
        hyperparams=args.hyperparams,
    )
    print(f"run directory: {run}")
    return 0


def main(argv: list[str] | None = None) -> int:
    """``python -m agents.train``."""
    p = argparse.ArgumentParser(prog="python -m agents.train", description=__doc__.splitlines()[0])
    add_arguments(p)
    return run_from_args(p.parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
