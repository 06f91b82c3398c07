"""Agents by name for evaluation: the ``--agents`` list, the baselines, and trained models loaded.

``cvpst evaluate --agents redline,ool,ppo:PATH`` names baselines (:data:`agents.baselines.AGENTS`)
and trained PPO models. :func:`parse_agents` reads the list, :func:`load_models` loads every model
once with its metadata (:mod:`agents.model_meta`) and checks it against the env before any episode
runs, and :func:`make_agent` builds the agent of one entry for an env's parameters. A loaded model
acts as :class:`PPOAgent`, through the same :class:`~cvpst_gym.envs.policy.ObservationPolicy`
interface as the baselines.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from agents.model_meta import ModelMeta, check_compatible, read_model_meta
from cvpst_gym.envs.params import EnvParams
from cvpst_gym.envs.policy import ObservationPolicy

__all__ = ["PPOAgent", "load_models", "make_agent", "parse_agents"]


class PPOAgent(ObservationPolicy):
    """A trained PPO model with its observation normalisation (and residual baseline, if any).

    The metadata (:mod:`agents.model_meta`) comes from the ``<model>.json`` sidecar written by
    :func:`agents.train.export_model` or from the model's run directory (``config.yml``,
    ``best_vecnormalize.pkl``); a model with neither is refused.
    """

    name = "ppo"

    def __init__(
        self, path: str | Path, params: EnvParams, model: Any = None, meta: ModelMeta | None = None
    ) -> None:
        """Load ``path`` (.zip or run directory) for the env described by ``params``.

        ``model`` and ``meta``, if given, are the loaded model and its metadata (not read again).
        The policy sees the observation on its training env's scaling (:mod:`agents.obs_map`:
        a Cycle-v0 model trained on windows, evaluated on whole cycles); the residual baseline
        acts on the env's own observation.
        """
        from agents.obs_map import ObservationMap, training_params

        super().__init__(params)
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

    def normalize(self, observation: np.ndarray) -> np.ndarray:
        """The observation as the policy saw it in training (VecNormalize statistics)."""
        if self._norm is None:
            return observation
        mean, std, clip = self._norm
        return np.clip((observation - mean) / std, -clip, clip).astype(np.float32)

    def batch_predict(
        self, observation: np.ndarray, state: Any, episode_start: np.ndarray | None, deterministic: bool
    ) -> tuple[np.ndarray, Any]:
        """Env actions for raw observations ``(n, n_obs)``: the model's, composed with the residual's base."""
        obs = observation.astype(np.float32)
        a, state = self.model.predict(self.normalize(self._map(obs)), state, episode_start, deterministic)
        if self.residual is not None:
            a = self.residual.compose(obs, a, episode_start)
        return a, state

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        """SB3's ``predict``, deterministic unless asked otherwise (an evaluated model)."""
        return super().predict(observation, state, episode_start, deterministic)


def parse_agents(spec: str) -> list[tuple[str, str | None]]:
    """``"redline,ool,ppo:PATH"`` → ``[("redline", None), ("ool", None), ("ppo", "PATH")]``."""
    from agents.baselines import AGENTS as BASELINES

    out: list[tuple[str, str | None]] = []
    for item in (s.strip() for s in spec.split(",")):
        if not item:
            continue
        if item.startswith("ppo:"):
            out.append(("ppo", item[4:]))
        elif item in BASELINES or item == "optimal":
            out.append((item, None))
        else:
            raise ValueError(
                f"agent must be one of {sorted([*BASELINES, 'optimal'])} or ppo:PATH, got {item!r}"
            )
    if not out:
        raise ValueError("--agents must name at least one agent")
    return out


def make_agent(
    name: str, arg: str | None, params: EnvParams, loaded: dict[str, Any] | None = None
) -> ObservationPolicy:
    """The agent object for a parsed ``--agents`` entry (``loaded``: :func:`load_models`'s result)."""
    from agents.baselines import make_baseline

    if name == "optimal":
        from agents.optimize.reference import OptimalAgent

        return OptimalAgent(params)
    if name != "ppo":
        return make_baseline(name, params)
    if arg is None:
        raise ValueError("agent ppo needs a model: ppo:PATH")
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
