"""Where a step of the N = 4096 vector env spends its time, by compiled function (Linux ``perf``).

Compiles the kernels into an empty temporary cache (a cold compile: 1–2 min), so that every
compiled function's code address is known in this process, steps 4096 cars of Accel-v0 with
random actions on one Numba thread (timed once without, then once with the sampling), samples
the process with ``perf record`` (user space) while it steps, and attributes each sample to the
compiled function whose code holds its address. A function inlined into its caller (by Numba,
``njit_inline``: the physics leaves, the per-car step; or by LLVM) counts in that caller.

    .venv/bin/python benchmarks/profile_vector_step.py [--steps 600]

Needs ``perf`` on the PATH and permission to sample the own process (``perf_event_paranoid`` ≤ 2).
"""

from __future__ import annotations

import argparse
import bisect
import collections
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

N_CARS = 4096


def _addresses() -> list[tuple[int, str]]:
    """``(code address, function name)`` of every function compiled in this process for cvpst_gym."""
    from numba.core.registry import CPUDispatcher

    found = set()
    for name, module in list(sys.modules.items()):
        if not name.startswith("cvpst_gym"):
            continue
        for obj in vars(module).values():
            if not isinstance(obj, CPUDispatcher):
                continue
            for cres in obj.overloads.values():
                lib = cres.library
                module_ir = getattr(lib, "_final_module", None)
                if module_ir is None:  # loaded from a cache: no code addresses
                    continue
                for fn in module_ir.functions:
                    if fn.is_declaration:
                        continue
                    address = lib._codegen._engine.get_function_address(fn.name)
                    if address:
                        found.add((address, fn.name))
    return sorted(found)


def _short(symbol: str) -> str:
    """``_ZN9cvpst_gym10powertrain10evaluate_k…`` → ``powertrain.evaluate_k`` (Itanium-mangled names)."""
    if not symbol.startswith("_ZN"):
        return symbol
    words, i = [], 3
    while i < len(symbol) and symbol[i].isdigit():
        j = i
        while j < len(symbol) and symbol[j].isdigit():
            j += 1
        n = int(symbol[i:j])
        words.append(symbol[j : j + n])
        i = j + n
        if words[-1].endswith("_k"):
            break
    if words and words[0] == "cvpst_gym":
        words = words[1:]
    return ".".join(words) or symbol[:40]


def main() -> None:
    """Step, sample, attribute and print."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=600, help="vector steps sampled (default 600)")
    args = ap.parse_args()
    if shutil.which("perf") is None:
        sys.exit("profile_vector_step: needs Linux perf on the PATH")
    _remove_stale_caches()
    cache = tempfile.mkdtemp(prefix=f"cvpst-profile-{os.getpid()}-")
    try:
        _profile(cache, args.steps)
    finally:
        shutil.rmtree(cache, ignore_errors=True)


def _remove_stale_caches() -> None:
    """Remove the empty-cache directories of earlier runs that were killed (their pid is gone).

    A run removes its own cache when it ends; a SIGKILL skips that, so the next run cleans up.
    """
    for old in Path(tempfile.gettempdir()).glob("cvpst-profile-*-*"):
        pid = old.name.split("-")[2]
        if not (pid.isascii() and pid.isdigit() and len(pid) <= 10):
            continue  # not a directory of this script's
        try:
            os.kill(int(pid), 0)
        except ProcessLookupError:
            shutil.rmtree(old, ignore_errors=True)
        except (PermissionError, OverflowError):
            pass  # another user's live process, or no pid at all


def _timed(env, actions, steps: int) -> float:  # noqa: ANN001
    t0 = time.perf_counter()
    for i in range(steps):
        env.step(actions[i % 50])
    return (time.perf_counter() - t0) / steps / N_CARS * 1e6


def _profile(cache: str, steps: int) -> None:
    os.environ["NUMBA_CACHE_DIR"] = cache
    import gymnasium as gym
    import numba
    import numpy as np

    import cvpst_gym  # noqa: F401

    numba.set_num_threads(1)
    env = gym.make_vec("cvpst_gym/Accel-v0", num_envs=N_CARS, vectorization_mode="vector_entry_point")
    env.reset(seed=0)
    actions = np.random.default_rng(0).uniform(-1, 1, size=(50, N_CARS, 2)).astype(np.float32)
    for i in range(100):  # compiles, and moves the cars off their start
        env.step(actions[i % 50])
    addresses = _addresses()
    starts = [a for a, _ in addresses]
    unsampled = _timed(env, actions, steps)
    data = os.path.join(cache, "perf.data")
    # User-space samples only: a kernel address would otherwise fall after the last compiled function.
    rec = subprocess.Popen(["perf", "record", "-q", "-e", "cpu-clock:u", "-F", "4000", "-o", data,
                            "-p", str(os.getpid())])  # fmt: skip
    time.sleep(1.0)
    if rec.poll() is not None:
        sys.exit(f"profile_vector_step: perf record exited with code {rec.returncode} (perf_event_paranoid?)")
    sampled = _timed(env, actions, steps)
    rec.send_signal(signal.SIGINT)
    rec.wait()
    script = ["perf", "script", "-i", data, "-F", "ip,dso"]
    lines = subprocess.run(script, capture_output=True, text=True, check=True).stdout.splitlines()
    counts: collections.Counter[str] = collections.Counter()
    total = 0
    for line in lines:
        fields = line.split(maxsplit=1)
        if not fields:
            continue
        ip, dso = int(fields[0], 16), (fields[1] if len(fields) > 1 else "").strip("()")
        total += 1
        k = bisect.bisect_right(starts, ip) - 1
        if dso in ("[unknown]", "//anon", "[anon]") or dso.startswith("/tmp/perf-"):  # JIT code
            counts[_short(addresses[k][1]) if k >= 0 else "(unknown)"] += 1
        else:  # a shared library, python, the kernel, the vdso
            counts[f"(outside compiled code: {os.path.basename(dso) or dso})"] += 1
    print(f"{steps} steps of {N_CARS} cars, one Numba thread: {unsampled:.2f} µs a car-step "
          f"({sampled:.2f} µs while sampled)")  # fmt: skip
    print(f"{total} samples; share of samples by compiled function (callees inlined by Numba or LLVM "
          "count in their caller):")  # fmt: skip
    for name, c in counts.most_common(20):
        print(f"{100 * c / total:6.1f} %  {name}")


if __name__ == "__main__":
    main()
