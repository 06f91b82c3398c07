"""Training callbacks: physics metrics to the logger, SB3's evaluation and checkpoints made safe.

:class:`PhysicsMetricsCallback` logs them under ``cvpst/``; :class:`ResumableEvalCallback` and
:class:`AtomicCheckpointCallback` are SB3's evaluation and checkpoint callbacks made resumable and
atomic (:mod:`agents.saving`).

The metrics are the ones :mod:`agents.metrics` computes for evaluation, accumulated from the
per-step ``info`` dicts the env returns (no access to the env's internals): time to target, fuel
per episode, constraint violations and mean engine efficiency (on drive cycles: fuel economy,
tracking RMS and time in the band), averaged over the episodes that ended since the last rollout
was logged.
"""

from __future__ import annotations

import zipfile
from pathlib import Path
from typing import Any

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback, CheckpointCallback, EvalCallback

from agents.metrics import EpisodeRecorder
from agents.saving import publish, save_atomically, save_with_statistics
from cvpst_gym import atomic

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
    """SB3's ``EvalCallback`` that continues an earlier run's evaluations and writes them atomically.

    If ``<log_path>/evaluations.npz`` exists (a resumed run directory), its timesteps, results and
    episode lengths are loaded and new evaluations are appended to them, and the best mean reward
    is restored from them: ``best_model.zip`` is replaced only by a model that beats every
    earlier evaluation, not by the first one after the resume (SB3 restarts from −inf).

    SB3 writes the log with ``np.savez`` straight to its path; here it writes it to
    ``.evaluations.partial.npz`` beside it, which is renamed onto ``evaluations.npz`` once it
    holds every evaluation (:func:`agents.saving.publish`): a Ctrl-C or a kill during the
    write leaves the previous log whole.
    """

    _log: Path | None = None

    def _init_callback(self) -> None:
        super()._init_callback()
        if self.log_path is None:
            return
        if self._log is None:  # a second learn() keeps the paths of the first
            self._log = Path(f"{self.log_path}.npz")  # np.savez adds .npz
            self.log_path = str(self._log.with_name(f".{self._log.stem}.partial"))
        Path(f"{self.log_path}.npz").unlink(missing_ok=True)  # left by a killed run
        if not self._log.exists():
            return
        with np.load(self._log) as old:
            results = [list(r) for r in old["results"]]
            if results and len(results[0]) != self.n_eval_episodes:
                raise ValueError(
                    f"--eval-episodes must match the {len(results[0])} episodes of the evaluations "
                    f"in {self._log} to append to them, got --eval-episodes={self.n_eval_episodes}"
                )
            self.evaluations_timesteps = [int(t) for t in old["timesteps"]]
            self.evaluations_results = results
            self.evaluations_length = [list(n) for n in old["ep_lengths"]]
            if "successes" in old.files:
                self.evaluations_successes = [list(x) for x in old["successes"]]
        if self.evaluations_results:
            self.best_mean_reward = float(max(np.mean(r) for r in self.evaluations_results))

    def _on_step(self) -> bool:
        try:
            return super()._on_step()
        finally:
            if self.eval_freq > 0 and self.n_calls % self.eval_freq == 0:  # SB3's test: it evaluated
                self.publish_log()

    def publish_log(self) -> None:
        """Rename the log SB3 has just written onto ``evaluations.npz`` if it is complete.

        Called after each evaluation, and by :class:`SaveBestCallback` before it saves a new best
        model, so that a kill between the two never leaves a best model whose evaluation the log
        lacks (a resumed run would restore a lower best score and replace that model).
        """
        if self._log is not None and self.log_path is not None:
            publish(Path(f"{self.log_path}.npz"), self._log, self._complete)

    def _complete(self, partial: Path) -> bool:
        """True if ``partial`` holds every evaluation made so far, each array whole.

        A Ctrl-C inside ``np.savez`` still leaves a readable zip (numpy closes it on the way
        out), with the later arrays missing or cut short: every array is read in full and
        compared with the evaluations held in memory.
        """
        expected = {
            "timesteps": self.evaluations_timesteps,
            "results": self.evaluations_results,
            "ep_lengths": self.evaluations_length,
        }
        if self.evaluations_successes:
            expected["successes"] = self.evaluations_successes
        try:
            with np.load(partial) as log:
                return set(log.files) == set(expected) and all(
                    np.array_equal(log[k], np.asarray(v), equal_nan=True) for k, v in expected.items()
                )
        except (OSError, EOFError, KeyError, ValueError, zipfile.BadZipFile):
            return False


class AtomicCheckpointCallback(CheckpointCallback):
    """SB3's ``CheckpointCallback``, each file written atomically and a checkpoint saved whole.

    The model and its VecNormalize statistics are saved in one uninterruptible block
    (:func:`agents.saving.save_with_statistics`): a Ctrl-C waits for both, so a checkpoint is never
    a model without the statistics ``--resume`` would load with it. The replay buffer, if asked
    for, is saved atomically too.
    """

    def _on_step(self) -> bool:
        if self.n_calls % self.save_freq != 0:
            return True
        stats = self._checkpoint_path("vecnormalize_", extension="pkl") if self.save_vecnormalize else None
        with atomic.uninterrupted():
            save_with_statistics(self.model, self._checkpoint_path(extension="zip"), stats)
            buffer = getattr(self.model, "replay_buffer", None)
            if self.save_replay_buffer and buffer is not None:
                path = self._checkpoint_path("replay_buffer_", extension="pkl")
                save_atomically(self.model.save_replay_buffer, path)  # type: ignore[attr-defined]
        return True


class SaveBestCallback(BaseCallback):
    """Save ``best_model.zip`` and ``best_vecnormalize.pkl`` in ``folder``, together.

    It is EvalCallback's ``callback_on_new_best``, with EvalCallback's ``best_model_save_path``
    None: SB3's EvalCallback saves the best model itself and then calls this callback for anything
    else; a Ctrl-C between the two would leave a new best model beside older statistics. Here
    both are saved in one uninterruptible block (:func:`agents.saving.save_with_statistics`).
    """

    def __init__(self, folder: str | Path, verbose: int = 0) -> None:
        """Save into ``folder``."""
        super().__init__(verbose)
        self.folder = Path(folder)

    def _on_step(self) -> bool:
        if isinstance(self.parent, ResumableEvalCallback):  # the log first: its docstring
            self.parent.publish_log()
        folder = self.folder
        save_with_statistics(self.model, folder / "best_model.zip", folder / "best_vecnormalize.pkl")
        return True
