"""What a trained model needs beside its weights, found and checked before it is evaluated.

A policy trained with ``VecNormalize`` and a residual baseline acts nonsensically without them
(success 0 and hundreds of violation steps, with no error), so a model is only evaluated with its
metadata, read from one of:

1. the **sidecar** ``<model>.json`` written by ``cvpst train --export`` (algorithm, env id, env
   kwargs, residual, the observation statistics), with ``<model>.yml`` for the env kwargs of older
   exports;
2. the **run directory** ``cvpst train --out`` left: ``config.yml`` beside the model (or one level
   up, for ``checkpoints/``) and the ``VecNormalize`` statistics saved with it
   (``best_model.zip`` → ``best_vecnormalize.pkl``, ``sac_500_steps.zip`` →
   ``sac_vecnormalize_500_steps.pkl``); ``ppo:RUN_DIR`` means ``RUN_DIR/best_model.zip``.

The algorithm (``algo``: ppo, sac, td3, :mod:`agents.algos`) is the SB3 class the model is loaded
with; a record without it is PPO's (the models shipped before SAC and TD3).

Without either, or with the statistics missing for a normalised run, :func:`read_model_meta`
raises ``ValueError`` saying what is missing; an agent spec of another algorithm than the recorded
one (``sac:PATH`` of a PPO model) is refused naming both. :func:`check_compatible` compares the
model's env id, observation space and action space with the env it is to be evaluated on.
"""

from __future__ import annotations

import json
import pickle
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

__all__ = ["ModelMeta", "check_compatible", "model_path", "normalization_stats", "read_model_meta"]


@dataclass(frozen=True)
class ModelMeta:
    """The metadata of one trained model."""

    path: Path
    """The model's ``.zip``."""
    env_id: str
    """Id of the env it was trained on."""
    source: str
    """Where the metadata came from: the sidecar's or the run directory's path."""
    algo: str = "ppo"
    """The SB3 algorithm it was trained with (:data:`agents.algos.ALGOS`)."""
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    """The training env's keyword arguments."""
    residual: str | None = None
    """Baseline the policy acts as a residual on (:mod:`agents.residual`), if any."""
    residual_scale: tuple[float, float] = (0.5, 0.5)
    """Scale of the residual actions."""
    action_map: dict[str, Any] | None = None
    """The engine-speed action the policy's first output is (:mod:`agents.setpoint`), if any."""
    obs_normalization: dict[str, Any] | None = None
    """``obs_mean``, ``obs_var``, ``clip_obs``, ``epsilon`` of ``VecNormalize``, if it was used."""


def model_path(spec: str, agent: str = "ppo") -> Path:
    """The ``.zip`` named by ``<agent>:PATH`` (PATH a model file, or a run directory's best model)."""
    p = Path(spec)
    if p.is_dir():
        best = p / "best_model.zip"
        if not best.is_file():
            raise ValueError(
                f"{agent}:PATH must be a model .zip or a run directory with best_model.zip, got "
                f"{agent}:{spec} (a folder without best_model.zip)"
            )
        return best
    if not p.is_file():
        raise ValueError(f"{agent}:PATH must be an existing model .zip, got {agent}:{spec} (not found)")
    if p.suffix != ".zip":
        raise ValueError(f"{agent}:PATH must be a model .zip, got {agent}:{spec}")
    return p


def _algo(value: Any, model: Path, source: Path) -> str:
    """The recorded algorithm (None: PPO's, written before SAC and TD3), one of ours."""
    from agents.algos import ALGOS

    algo = "ppo" if value is None else value
    if algo not in ALGOS:
        raise ValueError(f"{model}: {source} records algo {value!r}, it must be one of {', '.join(ALGOS)}")
    return str(algo)


def normalization_stats(pkl: Path) -> dict[str, Any]:
    """The observation statistics of a ``VecNormalize.save`` pickle (this project's own file)."""
    with pkl.open("rb") as fh:
        vn = pickle.load(fh)
    return {
        "obs_mean": vn.obs_rms.mean.tolist(),
        "obs_var": vn.obs_rms.var.tolist(),
        "clip_obs": float(vn.clip_obs),
        "epsilon": float(vn.epsilon),
    }


def _stats_file(model: Path) -> Path:
    m = re.fullmatch(r"(.*)_(\d+)_steps", model.stem)
    if m:
        return model.with_name(f"{m.group(1)}_vecnormalize_{m.group(2)}_steps.pkl")
    return model.with_name(f"{model.stem.removesuffix('_model')}_vecnormalize.pkl")


