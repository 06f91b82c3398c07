"""Training callbacks: physics metrics of finished episodes to the logger under ``cvpst/``.

The metrics are the ones :mod:`agents.metrics` computes for evaluation, accumulated from the
per-step ``info`` dicts the env returns (no access to the env's internals): time to target, fuel
per episode, constraint violations and mean engine efficiency (on drive cycles: fuel economy,
tracking RMS and time in the band), averaged over the episodes that ended since the last rollout
was logged.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback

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
