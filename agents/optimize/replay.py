"""An action sequence driven through the registered env, scored with the project's episode metrics."""

from __future__ import annotations

from typing import Any

import numpy as np


class SequenceAgent:
    """Replays a fixed action sequence ``(T, 2)`` (or one per car, ``(T, n, 2)``), one row per step.

    SB3's ``predict`` signature; the step counter starts at the first call. Past the end of the
    sequence it repeats the last row (an episode that runs longer than the optimised one).
    """

    def __init__(self, actions: np.ndarray) -> None:
        """Keep ``actions`` (clipped to the action space); raises ValueError on a bad shape or value."""
        a = np.asarray(actions, dtype=np.float32)
        if a.ndim not in (2, 3) or a.shape[-1] != 2 or a.shape[0] == 0:
            raise ValueError(f"actions must have shape (T, 2) or (T, n, 2) with T >= 1, got {a.shape}")
        if not np.isfinite(a).all():
            raise ValueError("actions must be finite")
        self.actions = np.clip(a, -1.0, 1.0)
        self.t = 0

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        """The sequence's next row (for a batch: the same row, or row ``t`` of each car)."""
        row = self.actions[min(self.t, len(self.actions) - 1)]
        self.t += 1
        if np.ndim(observation) == 1:
            return (row if row.ndim == 1 else row[0]).copy(), state
        n = np.shape(observation)[0]
        return (np.broadcast_to(row, (n, 2)) if row.ndim == 1 else row).copy(), state


def replay(
    env_id: str, actions: np.ndarray, env_kwargs: dict[str, Any] | None = None, seed: int = 0
) -> tuple[dict[str, float], dict[str, np.ndarray]]:
    """Drive ``actions`` through one nominal episode of ``env_id``; its metrics and its trace.

    The metrics are :meth:`agents.metrics.EpisodeRecorder.summary`'s, the numbers ``cvpst
    evaluate`` reports for every agent.
    """
    from agents.evaluate import run_episodes

    (rec,) = run_episodes(env_id, lambda _p: SequenceAgent(actions), 1, seed, env_kwargs)
    return rec.summary(), rec.trace()
