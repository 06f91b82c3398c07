"""Compilation cost of the Numba core: a cold start (empty cache) and a warm import.

Runs, in fresh interpreters with ``NUMBA_CACHE_DIR`` pointing at an empty temporary directory,
the first scalar step, the first N = 4096 vector step, the first drive-cycle step and the first
simulator run, then the same again with the cache now filled, and a bare ``import cvpst_gym``.
Targets (issue 9): cold ≤ 30 s, warm ``import cvpst_gym`` ≤ 3 s.

    .venv/bin/python benchmarks/bench_compile.py
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile

FIRST_USE = r"""
import json, time
t0 = time.perf_counter()
import gymnasium as gym, numpy as np
import cvpst_gym
t1 = time.perf_counter()
env = gym.make("cvpst_gym/Accel-v0"); env.reset(seed=0); env.step(env.action_space.sample())
t2 = time.perf_counter()
venv = gym.make_vec("cvpst_gym/Accel-v0", num_envs=4096, vectorization_mode="vector_entry_point")
venv.reset(seed=0); venv.step(venv.action_space.sample())
t3 = time.perf_counter()
cyc = gym.make("cvpst_gym/Cycle-v0", cycle="udds"); cyc.reset(seed=0); cyc.step(cyc.action_space.sample())
t4 = time.perf_counter()
from cvpst_gym.powertrain import Powertrain
from cvpst_gym.schedules import schedule_for
from cvpst_gym.simulator import simulate
simulate(Powertrain(), schedule_for("cvpst", "bfea"))
simulate(Powertrain(transmission="step"), schedule_for("manual5", "tla"))
t5 = time.perf_counter()
print(json.dumps({"import": t1 - t0, "scalar env": t2 - t1, "vector env N=4096": t3 - t2,
                  "cycle env": t4 - t3, "simulator": t5 - t4, "total": t5 - t0}))
"""


def _run(code: str, cache: str) -> dict:
    env = dict(os.environ, NUMBA_CACHE_DIR=cache)
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    """Measure and print."""
    with tempfile.TemporaryDirectory() as cache:
        cold = _run(FIRST_USE, cache)
        warm = _run(FIRST_USE, cache)
        imp = _run('import json, time; t = time.perf_counter(); import cvpst_gym; '
                   'print(json.dumps({"import": time.perf_counter() - t}))', cache)  # fmt: skip
    print(f"{'first use of':<22} {'cold s':>8} {'warm s':>8}")
    for k in cold:
        print(f"{k:<22} {cold[k]:8.2f} {warm[k]:8.2f}")
    verdict = "met" if imp["import"] <= 3 else "missed"
    print(f"\nwarm `import cvpst_gym`: {imp['import']:.2f} s (target <= 3 s: {verdict})")
    print(f"cold total: {cold['total']:.1f} s (target <= 30 s: {'met' if cold['total'] <= 30 else 'missed'})")


if __name__ == "__main__":
    main()
