"""Benchmark: wall time of one full 0–120 km/h simulation at the default accuracy (dt = 0.1 s).

    .venv/bin/python benchmarks/bench_simulator.py

Prints the median and best of repeated runs for each thesis schedule, with the number of recorded
points and events, and the target (≤ 2 ms, issue 9) beside it. No assertion: a benchmark reports.
"""

from __future__ import annotations

import statistics
import time

from cvpst_gym import schedules
from cvpst_gym.powertrain import Powertrain
from cvpst_gym.reproduce import thesis_car
from cvpst_gym.simulator import simulate

TARGET_MS = 2.0
"""Issue 9: a 0–120 km/h run in at most 2 ms after warm-up (it was < 50 ms before the compiled core)."""


def bench(pt: Powertrain, schedule_factory, repeats: int = 15) -> tuple[float, float, int]:
    """Median and best wall time (ms) of ``simulate`` to 120 km/h, and the trajectory length."""
    times = []
    n = 0
    for _ in range(repeats):
        t0 = time.perf_counter()
        traj = simulate(pt, schedule_factory(), target_speed=120 / 3.6)
        times.append((time.perf_counter() - t0) * 1e3)
        n = traj.time.size
    return statistics.median(times), min(times), n


def main() -> None:
    """Run and print the table."""
    import dataclasses

    car = thesis_car()
    rows = [
        ("five-speed TLA", "step", schedules.StepTorqueLimited),
        ("CVPST TLA", "cvpst", schedules.CVPSTTorqueLimited),
        ("CVPST BFEA", "cvpst", schedules.CVPSTBestFuel),
    ]
    head = f"{'run':<16} {'launch':<7} {'median ms':>10} {'best ms':>8} {'points':>7}"
    print(f"{head}  target < {TARGET_MS:g} ms")
    for label, transmission, factory in rows:
        for launch in ("rigid", "clutch"):
            pt = dataclasses.replace(car, transmission=transmission, launch=launch)
            med, best, n = bench(pt, factory)
            verdict = "met" if med < TARGET_MS else f"missed by {med - TARGET_MS:.1f} ms"
            print(f"{label:<16} {launch:<7} {med:10.1f} {best:8.1f} {n:7d}  {verdict}")


if __name__ == "__main__":
    main()
