"""An action sequence driven through the registered env, scored with the project's episode metrics."""

from __future__ import annotations

from typing import Any

import numpy as np

from cvpst_gym.envs.params import EnvParams
from cvpst_gym.envs.policy import ObservationPolicy


class SequenceAgent(ObservationPolicy):
    """Replays a fixed action sequence ``(T, 2)`` (or one per car, ``(T, n, 2)``), one row per step.

    An :class:`~cvpst_gym.envs.policy.ObservationPolicy` whose law ignores the observation; the step
    counter starts at the first call. Past the end of the sequence it repeats the last row (an
    episode that runs longer than the optimised one).
    """

    def __init__(self, params: EnvParams, actions: np.ndarray) -> None:
        """Keep ``actions`` (clipped to the action space); raises ValueError on a bad shape or value."""
        super().__init__(params)
        a = np.asarray(actions, dtype=np.float32)
        if a.ndim not in (2, 3) or a.shape[-1] != 2 or a.shape[0] == 0:
            raise ValueError(f"actions must have shape (T, 2) or (T, n, 2) with T >= 1, got {a.shape}")
        if not np.isfinite(a).all():
            raise ValueError("actions must be finite")
        self.actions = np.clip(a, -1.0, 1.0)
        self.t = 0

    def batch_predict(
        self, observation: np.ndarray, state: Any, episode_start: np.ndarray | None, deterministic: bool
    ) -> tuple[np.ndarray, Any]:
        """The sequence's next row, for every car of the batch (or row ``t`` of each car)."""
        row = self.actions[min(self.t, len(self.actions) - 1)]
        self.t += 1
        return np.broadcast_to(row, (observation.shape[0], 2)), state


def replay(
    env_id: str, actions: np.ndarray, env_kwargs: dict[str, Any] | None = None, seed: int = 0
) -> tuple[dict[str, float], dict[str, np.ndarray]]:
    """Drive ``actions`` through one nominal episode of ``env_id``; its metrics and its trace.

    The metrics are :meth:`agents.metrics.EpisodeRecorder.summary`'s, the numbers ``cvpst
    evaluate`` reports for every agent.
    """
    from agents.evaluate import run_episodes

    (rec,) = run_episodes(env_id, lambda p: SequenceAgent(p, actions), 1, seed, env_kwargs)
    return rec.summary(), rec.trace()
