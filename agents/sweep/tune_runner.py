"""Run a sweep's trials on Ray Tune: embedded on this machine, or on a cluster; resumable.

:func:`run_sweep` is ``cvpst sweep``:

* **Ray.** Without ``address`` a local Ray starts inside the command with ``num_cpus`` = this
  machine's cores (nothing to set up, no dashboard, no usage report); ``address="auto"`` or
  ``"HOST:PORT"`` joins a running cluster (``ray start --head`` on its head node). Each trial takes
  one CPU, so as many trials run at once as the cluster has CPUs (or ``max_concurrent_trials``).
* **Trials.** The sweep file's trials (:mod:`agents.sweep.config`) go to Tune as one grid over
  *tasks* of at most ``trials_per_task`` consecutive trials (design sweeps: 8 by default, so that
  Tune's fixed cost per task is shared by trials of about a second; training sweeps: 1), shrinking
  to single trials at the end so that the workers finish together (:func:`chunks`). A task runs
  :func:`agents.sweep.design_trial.run_design_trial` or
  :func:`agents.sweep.train_trial.run_train_trial` for each of its trials in a Tune worker and
  returns their records. A rejected design is a result, not an error; an exception inside a trial
  marks that trial ``"error"`` with its message and the sweep goes on.
* **Where things go.** Tune's experiment state in ``DIR/tune``; each finished trial's record in
  ``DIR/trials/<index>.json``, written by the driver (so it works on a cluster too) as the trial
  ends; at the end the reports of :mod:`agents.sweep.report`. Every file is written atomically.
* **Interrupted, resumed.** Ctrl-C stops the sweep; Tune saves its state, and the command exits
  130 naming ``--resume``. ``--resume`` restores the experiment with Tune's ``Tuner.restore``:
  finished trials are not run again, unfinished and errored ones are.
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path
from typing import Any

from cvpst_gym import atomic, strict_json

__all__ = ["run_sweep"]

EXPERIMENT = "tune"
"""Tune's experiment folder inside the sweep's ``DIR``."""
TRIALS = "trials"
"""The per-trial records' folder inside ``DIR``."""
PLAN = "sweep_plan.json"
"""The expanded trials of the sweep, written at the start; ``--resume`` must find the same plan."""


def _ray() -> Any:
    try:
        import ray
        from ray import tune
    except ModuleNotFoundError as exc:
        raise ValueError(
            f"cvpst sweep needs Ray Tune: pip install 'cvpst-gym[ray]' (module {exc.name!r} is missing)"
        ) from None
    return ray, tune


def run_trial(trial: dict[str, Any], out: str | Path, index: int) -> dict[str, Any]:
    """The record of trial ``index`` of a sweep into ``out`` (a design or a training trial)."""
    if trial["kind"] == "design":
        from agents.sweep.design_trial import run_design_trial

        return run_design_trial(trial)
    from agents.sweep.train_trial import run_train_trial

    return run_train_trial(trial, out, index)


def run_task(trials: list[dict[str, Any]], out: str | Path, indices: list[int]) -> list[dict[str, Any]]:
    """The records of the trials ``indices``, one Tune task's work, run one after the other.

    An exception inside a trial (anything but a design the rules refuse, which is a ``rejected``
    record) makes that trial's record ``"error"`` with the exception's text; the others still run.
    A trial whose ``ok`` or ``rejected`` record of the same config is already in ``out/trials`` is
    not run again: a sweep killed before Tune saved its state (``kill -9``, a lost node) resumes
    with Tune re-running its unfinished tasks, and their finished trials keep their records (where
    the worker sees the driver's folder; elsewhere they are recomputed, to the same numbers).
    """
    import traceback

    records = []
    for index in indices:
        done = _finished_record(out, index, trials[index])
        if done is not None:
            records.append({"index": index, **done, REUSED: True})
            continue
        try:
            record = run_trial(trials[index], out, index)
        except Exception as exc:  # noqa: BLE001 - one trial's failure must not end the sweep
            where = traceback.extract_tb(exc.__traceback__)[-1]
            record = {
                "status": "error",
                "reason": f"{type(exc).__name__}: {exc} ({Path(where.filename).name}:{where.lineno})",
            }
        records.append({"index": index, **record})
    return records


REUSED = "_reused"
"""Marks a record :func:`run_task` found already written (the driver does not write it again)."""


