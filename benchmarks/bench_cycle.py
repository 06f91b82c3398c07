"""A whole UDDS with the baseline controller against FASTSim's own UDDS run, timed in one process.

Ours is the UDDS job of ``cvpst evaluate --env cvpst_gym/Cycle-v0 --agents cycle-tracker --cycles
udds``: :func:`agents.evaluate.run_agent`, the function ``evaluate`` calls per table row (make the
vector env, build the agent, 13,690 steps of 0.1 s with ``predict`` and ``step``, the per-step
record, the episode's metrics), without the output files and plots. One warm-up run first, so
Numba's compilation (or cache load) is not timed; then the median of the repeats.

FASTSim 3.x (PyPI ``fastsim``, NREL's simulator, the one powertrain engineers would reach for) runs
``Cycle.from_resource("udds.csv")`` (1,370 steps of 1 s) with a conventional car built from its
``2012_Ford_Fusion.yaml`` resource carrying this car's data (``--fastsim-vehicle ours``:
``fastsim_car.vehicle``, the builder ``crosscheck_fastsim.py`` uses too, at the vehicle's mass and
accessory power and UDDS's equivalent rolling coefficient) or the resource as shipped
(``--fastsim-vehicle fusion``). Timed: building the
``SimDrive`` and ``run()``, per run; the repeats interleave with ours. The target (issue 9) is ours
≤ 2 × FASTSim's.

``cvpst evaluate`` runs the tracker as one compiled loop (its control law and the env's step,
:meth:`agents.cycle_baselines.CycleTracker.closed_loop`). The same episode through ``predict`` and
``env.step`` in Python (``run_episodes(..., compiled=False)``) is timed beside it, and the two must
give the same fuel to the last bit.

    pip install -e '.[bench]'   # fastsim, only for this benchmark
    .venv/bin/python benchmarks/bench_cycle.py [--repeats 7] [--fastsim-vehicle ours|fusion]
"""

from __future__ import annotations

import argparse
import platform
import statistics
import sys
import time
from typing import Any

import fastsim_car
import numpy as np

from agents import evaluate as ev
from agents import runner
from agents.cycle_baselines import CycleTracker
from agents.load import make_agent

ENV_ID = "cvpst_gym/Cycle-v0"
TARGET = 2.0
"""Largest ratio ours / FASTSim that meets issue 9's target."""


LOOP_S: list[float] = []
"""Seconds of each compiled closed loop (:meth:`CycleTracker.closed_loop`) inside :func:`ours_once`."""
_closed_loop = CycleTracker.closed_loop


def _timed_closed_loop(self: CycleTracker, *args: Any) -> np.ndarray:
    t0 = time.perf_counter()
    out = _closed_loop(self, *args)
    LOOP_S.append(time.perf_counter() - t0)
    return out


CycleTracker.closed_loop = _timed_closed_loop  # type: ignore[method-assign]


def ours_once() -> tuple[float, dict[str, float]]:
    """Seconds of one UDDS job as ``cvpst evaluate`` runs it, and its metrics."""
    t0 = time.perf_counter()
    recs, summaries = ev.run_agent(ENV_ID, "cycle-tracker", None, 1, 0, {"cycle": "udds"})
    elapsed = time.perf_counter() - t0
    assert recs[0].n_steps == 13_691, recs[0].n_steps  # the reset and 13,690 steps: the whole cycle
    return elapsed, summaries[0]


def predict_once() -> tuple[float, float]:
    """Seconds of the same UDDS through ``predict`` and ``env.step`` (Python per step), and its fuel (g)."""
    t0 = time.perf_counter()
    recs = runner.run_episodes(
        ENV_ID, lambda p: make_agent("cycle-tracker", None, p, None), 1, 0, {"cycle": "udds"}, compiled=False
    )
    elapsed = time.perf_counter() - t0
    return elapsed, recs[0].summary()["fuel_g"]


def fastsim_vehicle(fsim: Any, which: str) -> Any:
    """FASTSim's conventional car: the 2012 Fusion resource, with this car's data if ``which == "ours"``."""
    if which == "fusion":
        return fsim.Vehicle.from_resource(fastsim_car.BASE_RESOURCE)
    from cvpst_gym.envs.params import default_powertrain

    pt = default_powertrain()
    c = fastsim_car.cycle(fsim, "udds").to_dict()
    rr = fastsim_car.equivalent_rolling_coefficient(
        pt.vehicle, c["time_seconds"], c["speed_meters_per_second"]
    )
    return fastsim_car.vehicle(fsim, pt, pt.vehicle.total_mass, pt.engine.accessory_power, rr)


