"""The vector env on Numba's thread pool: spinning against sleeping threads, alone and beside a busy process.

For N = 16, 64 and 4096 cars (random actions, Accel-v0), the time per car-step of

* one loop (``kernel.step_k``, what batches under ``state.PARALLEL_MIN_CARS`` use),
* the thread pool with OpenMP's threads spinning when idle (``OMP_WAIT_POLICY=ACTIVE``: Numba's
  default before ``physics.jit.start_thread_pool``),
* the thread pool with sleeping threads (``PASSIVE``: what ``cvpst_gym`` sets while the pool starts),

each measured three times: on an otherwise idle machine; beside a neighbour process that keeps one
core busy with a pure-Python loop; and beside a neighbour that steps a 64-car vector env with the
same kernel and the same wait policy (two training runs, pytest-xdist workers or Ray trials side by
side). Every configuration runs in a fresh interpreter (libgomp reads its wait policy once, when
it is loaded); the best of three rounds is printed.

    .venv/bin/python benchmarks/bench_threads.py
"""

from __future__ import annotations

import json
import os
import platform
import subprocess
import sys
import time

SIZES = (16, 64, 4096)

CHILD = r"""
import json, sys, time
import numpy as np, gymnasium as gym, numba
import cvpst_gym
from cvpst_gym.envs import state
state.PARALLEL_MIN_CARS = 1 if sys.argv[1] == "pool" else 10**9
out = {}
for n in json.loads(sys.argv[2]):
    venv = gym.make_vec("cvpst_gym/Accel-v0", num_envs=n, vectorization_mode="vector_entry_point")
    venv.reset(seed=0)
    steps = max(20, 40000 // n)
    actions = np.random.default_rng(0).uniform(-1, 1, size=(steps, n, 2)).astype(np.float32)
    for k in range(10):
        venv.step(actions[k])
    best = float("inf")
    for _ in range(3):
        t = time.perf_counter()
        for k in range(steps):
            venv.step(actions[k])
        best = min(best, (time.perf_counter() - t) / (steps * n))
    out[n] = best * 1e6
print(json.dumps({"threads": numba.get_num_threads(), "us": out}))
"""

NEIGHBOUR = r"""
import sys
import numpy as np, gymnasium as gym
import cvpst_gym
from cvpst_gym.envs import state
state.PARALLEL_MIN_CARS = 1 if sys.argv[1] == "pool" else 10**9
venv = gym.make_vec("cvpst_gym/Accel-v0", num_envs=64, vectorization_mode="vector_entry_point")
venv.reset(seed=1)
actions = np.random.default_rng(1).uniform(-1, 1, size=(64, 2)).astype(np.float32)
while True:
    venv.step(actions)
"""

NEIGHBOURS = ("none", "Python loop", "same kernel")

CONFIGS = (
    ("one loop", "loop", {}),
    ("pool, threads spinning (ACTIVE)", "pool", {"OMP_WAIT_POLICY": "ACTIVE"}),
    ("pool, threads sleeping (PASSIVE, the default)", "pool", {}),
)


def _env(extra_env: dict[str, str]) -> dict[str, str]:
    return {k: v for k, v in os.environ.items() if k != "OMP_WAIT_POLICY"} | extra_env


def measure(path: str, extra_env: dict[str, str]) -> dict:
    """µs per car-step at each size, in a fresh interpreter."""
    res = subprocess.run(
        [sys.executable, "-c", CHILD, path, json.dumps(SIZES)], env=_env(extra_env), capture_output=True,
        text=True, check=True,
    )  # fmt: skip
    return json.loads(res.stdout.strip().splitlines()[-1])


def start_neighbour(kind: str, path: str, extra_env: dict[str, str]) -> subprocess.Popen | None:
    """The busy process beside the measurement (None for an idle machine)."""
    if kind == "none":
        return None
    code = "while True: pass" if kind == "Python loop" else NEIGHBOUR
    proc = subprocess.Popen([sys.executable, "-c", code, path], env=_env(extra_env))
    time.sleep(0.5 if kind == "Python loop" else 4.0)  # the env's imports and cache load
    return proc


def main() -> None:
    """Measure and print the table."""
    rows: dict[tuple[str, str], dict] = {}
    for kind in NEIGHBOURS:
        for label, path, extra in CONFIGS:
            neighbour = start_neighbour(kind, path, extra)
            try:
                rows[label, kind] = measure(path, extra)
            finally:
                if neighbour is not None:
                    neighbour.kill()
                    neighbour.wait()
    threads = next(iter(rows.values()))["threads"]
    print(
        f"Machine: {platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}, "
        f"Numba threads {threads}; µs per car-step (best of 3), Accel-v0, random actions\n"
    )
    head = " | ".join(f"{kind}, N={n}" for kind in NEIGHBOURS for n in SIZES)
    print(f"| kernel \\ neighbour | {head} |")
    print("|---|" + "---|" * (len(NEIGHBOURS) * len(SIZES)))
    for label, _, _ in CONFIGS:
        cells = " | ".join(f"{rows[label, kind]['us'][str(n)]:.2f}" for kind in NEIGHBOURS for n in SIZES)
        print(f"| {label} | {cells} |")


if __name__ == "__main__":
    main()
