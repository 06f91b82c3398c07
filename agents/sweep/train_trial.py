"""One training trial: a ``cvpst train`` run, then its best model on the nominal episode.

:func:`run_train_trial` takes a trial of :func:`agents.sweep.config.train_trials` (``env``,
``algo``, ``config_file``, ``seed``, ``timesteps``, ``hyperparameters``, ``eval_episodes``,
``n_envs``) and the sweep's folder:

1. the algorithm's config file with the trial's hyperparameters written over the env's section is
   saved as ``DIR/runs/<index>.yml`` (rl-zoo3's format, so the run can be repeated by hand with
   ``cvpst train --config DIR/runs/<index>.yml``);
2. :func:`agents.train.train` trains into ``DIR/runs/<index>/`` with one torch thread, as
   ``cvpst train`` would;
3. the best model drives the registered env's nominal episode (``eval_episodes`` of them) through
   :func:`agents.runner.run_episodes`, and its metrics, with the fraction of the optimum
   (:func:`agents.optimize.reference.fraction_of_optimum`), are the trial's. On Cycle-v0 that
   episode is the whole cycle the EvalCallback selected the model on (the config's
   ``eval_env_kwargs``), and the metrics are fuel, time in band, tracking and violations.
"""

from __future__ import annotations

import os
import time
from pathlib import Path
from typing import Any

import numpy as np
import yaml

__all__ = ["CYCLE_TRIAL_KEYS", "REACH_TRIAL_KEYS", "run_train_trial", "trial_config_file"]

REACH_TRIAL_KEYS = ("time_to_target_s", "fuel_g", "success", "violation_steps")
"""Metrics of a trial on Accel-v0 or EcoAccel-v0 (means over its nominal episodes)."""
CYCLE_TRIAL_KEYS = ("fuel_g", "fuel_l_per_100km", "time_in_band", "tracking_rms_kmh", "violation_steps")
"""Metrics of a trial on Cycle-v0 (the whole selection cycle: :func:`run_train_trial`)."""


def trial_config(trial: dict[str, Any]) -> dict[str, Any]:
    """The trial's config: the algorithm's file with its hyperparameters over the env's section.

    Where the file has no section for the env, over ``default:``.
    """
    data = yaml.safe_load(Path(trial["config_file"]).read_text()) or {}
    env = trial["env"]
    section = dict(data.get(env) or data.get("default") or {})
    section.update(trial["hyperparameters"])
    data[env] = section
    return data


def trial_config_file(trial: dict[str, Any], path: Path) -> Path:
    """Write the trial's config (:func:`trial_config`) to ``path``."""
    from cvpst_gym import atomic

    atomic.write_text(path, yaml.safe_dump(trial_config(trial), sort_keys=False))
    return path


def run_train_trial(trial: dict[str, Any], out: str | Path, index: int) -> dict[str, Any]:
    """The record of one training trial (module docstring)."""
    from agents.evaluate import gym_task
    from agents.load import make_agent
    from agents.optimize.reference import fraction_of_optimum
    from agents.runner import run_episodes
    from agents.train import train

    t0 = time.perf_counter()
    runs = Path(out) / "runs"
    cfg = trial_config_file(trial, runs / f"{index:05d}.yml")
    timesteps = int(trial["timesteps"])
    run = train(
        trial["env"],
        config=cfg,
        algo=trial["algo"],
        out=runs / f"{index:05d}",
        seed=int(trial["seed"]),
        timesteps=timesteps,
        n_envs=trial.get("n_envs"),
        eval_freq=max(timesteps // 5, 1),
        eval_episodes=1,
        checkpoint_freq=int(trial.get("checkpoint_freq") or timesteps),
        threads=1,
        progress_bar=False,
    )
    train_s = time.perf_counter() - t0
    model = str(run / "best_model.zip")
    resolved = yaml.safe_load((run / "config.yml").read_text())
    task = gym_task(trial["env"])
    # A drive cycle is scored on the episode its best model was selected on (the config's
    # eval_env_kwargs, UDDS in the shipped configs), as the EvalCallback scored it.
    eval_kwargs = dict(resolved.get("eval_env_kwargs") or {}) if task == "cycle" else {}
    cycle = eval_kwargs.get("cycle")
    # The drive-cycle optima are of whole cycles: a window of one has none.
    has_optimum = task != "cycle" or (isinstance(cycle, str) and eval_kwargs.get("window_s") is None)
    episodes = int(trial["eval_episodes"])
    recs = run_episodes(trial["env"], lambda p: make_agent(trial["algo"], model, p), episodes, 0, eval_kwargs)
    summaries = [r.summary() for r in recs]
    keys = CYCLE_TRIAL_KEYS if task == "cycle" else REACH_TRIAL_KEYS
    metrics: dict[str, Any] = {
        k: float(np.nanmean([s[k] for s in summaries]))
        if any(np.isfinite(s[k]) for s in summaries)
        else float("nan")
        for k in keys
    }
    metrics["fraction_of_optimum"] = fraction_of_optimum(task, summaries[0], cycle) if has_optimum else None
    metrics["timesteps_done"] = int(resolved.get("timesteps_done", timesteps))
    metrics["train_time_s"] = train_s
    return {
        "status": "ok",
        "reason": None,
        "metrics": metrics,
        "run_dir": str(run),
        "pid": os.getpid(),
        "trial_time_s": time.perf_counter() - t0,
    }
