"""Ray Tune's overhead per design trial against running the same trials serially, in one process.

The trials are the first ``--trials`` of a design sweep file (default the shipped
``sweep_design.yml``). Measured in this order, in one process:

1. **serial**: each trial's :func:`agents.sweep.design_trial.run_design_trial` in this process,
   after one warm-up trial (so Numba's compile or cache load is not timed); the sum ``S``;
2. **a process pool**: the same trials on a plain ``multiprocessing`` pool of ``P`` (the
   machine's cores) fresh processes, their start and imports included as Tune's workers' are:
   what the cores give without Tune;
3. **Tune**: the same trials through :func:`agents.sweep.tune_runner.run_sweep` on an embedded
   local Ray with ``P`` CPUs; its wall time ``W`` from the start of ``ray.init`` to Ray's
   shutdown (the reports, which a serial run writes too, not included), and ``W_fit``, the time
   in ``Tuner.fit`` (the workers' start and imports, every trial, the result round trips).

4. **Tune on one worker**: the same trials through ``run_sweep`` with ``max_concurrent_trials: 1``,
   so that one trial computes at a time, as in the serial run: everything Tune adds to a trial
   (its worker's start and imports, the kernels' load, scheduling, result round trips), without
   the slowdown of two trials sharing a 2-vCPU machine, which no scheduler can remove; then the
   serial run again, and the one-worker overhead taken against the two serial runs' mean;
5. **Tune with sleeping trials**: as many trials of 1 s that only sleep, on the same Tune
   settings: Tune's scheduling alone, without CPU contention.

Printed: the per-trial overhead on one worker ``(W_fit,1 − S̄) / n``, ``S̄`` the two serial runs'
mean (Tune's own cost per trial),
the per-trial overhead on ``P`` workers ``(W_fit · P − S) / n`` as a fraction of the mean serial trial
time ``S / n`` (issue 13's target: ≤ 10 %), the same with Ray's start included, and Tune's wall
over the pool's per trial. The first holds everything Tune adds (scheduling, the workers' start
and imports, result handling) and, on a 2-core machine, the slowdown of two trials computing side
by side beside Ray's own processes; the trials' own times inside Tune and the pool's wall tell
the parts apart.

    .venv/bin/python benchmarks/bench_sweep.py [--trials 64] [--config sweep_design.yml]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path

import yaml

TARGET = 0.10
"""Largest overhead per trial, as a fraction of a trial's serial time (issue 13)."""


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark; print the figures."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--trials", type=int, default=64)
    p.add_argument("--config", default="sweep_design.yml")
    args = p.parse_args(argv)

    from agents.sweep.config import load_sweep
    from agents.sweep.design_trial import run_design_trial
    from agents.sweep.tune_runner import run_sweep

    sweep = load_sweep(args.config)
    if sweep.kind != "design":
        raise SystemExit(f"--config must be a design sweep, got kind {sweep.kind!r}")
    n_designs = max(1, args.trials // len(sweep.raw["controllers"]))
    tmp = Path(tempfile.mkdtemp(prefix="bench-sweep-"))
    raw = dict(sweep.raw, num_samples=n_designs, include_thesis=False, designs=[])
    cfg = tmp / "sweep.yml"
    cfg.write_text(yaml.safe_dump(raw))
    trials = load_sweep(cfg).trials
    n = len(trials)

    run_design_trial(trials[0])  # warm-up: compile or load the kernels
    serial = _serial_times(trials)
    s_sum = sum(serial)

    import multiprocessing as mp

    cpus = os.cpu_count() or 1
    t0 = time.perf_counter()
    with mp.get_context("spawn").Pool(cpus) as pool:  # fresh processes, as Tune's workers are
        pool.map(run_design_trial, trials, chunksize=1)
    pool_wall = time.perf_counter() - t0

    t0 = time.perf_counter()
    run_sweep(cfg, tmp / "out", progress=False)
    wall = time.perf_counter() - t0
    summary = json.loads((tmp / "out" / "summary.json").read_text())
    fit = summary["tune_fit_s"]
    down = wall - summary["ray_start_s"] - fit
    inside = [
        json.loads(p.read_text())["trial_time_s"] for p in sorted((tmp / "out" / "trials").glob("*.json"))
    ]
    per = s_sum / n
    over_fit = (fit * cpus - s_sum) / n
    over_all = (wall * cpus - s_sum) / n
    own = (fit * cpus - sum(inside)) / n
    print(f"machine: {platform.machine()}, {cpus} cores, Python {platform.python_version()}")
    print(f"trials: {n} (designs of {args.config} x {sweep.raw['controllers']})")
    med = statistics.median(serial)
    print(f"serial: {s_sum:.1f} s in all, {per * 1000:.0f} ms per trial (median {med * 1000:.0f} ms)")
    print(f"Tune on {cpus} CPUs: {wall:.1f} s wall: Ray's start {summary['ray_start_s']:.1f} s, Tuner.fit "
          f"{fit:.1f} s, Ray's shutdown {down:.1f} s; speed-up {s_sum / wall:.2f}x")  # fmt: skip
    print(f"trials' own time inside Tune: {statistics.mean(inside) * 1000:.0f} ms per trial "
          f"({statistics.mean(inside) / per:.2f}x serial: two trials computing side by side)")  # fmt: skip
    verdict = "met" if over_fit / per <= TARGET else "missed"
    print(f"overhead per trial in Tuner.fit:            {over_fit * 1000:.0f} ms = {over_fit / per:.1%} of a "
          f"serial trial (target <= {TARGET:.0%}: {verdict})")  # fmt: skip
    print(f"overhead per trial with Ray's start and end: {over_all * 1000:.0f} ms = {over_all / per:.1%}")
    over_pool = (wall - pool_wall) * cpus / n
    print(f"a plain process pool of {cpus} on the same trials: {pool_wall:.1f} s wall (its start included); "
          f"Tune over that: {over_pool * 1000:.0f} ms per trial = {over_pool / per:.1%}")  # fmt: skip
    print(f"Tune's own overhead (its wall x CPUs less the trials' times inside it): {own * 1000:.0f} ms = "
          f"{own / per:.1%}")  # fmt: skip
    raw1 = dict(raw, max_concurrent_trials=1)
    cfg1 = tmp / "sweep1.yml"
    cfg1.write_text(yaml.safe_dump(raw1))
    t0 = time.perf_counter()
    run_sweep(cfg1, tmp / "out1", progress=False)
    wall1 = time.perf_counter() - t0
    fit1 = json.loads((tmp / "out1" / "summary.json").read_text())["tune_fit_s"]
    s_after = sum(_serial_times(trials))  # again, right after: the shared machine's speed drifts
    s_mean = 0.5 * (s_sum + s_after)
    over1 = (fit1 - s_mean) / n
    verdict1 = "met" if over1 / per <= TARGET else "missed"
    print(f"serial again, after the Tune runs: {s_after:.1f} s ({s_after / n * 1000:.0f} ms per trial; "
          f"the first serial run {s_sum:.1f} s)")  # fmt: skip
    print(f"Tune on one worker (max_concurrent_trials 1): Tuner.fit {fit1:.1f} s ({wall1:.1f} s with Ray's "
          f"start and end) for the serial runs' mean {s_mean:.1f} s: {over1 * 1000:.0f} ms per trial = "
          f"{over1 / per:.1%} of a serial trial (Tune's own cost; target <= {TARGET:.0%}: {verdict1}; "
          f"against the serial run before {(fit1 - s_sum) / s_sum:.1%}, "
          f"after {(fit1 - s_after) / s_after:.1%})")  # fmt: skip
    sleep_wall = _sleeping_tune(n, sweep.trials_per_task, tmp / "sleep")
    over_sleep = (sleep_wall * cpus - n * SLEEP_S) / n
    print(f"Tune with trials that sleep {SLEEP_S:g} s (no compute), {sweep.trials_per_task} per task: "
          f"{sleep_wall:.1f} s wall for an ideal {n * SLEEP_S / cpus:.1f} s: {over_sleep * 1000:.0f} ms "
          f"per trial = {over_sleep / SLEEP_S:.1%} of a trial (Tune's scheduling alone)")  # fmt: skip
    shutil.rmtree(tmp, ignore_errors=True)
    return 0


def _serial_times(trials: list[dict]) -> list[float]:
    """Each trial's wall time, run one after the other in this process, s."""
    from agents.sweep.design_trial import run_design_trial

    times = []
    for t in trials:
        t0 = time.perf_counter()
        run_design_trial(t)
        times.append(time.perf_counter() - t0)
    return times


SLEEP_S = 1.0
"""The sleeping trials' length, s: about a design trial's."""


def _sleeping_tune(n: int, per_task: int, storage: Path) -> float:
    """Wall time of ``n`` trials that only sleep, on Tune as ``cvpst sweep`` runs them (no Ray start)."""
    import ray
    from ray import tune

    from agents.sweep.tune_runner import chunks, make_tuner, start_local_ray

    def sleeper(config: dict) -> dict:
        for _ in config["indices"]:
            time.sleep(SLEEP_S)
        return {"trials": len(config["indices"])}

    start_local_ray(ray)
    try:
        t0 = time.perf_counter()
        tasks = chunks(n, per_task, os.cpu_count() or 1)
        make_tuner(tune, tune.with_resources(sleeper, {"cpu": 1}), tasks, storage).fit()
        return time.perf_counter() - t0
    finally:
        ray.shutdown()


if __name__ == "__main__":
    sys.exit(main())