def _from_sidecar(model: Path, sidecar: Path) -> ModelMeta:
    meta = json.loads(sidecar.read_text(encoding="utf-8"))
    if not isinstance(meta, dict) or not meta.get("env_id"):
        raise ValueError(f"{model}: sidecar {sidecar} must name the model's env_id, got none")
    env_kwargs = meta.get("env_kwargs")
    yml = model.with_suffix(".yml")
    if env_kwargs is None and yml.is_file():
        env_kwargs = (yaml.safe_load(yml.read_text(encoding="utf-8")) or {}).get("env_kwargs")
    return ModelMeta(
        path=model,
        env_id=meta["env_id"],
        source=str(sidecar),
        algo=_algo(meta.get("algo"), model, sidecar),
        env_kwargs=dict(env_kwargs or {}),
        residual=meta.get("residual"),
        residual_scale=tuple(meta.get("residual_scale") or (0.5, 0.5)),
        action_map=recorded_action_map(meta.get("action_map")),
        obs_normalization=meta.get("obs_normalization"),
    )


def recorded_action_map(value: Any) -> Any:
    """An ``action_map`` record as it reads today (``lookahead`` added as false where it is missing).

    The engine-speed action's ``lookahead`` (:mod:`agents.setpoint`) did not exist when the first
    models were recorded; they ran without it, and read so they compare equal to a config's record.
    """
    if isinstance(value, dict) and value.get("name") == "engine_speed" and "lookahead" not in value:
        return {**value, "lookahead": False}
    return value


def _from_run_dir(model: Path, config: Path) -> ModelMeta:
    cfg = yaml.safe_load(config.read_text(encoding="utf-8")) or {}
    if not cfg.get("env_id"):
        raise ValueError(f"{model}: {config} must name the model's env_id, got none")
    stats = None
    if cfg.get("normalize", True):
        pkl = _stats_file(model)
        if not pkl.is_file():
            raise ValueError(
                f"{model}: its run was trained with VecNormalize ({config}: normalize) but the "
                f"statistics {pkl.name} are missing beside the model"
            )
        stats = normalization_stats(pkl)
    return ModelMeta(
        path=model,
        env_id=cfg["env_id"],
        source=str(config),
        algo=_algo(cfg.get("algo"), model, config),
        env_kwargs=dict(cfg.get("env_kwargs") or {}),
        residual=cfg.get("residual"),
        residual_scale=tuple(cfg.get("residual_scale") or (0.5, 0.5)),
        action_map=recorded_action_map(cfg.get("action_map")),
        obs_normalization=stats,
    )


def read_model_meta(spec: str | Path, agent: str | None = None) -> ModelMeta:
    """The metadata of the model ``<agent>:spec`` (module docstring); ``ValueError`` if none is found.

    ``agent`` (ppo, sac, td3; None: whichever was recorded) must be the recorded algorithm.
    """
    shown = agent or "ppo"
    model = model_path(str(spec), shown)
    sidecar = model.with_suffix(".json")
    configs = [c for c in (model.parent / "config.yml", model.parent.parent / "config.yml") if c.is_file()]
    if sidecar.is_file():
        meta = _from_sidecar(model, sidecar)
    elif configs:
        meta = _from_run_dir(model, configs[0])
    else:
        raise ValueError(
            f"{shown}:{spec} has no metadata: need the sidecar {sidecar.name} (cvpst train --export) or "
            f"a run directory's config.yml beside it (cvpst train --out)"
        )
    if agent is not None and meta.algo != agent:
        note = "; a record without algo is ppo's" if meta.algo == "ppo" else ""
        raise ValueError(
            f"{agent}:{spec} must be a {agent} model, but it was trained with {meta.algo} (by {meta.source}"
            f"{note}): use {meta.algo}:{spec}"
        )
    return meta


def check_compatible(
    meta: ModelMeta, model: Any, env_id: str, observation_space: Any, action_space: Any
) -> None:
    """Raise ``ValueError`` unless ``model`` was trained on ``env_id`` with these spaces."""
    where = f"{meta.algo}:{meta.path}"
    if meta.env_id != env_id:
        raise ValueError(f"{where} was trained on {meta.env_id!r}, it must match --env, got --env={env_id!r}")
    mo, eo = model.observation_space, observation_space
    if mo.shape != eo.shape or mo.dtype != eo.dtype:
        raise ValueError(f"{where}: its observation space {mo} must match the env's, got {eo} for {env_id!r}")
    ma, ea = model.action_space, action_space
    if ma != ea:
        raise ValueError(f"{where}: its action space {ma} must match the env's, got {ea} for {env_id!r}")
