"""The driver-side Tune callback that writes each trial's record as the trial ends.

A module of its own, importable by name, because Tune pickles its callbacks with the experiment
and a resumed sweep unpickles them: a class pickled by reference finds :data:`PROGRESS` (the
running command's progress bar) in this module, not a stale copy. Imports Ray: use it only where
Ray is installed (:mod:`agents.sweep.tune_runner` imports it lazily).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from ray import tune

from cvpst_gym import atomic, strict_json

__all__ = ["PROGRESS", "TrialRecords", "record_path"]

PROGRESS: list[Any] = []
"""The progress bar of the sweep running in this process (empty: none)."""


def record_path(out: Path, index: int) -> Path:
    """Where trial ``index``'s record goes: ``out/trials/<index>.json``."""
    return Path(out) / "trials" / f"{index:05d}.json"


class TrialRecords(tune.Callback):  # type: ignore[misc]
    """Write ``out/trials/<index>.json`` (atomically) when a trial completes or fails."""

    def __init__(self, out: Path, plan: list[dict[str, Any]]) -> None:
        """Records go to ``out/trials``; ``plan`` is the trial list (each record carries its config)."""
        self.out = Path(out)
        self.plan = plan

    def on_trial_complete(self, iteration: int, trials: list, trial: Any, **info: Any) -> None:
        """A trial returned: its record is the JSON its trainable returned."""
        result = trial.last_result or {}
        if "record_json" in result:
            record = json.loads(result["record_json"])
        else:  # pragma: no cover - a trainable always returns its record
            record = {"index": trial.config["index"], "status": "error", "reason": "no record returned"}
        self._write(record)

    def on_trial_error(self, iteration: int, trials: list, trial: Any, **info: Any) -> None:
        """A trial raised: its record is ``"error"`` with the exception's last line."""
        index = int(trial.config["index"])
        err = getattr(trial, "error_file", None) or ""
        text = Path(err).read_text()[-2000:] if err and Path(err).exists() else "the trial raised"
        lines = text.strip().splitlines() or ["the trial raised"]
        self._write({"index": index, "status": "error", "reason": lines[-1]})

    def _write(self, record: dict[str, Any]) -> None:
        index = int(record["index"])
        full = {"index": index, "config": self.plan[index], **record}
        atomic.write_text(record_path(self.out, index), strict_json.dumps(full, indent=2) + "\n")
        for bar in PROGRESS:
            bar.update(1)
