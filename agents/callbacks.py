"""Training callbacks: physics metrics of finished episodes to the logger under ``cvpst/``.

The metrics are the ones :mod:`agents.metrics` computes for evaluation, accumulated from the
per-step ``info`` dicts the env returns (no access to the env's internals): time to target, fuel
per episode, constraint violations and mean engine efficiency (on drive cycles: fuel economy,
tracking RMS and time in the band), averaged over the episodes that ended since the last rollout
was logged.
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback, EvalCallback

from agents.metrics import EpisodeRecorder

LOGGED_KEYS = (
    "time_to_target_s", "success", "fuel_g", "violation_steps", "engine_efficiency",
    "fuel_l_per_100km", "tracking_rms_kmh", "time_in_band",
)  # fmt: skip
"""Summary keys logged under ``cvpst/`` where the episodes have them (the last three: drive cycles)."""


class PhysicsMetricsCallback(BaseCallback):
    """Record ``cvpst/*`` episode metrics (time to target, fuel, violations, engine efficiency)."""

    def __init__(self, verbose: int = 0) -> None:
        """Create the callback."""
        super().__init__(verbose)
        self._recorders: list[EpisodeRecorder] = []
        self._done: list[dict[str, float]] = []

    def _on_training_start(self) -> None:
        n = self.training_env.num_envs
        self._recorders = [EpisodeRecorder() for _ in range(n)]

    def _on_step(self) -> bool:
        infos: list[dict[str, Any]] = self.locals["infos"]
        dones = self.locals["dones"]
        for i, info in enumerate(infos):
            self._recorders[i].add(info)
            if dones[i]:
                self._done.append(self._recorders[i].summary())
                self._recorders[i] = EpisodeRecorder()
        return True

    def _on_rollout_end(self) -> None:
        if not self._done:
            return
        for k in LOGGED_KEYS:
            vals = np.array([d[k] for d in self._done if k in d], dtype=float)
            vals = vals[np.isfinite(vals)]
            if vals.size:
                self.logger.record(f"cvpst/{k}", float(vals.mean()))
        self.logger.record("cvpst/episodes", len(self._done))
        self._done = []


class ResumableEvalCallback(EvalCallback):
    """SB3's ``EvalCallback`` that continues an earlier run's evaluations instead of restarting them.

    If ``<log_path>/evaluations.npz`` exists (a resumed run directory), its timesteps, results and
    episode lengths are loaded and new evaluations are appended to them, and the best mean reward
    is restored from them: ``best_model.zip`` is replaced only by a model that beats every
    earlier evaluation, not by the first one after the resume (SB3 restarts from −inf).
    """

    def _init_callback(self) -> None:
        super()._init_callback()
        path = None if self.log_path is None else f"{self.log_path}.npz"  # np.savez adds .npz
        if path is None or not os.path.exists(path):
            return
        with np.load(path) as old:
            results = [list(r) for r in old["results"]]
            if results and len(results[0]) != self.n_eval_episodes:
                raise ValueError(
                    f"--eval-episodes must match the {len(results[0])} episodes of the evaluations "
                    f"in {path} to append to them, got --eval-episodes={self.n_eval_episodes}"
                )
            self.evaluations_timesteps = [int(t) for t in old["timesteps"]]
            self.evaluations_results = results
            self.evaluations_length = [list(n) for n in old["ep_lengths"]]
            if "successes" in old.files:
                self.evaluations_successes = [list(x) for x in old["successes"]]
        if self.evaluations_results:
            self.best_mean_reward = float(max(np.mean(r) for r in self.evaluations_results))
