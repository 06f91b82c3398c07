"""Agents by name for evaluation: the ``--agents`` list, the baselines, and trained models loaded.

``cvpst evaluate --agents redline,ool,ppo:PATH,sac:PATH`` names baselines
(:data:`agents.baselines.AGENTS`) and trained models of an algorithm of :data:`agents.algos.ALGOS`
(``ppo:``, ``sac:``, ``td3:``). :func:`parse_agents` reads the list, :func:`load_models` loads every
model once with its metadata (:mod:`agents.model_meta`: the algorithm recorded must be the spec's)
and checks it against the env before any episode runs, and :func:`make_agent` builds the agent of
one entry for an env's parameters. A loaded model acts as :class:`ModelAgent`, through the same
:class:`~cvpst_gym.envs.policy.ObservationPolicy` interface as the baselines.
"""

from __future__ import annotations

import os
import pickle
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from agents.algos import ALGOS, algo_class
from agents.model_meta import ModelMeta, check_compatible, read_model_meta
from cvpst_gym.envs.params import EnvParams
from cvpst_gym.envs.policy import ObservationPolicy

__all__ = ["ModelAgent", "load_models", "make_agent", "parse_agents"]


class ModelAgent(ObservationPolicy):
    """A trained model (PPO, SAC, TD3, ES) with its observation normalisation and action composition.

    The metadata (:mod:`agents.model_meta`) comes from the ``<model>.json`` sidecar written by
    :func:`agents.train.export_model` or from the model's run directory (``config.yml``,
    ``best_vecnormalize.pkl``); a model with neither is refused. It names the algorithm, whose
    class loads the model (:func:`agents.algos.algo_class`; none recorded: PPO).
    """

    name = "model"

    def __init__(
        self,
        path: str | Path,
        params: EnvParams,
        model: Any = None,
        meta: ModelMeta | None = None,
        algo: str | None = None,
    ) -> None:
        """Load ``path`` (.zip or run directory) for the env described by ``params``.

        ``model`` and ``meta``, if given, are the loaded model and its metadata (not read again).
        ``algo`` (ppo, sac, td3; None: the recorded one) must be the algorithm the metadata read
        here records. The policy sees the observation on its training env's scaling
        (:mod:`agents.obs_map`: a Cycle-v0 model trained on windows, evaluated on whole cycles);
        the residual baseline and the engine-speed action (:mod:`agents.setpoint`) act on the env's
        own observation.
        """
        from agents.obs_map import ObservationMap, training_params

        super().__init__(params)
        self.meta = meta or read_model_meta(path, algo)
        self.name = self.meta.algo
        if model is None:
            model = algo_class(self.meta.algo).load(str(self.meta.path), device="cpu")
        self.model = model
        self._actor: Any = None  # agents.act.DeterministicActor of the model's policy, made on first use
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
        self.action_map = None
        if self.meta.action_map:
            from agents.setpoint import make_action_map

            self.action_map = make_action_map(self.meta.action_map, params)

    def normalize(self, observation: np.ndarray) -> np.ndarray:
        """The observation as the policy saw it in training (VecNormalize statistics)."""
        if self._norm is None:
            return observation
        mean, std, clip = self._norm
        return np.clip((observation - mean) / std, -clip, clip).astype(np.float32)

    def batch_predict(
        self, observation: np.ndarray, state: Any, episode_start: np.ndarray | None, deterministic: bool
    ) -> tuple[np.ndarray, Any]:
        """Env actions for raw observations ``(n, n_obs)``: the model's, through its residual or map."""
        obs = observation.astype(np.float32)
        x = self.normalize(self._map(obs))
        if deterministic and state is None:
            if self._actor is None:
                from agents.act import DeterministicActor

                self._actor = DeterministicActor(getattr(self.model, "policy", self.model))  # es: a policy
            a = self._actor(x)  # SB3's predict(x, deterministic=True), bit for bit, 2-3x faster
        else:
            a, state = self.model.predict(x, state, episode_start, deterministic)
        if self.residual is not None:
            a = self.residual.compose(obs, a, episode_start)
        if self.action_map is not None:
            a = self.action_map.compose(obs, a)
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
    """``"redline,ool,sac:PATH"`` → ``[("redline", None), ("ool", None), ("sac", "PATH")]``."""
    from agents.baselines import AGENTS as BASELINES

    out: list[tuple[str, str | None]] = []
    for item in (s.strip() for s in spec.split(",")):
        if not item:
            continue
        algo, sep, path = item.partition(":")
        if sep and algo in ALGOS:
            out.append((algo, os.path.normpath(path) if path else path))  # ./a.zip and a.zip: one agent
        elif item in BASELINES or item == "optimal":
            out.append((item, None))
        else:
            models = ", ".join(f"{a}:PATH" for a in ALGOS)
            raise ValueError(
                f"agent must be one of {sorted([*BASELINES, 'optimal'])} or {models}, got {item!r}"
            )
    if not out:
        raise ValueError("--agents must name at least one agent")
    out = list(dict.fromkeys(out))  # the same agent twice is one row
    return out


