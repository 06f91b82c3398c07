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

from agents.sweep.tune_runner import REUSED, record_path
from cvpst_gym import atomic, strict_json

__all__ = ["PROGRESS", "TrialRecords"]

PROGRESS: list[Any] = []
"""The progress bar of the sweep running in this process (empty: none)."""


class TrialRecords(tune.Callback):  # type: ignore[misc]
    """Write ``out/trials/<index>.json`` (atomically) for each trial of a Tune task that ends."""

    def __init__(self, out: Path, plan: list[dict[str, Any]]) -> None:
        """Records go to ``out/trials``; ``plan`` is the trial list (each record carries its config)."""
        self.out = Path(out)
        self.plan = plan

    def on_trial_complete(self, iteration: int, trials: list, trial: Any, **info: Any) -> None:
        """A Tune task returned: its records are the JSON list its trainable returned."""
        result = trial.last_result or {}
        if "records_json" in result:
            for record in json.loads(result["records_json"]):
                self._write(record)
        else:  # pragma: no cover - a trainable always returns its records
            for index in trial.config["indices"]:
                self._write({"index": index, "status": "error", "reason": "no record returned"})

    def on_trial_error(self, iteration: int, trials: list, trial: Any, **info: Any) -> None:
        """A Tune task died (its worker, not a trial: those are caught): each of its trials is ``"error"``."""
        err = getattr(trial, "error_file", None) or ""
        text = Path(err).read_text()[-2000:] if err and Path(err).exists() else "the Tune task failed"
        lines = text.strip().splitlines() or ["the Tune task failed"]
        for index in trial.config["indices"]:
            self._write({"index": int(index), "status": "error", "reason": lines[-1]})

    def _write(self, record: dict[str, Any]) -> None:
        if record.pop(REUSED, False):  # found already written: the record and the bar have it
            return
        index = int(record["index"])
        full = {"index": index, "config": self.plan[index], **record}
        atomic.write_text(record_path(self.out, index), strict_json.dumps(full, indent=2) + "\n")
        for bar in PROGRESS:
            bar.update(1)