def fastsim_once(fsim: Any, veh: Any, cyc: Any) -> tuple[float, Any]:
    """Seconds of one FASTSim UDDS run (SimDrive built and run), and the finished SimDrive."""
    t0 = time.perf_counter()
    sd = fsim.SimDrive(veh, cyc)
    sd.run()
    return time.perf_counter() - t0, sd


def main() -> int:
    """Time both runs and print the table; exit 1 (with the install hint) if fastsim is missing."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=7, help="timed runs of ours (median reported)")
    ap.add_argument("--fastsim-runs", type=int, default=10, help="FASTSim runs after each of ours")
    ap.add_argument("--fastsim-vehicle", choices=("ours", "fusion"), default="ours")
    args = ap.parse_args()
    try:
        import fastsim as fsim
    except ImportError:
        fsim = None
    ours_once()  # warm-up: Numba compiles (or loads its cache), first imports
    predict_once()
    veh = cyc = None
    if fsim is not None:
        veh = fastsim_vehicle(fsim, args.fastsim_vehicle)
        cyc = fsim.Cycle.from_resource("udds.csv")
        fastsim_once(fsim, veh, cyc)
    LOOP_S.clear()
    ours, theirs, slow, sd = [], [], [], None
    metrics: dict[str, float] = {}
    slow_fuel = float("nan")
    for _ in range(args.repeats):
        t, metrics = ours_once()
        ours.append(t)
        t, slow_fuel = predict_once()
        slow.append(t)
        for _ in range(args.fastsim_runs if fsim is not None else 0):
            t, sd = fastsim_once(fsim, veh, cyc)
            theirs.append(t)
    t_ours = statistics.median(ours)
    print(
        f"Machine: {platform.processor() or platform.machine()}, Python {platform.python_version()}, "
        f"NumPy {np.__version__}" + (f", fastsim {fsim.__version__}" if fsim is not None else "")
    )
    print(
        f"ours UDDS, cycle-tracker, 13,690 steps of 0.1 s: median {t_ours * 1e3:9.1f} ms of {len(ours)} "
        f"(min {min(ours) * 1e3:.1f}, max {max(ours) * 1e3:.1f}), {t_ours / 13_690 * 1e6:.1f} µs/step; "
        f"{metrics['fuel_l_per_100km']:.2f} L/100 km, tracking RMS {metrics['tracking_rms_kmh']:.3f} km/h, "
        f"{metrics['shift_count']:.0f} shifts"
    )
    loop = LOOP_S  # one per run of ours (predict_once does not call closed_loop)
    print(
        f"  of which the compiled closed loop: median {statistics.median(loop) * 1e3:9.1f} ms "
        f"(min {min(loop) * 1e3:.1f}), the rest building the env and the tracker and the summary"
    )
    t_slow = statistics.median(slow)
    same = "the same fuel" if slow_fuel == metrics["fuel_g"] else f"NOT the same fuel ({slow_fuel!r} g)"
    print(
        f"the same episode through predict + env.step: median {t_slow * 1e3:9.1f} ms of {len(slow)} "
        f"({t_slow / t_ours:.1f}× the compiled loop), {same}"
    )
    if fsim is None:
        print(f"FASTSim not installed: {fastsim_car.INSTALL_HINT}", file=sys.stderr)
        return 1
    t_fs = statistics.median(theirs)
    print(
        f"FASTSim UDDS, {args.fastsim_vehicle} vehicle, 1,370 steps of 1 s: median {t_fs * 1e3:9.1f} ms of "
        f"{len(theirs)} (min {min(theirs) * 1e3:.1f}, max {max(theirs) * 1e3:.1f}); "
        f"{fastsim_car.fuel_l_per_100km(sd):.2f} L/100 km (timing only, not a fidelity check)"
    )
    ratio = t_ours / t_fs
    verdict = "met" if ratio <= TARGET else "missed"
    print(f"ratio ours / FASTSim: {ratio:.3f}×  (target ≤ {TARGET:g}×: {verdict})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