def agent_labels(parsed: list[tuple[str, str | None]]) -> list[str]:
    """The row label of each parsed agent: ``redline``, ``ppo (model.zip)``, unique among them.

    A model is labelled by its file name; where two models share one (``runs/a/final_model.zip``
    and ``runs/b/final_model.zip``) as many parent folders are added as tell them apart, so no row
    of a table or a ``results.json`` overwrites another.
    """
    paths = [None if arg is None else Path(arg) for _, arg in parsed]
    depth = [1] * len(parsed)

    def label(i: int) -> str:
        name, path = parsed[i][0], paths[i]
        if path is None:
            return name
        parts = path.parts[-depth[i] :] if depth[i] <= len(path.parts) else path.parts
        return f"{name} ({'/'.join(parts)})"

    labels = [label(i) for i in range(len(parsed))]
    while True:
        clash = [i for i, lab in enumerate(labels) if labels.count(lab) > 1 and paths[i] is not None]
        grow = [i for i in clash if depth[i] < len(paths[i].parts)]  # type: ignore[union-attr]
        if not grow:
            break
        for i in grow:
            depth[i] += 1
        labels = [label(i) for i in range(len(parsed))]
    return labels


def make_agent(
    name: str, arg: str | None, params: EnvParams, loaded: dict[str, Any] | None = None
) -> ObservationPolicy:
    """The agent object for a parsed ``--agents`` entry (``loaded``: :func:`load_models`'s result)."""
    from agents.baselines import make_baseline

    if name == "optimal":
        from agents.optimize.reference import OptimalAgent

        return OptimalAgent(params)
    if name not in ALGOS:
        return make_baseline(name, params)
    if arg is None:
        raise ValueError(f"agent {name} needs a model: {name}:PATH")
    model, meta = (loaded or {}).get(arg, (None, None))
    return ModelAgent(arg, params, model, meta, algo=name)


def load_models(
    env_id: str, parsed: list[tuple[str, str | None]], env_kwargs: dict[str, Any] | None = None
) -> dict[str, Any]:
    """Load every model of ``parsed`` with its metadata, checked against ``env_id``'s spaces.

    Returns ``{PATH: (model, meta)}``; raises ``ValueError`` before any episode runs if a model
    has no metadata, was trained with another algorithm than its spec names, or for another env
    id or other spaces.
    """
    specs = [(name, arg) for name, arg in parsed if name in ALGOS and arg is not None]
    if not specs:
        return {}
    # No metadata or another algorithm → refused before torch loads.
    metas = {p: read_model_meta(p, name) for name, p in specs}
    import gymnasium as gym

    import cvpst_gym  # noqa: F401

    venv = gym.make_vec(env_id, num_envs=1, vectorization_mode="vector_entry_point", **(env_kwargs or {}))
    obs_space, act_space = venv.single_observation_space, venv.single_action_space
    venv.close()
    loaded = {}
    for p, meta in metas.items():
        try:
            model = algo_class(meta.algo).load(str(meta.path), device="cpu")
        except (OSError, EOFError, RuntimeError, KeyError, ValueError, pickle.UnpicklingError,
                zipfile.BadZipFile) as exc:  # fmt: skip
            why = " ".join(str(exc).split())  # one line
            raise ValueError(f"{meta.algo}:{p} cannot be loaded ({type(exc).__name__}: {why})") from None
        check_compatible(meta, model, env_id, obs_space, act_space)
        loaded[p] = (model, meta)
    return loaded
