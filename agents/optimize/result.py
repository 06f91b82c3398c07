"""``optimum.json``, the action sequence and (EcoAccel) the front, written as one folder atomically.

The folder ``DIR`` of ``cvpst optimize --out DIR``:

* ``optimum.json`` — ``env_id``, ``task``, ``cycle`` (Cycle-v0), ``metric`` (``"time_to_target_s"``
  or ``"fuel_g"``), ``lower_bound`` (the DP's value; null where the method gives none),
  ``replayed`` (the metric of the sequence replayed in the env: the optimum's value), ``gap``
  (replayed / lower_bound − 1), ``actions_file``, ``assumptions``, ``metrics`` (every metric of the
  replay, as ``cvpst evaluate`` reports them), ``method``, ``env_kwargs``, ``wall_time_s``;
* ``actions.csv`` — one row per 0.1 s step: ``ratio_rate_action, pedal_action`` in [-1, 1];
* EcoAccel: ``front.json`` (``[{"budget_s", "time_s", "fuel_g"}, ...]``) and ``front.png``.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from cvpst_gym import strict_json

ACTIONS_FILE = "actions.csv"
METRICS = {"accel": "time_to_target_s", "eco_accel": "fuel_g", "cycle": "fuel_g"}
"""The metric each task's optimum minimises."""


def actions_csv(actions: np.ndarray) -> str:
    """The sequence as CSV text (a header, then one row per step, full float32 precision)."""
    rows = ["ratio_rate_action,pedal_action"]
    rows += [f"{a:.9g},{b:.9g}" for a, b in np.asarray(actions, dtype=np.float32)]
    return "\n".join(rows) + "\n"


def read_actions(path: str | Path) -> np.ndarray:
    """The sequence of an ``actions.csv`` as ``(T, 2)`` float32."""
    a = np.loadtxt(path, delimiter=",", skiprows=1, dtype=np.float64, ndmin=2)
    return a.astype(np.float32)


def write(
    out: str | Path, optimum: dict[str, Any], actions: np.ndarray, extra: dict[str, Any] | None = None
) -> Path:
    """Write ``optimum.json`` + ``actions.csv`` (+ ``extra``: ``{name: text | figure}``) as ``out``."""
    from cvpst_gym.atomic import output_dir, save_figure

    out = Path(out)
    with output_dir(out, "cvpst optimize") as staging:
        (staging / ACTIONS_FILE).write_text(actions_csv(actions))
        (staging / "optimum.json").write_text(
            strict_json.dumps({**optimum, "actions_file": ACTIONS_FILE}) + "\n"
        )
        for name, item in (extra or {}).items():
            if isinstance(item, str):
                (staging / name).write_text(item)
            else:
                save_figure(item, staging / name, dpi=110)
    return out


def read(path: str | Path) -> tuple[dict[str, Any], np.ndarray]:
    """``optimum.json`` of a folder (or the file itself) and its action sequence."""
    p = Path(path)
    p = p / "optimum.json" if p.is_dir() else p
    if not p.is_file():
        raise ValueError(
            f"optimum must be a folder written by cvpst optimize, got {str(path)!r} (no optimum.json)"
        )
    opt = json.loads(p.read_text())
    return opt, read_actions(p.parent / opt["actions_file"])
