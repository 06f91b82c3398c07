"""The episode runner: agents through the native vector env, every step's info recorded.

:func:`run_episodes` runs one agent on ``n`` episodes at once (one car per episode, seeds
``seed + i``) and returns one :class:`~agents.metrics.EpisodeRecorder` per episode;
:func:`run_agent` does it for an entry of ``cvpst evaluate --agents`` (:mod:`agents.load`) and
adds the episodes' metrics; :func:`aggregate` gives their mean and spread. :func:`agents.evaluate.evaluate`
calls these for every row of its tables, ``benchmarks/bench_cycle.py`` times :func:`run_agent`, and
:mod:`agents.optimize.replay` scores action sequences with :func:`run_episodes`.
"""

from __future__ import annotations

import operator
from typing import Any

import numpy as np

from agents.load import make_agent
from agents.metrics import SUMMARY_KEYS, TRACE_KEYS, EpisodeRecorder

__all__ = ["aggregate", "run_agent", "run_episodes"]


def run_episodes(
    env_id: str,
    agent_factory: Any,
    episodes: int,
    seed: int,
    env_kwargs: dict[str, Any] | None = None,
    compiled: bool = True,
) -> list[EpisodeRecorder]:
    """Run ``episodes`` episodes (one car each, seeds ``seed + i``) and record every step's info.

    ``agent_factory(params)`` builds the agent from the env's parameters. Each step copies only
    the quantities the recorders keep (:data:`agents.metrics.TRACE_KEYS`) into one preallocated
    array, so the loop costs little beside the env's step and the agent's ``predict``. An agent
    whose control law is compiled offers ``closed_loop`` (the cycle tracker,
    :meth:`agents.cycle_baselines.CycleTracker.closed_loop`): then, unless ``compiled`` is False,
    the whole loop runs in one compiled call, with the same episodes as through ``predict``.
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
    trace = np.empty((episodes, len(keys), limit + 1))  # episode, quantity, step (the reset first)
    trace[:, :, 0].T[:] = values(info)
    closed_loop = getattr(agent, "closed_loop", None)
    if closed_loop is not None and compiled:
        length = closed_loop(venv.unwrapped, obs, keys, trace)
    else:
        length = np.ones(episodes, dtype=np.int64)  # rows of each episode: up to and with its last step
        done = np.zeros(episodes, dtype=bool)
        for t in range(1, limit + 1):
            action, _ = agent.predict(obs, deterministic=True)
            obs, _, term, trunc, info = venv.step(action)
            trace[:, :, t].T[:] = values(info)
            length += ~done
            done |= term | trunc
            if done.all():
                break
    venv.close()
    return [
        EpisodeRecorder.from_arrays(dict(zip(keys, trace[i, :, : length[i]], strict=True)))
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