def _finished_record(out: str | Path, index: int, trial: dict[str, Any]) -> dict[str, Any] | None:
    """Trial ``index``'s record in ``out/trials`` if it finished (ok or rejected) with ``trial``'s config."""
    path = record_path(Path(out), index)
    try:
        record = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    if record.get("status") not in ("ok", "rejected") or record.get("config") != strict_json.to_strict(trial):
        return None
    return {k: v for k, v in record.items() if k not in ("index", "config")}


def _trainable(trials: list[dict[str, Any]], out: Path) -> Any:
    def trainable(config: dict[str, Any]) -> dict[str, Any]:
        records = run_task(trials, out, list(config["indices"]))
        result: dict[str, Any] = {
            "records_json": strict_json.dumps(records),
            "trials": len(records),
            "trials_ok": sum(r["status"] == "ok" for r in records),
        }
        if len(records) == 1:  # Tune's own tables and analysis see the trial's metrics
            m = records[0].get("metrics") or {}
            result.update({k: v for k, v in m.items() if isinstance(v, int | float) and v is not None})
        return result

    return trainable


def chunks(n: int, size: int, workers: int = 1) -> list[list[int]]:
    """Trial indices ``0 … n-1`` in Tune tasks of at most ``size`` consecutive trials.

    Tasks shrink towards the end (guided scheduling): each takes at most a ``2 · workers``-th of
    the trials still left, so the last ones are single trials and no worker waits long at the end
    of the sweep for another's long task.
    """
    out, i = [], 0
    while i < n:
        k = max(1, min(size, -(-(n - i) // (2 * workers))))
        out.append(list(range(i, i + k)))
        i += k
    return out


def start_local_ray(ray: Any) -> None:
    """A new Ray in this process with this machine's cores, even where RAY_ADDRESS names a cluster."""
    ray.init(
        address="local", num_cpus=os.cpu_count(), include_dashboard=False, log_to_driver=False,
        logging_level="ERROR",
    )  # fmt: skip


def make_tuner(
    tune: Any,
    trainable: Any,
    tasks: list[list[int]],
    out: Path,
    callbacks: list[Any] | None = None,
    max_concurrent: int | None = None,
) -> Any:
    """Tune's tuner of a sweep: one grid point per task of trial indices, state in ``out/tune``."""
    return tune.Tuner(
        trainable,
        param_space={"indices": tune.grid_search(tasks)},
        tune_config=tune.TuneConfig(reuse_actors=True, max_concurrent_trials=max_concurrent),
        run_config=tune.RunConfig(
            name=EXPERIMENT, storage_path=str(out), verbose=0, callbacks=callbacks or [], log_to_file=True
        ),
    )


def record_path(out: Path, index: int) -> Path:
    """Where trial ``index``'s record goes: ``out/trials/<index>.json``."""
    return Path(out) / TRIALS / f"{index:05d}.json"


def read_records(out: Path, n: int) -> list[dict[str, Any] | None]:
    """The records of trials ``0 … n-1`` found in ``out/trials`` (None where a trial has none yet)."""
    paths = [record_path(out, i) for i in range(n)]
    return [json.loads(p.read_text()) if p.exists() else None for p in paths]


def _probe(address: str, timeout_s: float = 5.0) -> None:
    """Fail at once if ``HOST:PORT`` takes no connection (``ray.init`` would retry for minutes)."""
    import socket

    if address in ("auto", "local") or address.startswith(("ray://", "http")):
        return  # "auto" finds a running Ray on this node itself, and fails at once without one
    host, sep, port = address.rpartition(":")
    if not sep or not port.isdigit():
        raise ValueError(f"--address must be auto or HOST:PORT, got --address={address}")
    try:
        with socket.create_connection((host or "127.0.0.1", int(port)), timeout=timeout_s):
            pass
    except OSError as exc:
        raise ValueError(
            f"--address must name a running Ray cluster (ray start --head), got --address={address}: "
            f"nothing answers there ({exc.strerror or type(exc).__name__})"
        ) from None


def check_inputs(config: str | Path, out: str | Path, resume: bool, num_samples: int | None) -> Any:
    """Validate everything before Ray starts; return the loaded sweep (:func:`load_sweep`)."""
    from agents.sweep.config import load_sweep
    from cvpst_gym.cli import checks

    sweep = load_sweep(config, num_samples)
    out = checks.writable_folder("--out", out)
    state = Path(out) / EXPERIMENT
    if resume:
        if not state.exists() or not (Path(out) / PLAN).exists():
            raise ValueError(
                f"--resume needs an interrupted sweep in --out, got --out={out} (no {EXPERIMENT}/ and {PLAN})"
            )
        plan = json.loads((Path(out) / PLAN).read_text())
        if plan["trials"] != strict_json.to_strict(sweep.trials):
            raise ValueError(
                f"--resume must be given the sweep that was interrupted: {out}/{PLAN} holds "
                f"{len(plan['trials'])} other trials than --config {config} (with --num-samples) expands to "
                f"({len(sweep.trials)})"
            )
    elif state.exists():
        raise ValueError(
            f"--out must be a new folder or an interrupted sweep to --resume, got --out={out} "
            f"(it holds a sweep already: {state})"
        )
    elif Path(out).is_dir() and any(Path(out).iterdir()):
        raise ValueError(f"--out must be a new or empty folder, got --out={out} (it holds other files)")
    return sweep


def run_sweep(
    config: str | Path,
    out: str | Path,
    address: str | None = None,
    num_samples: int | None = None,
    resume: bool = False,
    progress: bool = True,
) -> list[dict[str, Any]]:
    """Run (or resume) a sweep; write its records and reports into ``out``; return the records."""
    sweep = check_inputs(config, out, resume, num_samples)
    ray, tune = _ray()
    out = Path(out).absolute()
    trials = sweep.trials
    os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
    os.environ.setdefault("TUNE_DISABLE_AUTO_CALLBACK_LOGGERS", "1")  # no per-trial CSV/JSON/TB loggers
    os.environ.setdefault("RAY_AIR_NEW_OUTPUT", "0")
    t0 = time.perf_counter()
    if address is None:
        start_local_ray(ray)
    else:
        _probe(address)
        try:
            ray.init(address=address, log_to_driver=False, logging_level="ERROR")
        except (ConnectionError, RuntimeError, ValueError) as exc:
            raise ValueError(
                f"--address must name a running Ray cluster (ray start --head), got --address={address}: "
                f"{str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__}"
            ) from None
    started = time.perf_counter() - t0
    if not resume:  # only once Ray runs: a sweep that cannot start leaves nothing behind
        plan = {"config_file": str(sweep.path), "kind": sweep.kind, "trials": trials}
        atomic.write_text(out / PLAN, strict_json.dumps(plan, indent=2) + "\n")
    done_before = sum(r is not None for r in read_records(out, len(trials)))
    from agents.sweep import records as rec

    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=len(trials), initial=done_before, desc=f"sweep {sweep.path.name}", unit="trial")
        rec.PROGRESS.append(bar)
    trainable = tune.with_resources(_trainable(trials, out), {"cpu": 1})
    callbacks = [rec.TrialRecords(out, trials)]
    try:
        if resume:
            tuner = tune.Tuner.restore(
                str(out / EXPERIMENT),
                trainable,
                resume_unfinished=True,
                resume_errored=False,
                restart_errored=True,
            )
        else:
            workers = max(1, int(ray.cluster_resources().get("CPU", 1)))
            if sweep.max_concurrent_trials:
                workers = min(workers, sweep.max_concurrent_trials)
            tasks = chunks(len(trials), sweep.trials_per_task, workers)
            tuner = make_tuner(tune, trainable, tasks, out, callbacks, sweep.max_concurrent_trials)
        t_fit = time.perf_counter()
        tuner.fit()
        fit = time.perf_counter() - t_fit
    finally:
        if bar is not None:
            bar.close()
        rec.PROGRESS.clear()
        ray.shutdown()
    wall = time.perf_counter() - t0
    records = read_records(out, len(trials))
    missing = [i for i, r in enumerate(records) if r is None]
    if missing:
        raise KeyboardInterrupt(
            f"{len(trials) - len(missing)} of {len(trials)} trials done; continue with "
            f"cvpst sweep --config {config} --out {out} --resume"
        )
    from agents.sweep.report import write_reports

    done = [r for r in records if r is not None]
    run = {"wall_time_s": wall, "ray_start_s": started, "tune_fit_s": fit, "address": address or "local"}
    write_reports(out, sweep, done, run)
    return done
