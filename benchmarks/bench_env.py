"""Speed of the CVPST envs against Gymnasium's Pendulum-v1 and CartPole-v1, measured in one run.

Prints (and with ``--markdown PATH`` writes) a table of the issue-9 targets, each measured against
its reference in the same process, with interleaved repeats (the median of ``--repeats`` rounds,
ours and the reference alternating, so that a busy machine slows both alike):

* scalar ``env.step()`` through ``gym.make`` (all wrappers), random actions, against Pendulum-v1;
* the native vector env at N = 1, 64, 1024, 4096 against CartPole-v1's native vector env;
* SB3 PPO frames per second (8 envs, n_steps 256, batch 256, 10 epochs, one torch thread) on
  Accel-v0 through :class:`cvpst_gym.wrappers.SB3VecEnv` against the same PPO on Pendulum-v1;
* the memory of the N = 4096 vector env (tracemalloc peak over reset and 20 steps).

Ratios, not absolute times, are what to compare between machines.

    .venv/bin/python benchmarks/bench_env.py [--quick] [--markdown docs/benchmarks-env.md]
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import time
import tracemalloc
from collections.abc import Callable

import gymnasium as gym
import numba
import numpy as np

import cvpst_gym  # noqa: F401

OUR_ID = "cvpst_gym/Accel-v0"


def _per_step(env, n_steps: int, seed: int = 0) -> float:
    """Mean wall time (s) of ``env.step`` over ``n_steps`` with random actions, resets excluded."""
    env.reset(seed=seed)
    env.action_space.seed(seed)
    actions = [env.action_space.sample() for _ in range(n_steps)]
    total = 0.0
    for a in actions:
        t0 = time.perf_counter()
        _, _, term, trunc, _ = env.step(a)
        total += time.perf_counter() - t0
        if term or trunc:
            env.reset()
    return total / n_steps


def scalar_step_time(env_id: str, n_steps: int) -> float:
    """Seconds per step of the env as ``gym.make`` returns it (wrappers included)."""
    env = gym.make(env_id)
    _per_step(env, min(n_steps, 200))  # warm-up (compiled code loaded, caches hot)
    return _per_step(env, n_steps)


def interleaved(fns: dict[str, Callable[[], float]], repeats: int) -> dict[str, float]:
    """Median of ``repeats`` rounds of each measurement, run in turn within every round."""
    results: dict[str, list[float]] = {k: [] for k in fns}
    for _ in range(repeats):
        for k, fn in fns.items():
            results[k].append(fn())
    return {k: statistics.median(v) for k, v in results.items()}


def vector_throughput(env_id: str, n: int, seconds: float) -> float:
    """Env-steps per second of the native vector env with ``n`` sub-envs (random actions)."""
    venv = gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point")
    venv.reset(seed=0)
    venv.action_space.seed(0)
    actions = [venv.action_space.sample() for _ in range(8)]
    venv.step(actions[0])
    steps, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        venv.step(actions[steps % 8])
        steps += 1
    return steps * n / (time.perf_counter() - t0)


def ppo_fps(env_id: str, total: int) -> float:
    """SB3 PPO frames per second: 8 envs, n_steps 256, batch 256, 10 epochs, one torch thread."""
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_util import make_vec_env

    from cvpst_gym.wrappers import SB3VecEnv

    torch.set_num_threads(1)
    if env_id.startswith("cvpst_gym/"):
        venv = SB3VecEnv(gym.make_vec(env_id, num_envs=8, vectorization_mode="vector_entry_point"))
    else:
        venv = make_vec_env(env_id, n_envs=8, seed=0)
    model = PPO("MlpPolicy", venv, n_steps=256, batch_size=256, n_epochs=10, seed=0, device="cpu")
    t0 = time.perf_counter()
    model.learn(total_timesteps=total)
    return model.num_timesteps / (time.perf_counter() - t0)


def vector_memory(n: int = 4096) -> float:
    """Peak traced memory (MB) of building, resetting and stepping the N-car vector env 20 times."""
    tracemalloc.start()
    venv = gym.make_vec(OUR_ID, num_envs=n, vectorization_mode="vector_entry_point")
    venv.reset(seed=0)
    a = np.zeros((n, 2), dtype=np.float32)
    for _ in range(20):
        venv.step(a)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    return peak / 1e6


def main() -> None:
    """Run every measurement and print the table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="shorter runs (noisier)")
    ap.add_argument("--repeats", type=int, default=3, help="interleaved rounds per measurement")
    ap.add_argument("--markdown", help="also write the table to this Markdown file")
    args = ap.parse_args()
    n_scalar = 500 if args.quick else 3000
    secs = 0.5 if args.quick else 2.0
    reps = 1 if args.quick else args.repeats
    rows = []
    st = interleaved(
        {k: (lambda k=k: scalar_step_time(k, n_scalar)) for k in (OUR_ID, "Pendulum-v1", "CartPole-v1")}, reps
    )
    ratio_scalar = st[OUR_ID] / st["Pendulum-v1"]
    for k, v in st.items():
        note = f"{v / st['Pendulum-v1']:.2f}× Pendulum-v1" if k != "Pendulum-v1" else "reference"
        rows.append((f"scalar step() via gym.make, {k}", f"{v * 1e6:.1f} µs", note))
    for n in (1, 64, 1024, 4096):
        v = interleaved(
            {"ours": lambda n=n: vector_throughput(OUR_ID, n, secs),
             "ref": lambda n=n: vector_throughput("CartPole-v1", n, secs)}, reps,
        )  # fmt: skip
        rows.append((f"vector N={n}: ours / CartPole-v1", f"{v['ours']:,.0f} / {v['ref']:,.0f} steps/s",
                     f"{v['ours'] / v['ref']:.3f}×"))  # fmt: skip
        if n == 4096:
            vec_ratio, vec_ours = v["ours"] / v["ref"], v["ours"]
    total = 4096 if args.quick else 16384
    fps = interleaved({k: (lambda k=k: ppo_fps(k, total)) for k in (OUR_ID, "Pendulum-v1")}, reps)
    ratio_ppo = fps[OUR_ID] / fps["Pendulum-v1"]
    rows.append(("PPO fps (8 envs, 10 epochs, 1 thread): ours / Pendulum-v1",
                 f"{fps[OUR_ID]:,.0f} / {fps['Pendulum-v1']:,.0f}", f"{ratio_ppo:.2f}×"))  # fmt: skip
    mem = vector_memory()
    rows.append(("memory, vector env N=4096", f"{mem:.1f} MB", ""))
    targets = [
        ("scalar step() ≤ 1.2× Pendulum-v1's", f"{ratio_scalar:.2f}×", ratio_scalar <= 1.2),
        ("N=4096 ≥ 0.12× CartPole-v1's native vector env", f"{vec_ratio:.3f}× ({vec_ours / 1e6:.2f} M/s)",
         vec_ratio >= 0.12),
        ("PPO fps ≥ 0.85× Pendulum-v1's", f"{ratio_ppo:.2f}×", ratio_ppo >= 0.85),
        ("N=4096 under 50 MB", f"{mem:.1f} MB", mem < 50.0),
    ]  # fmt: skip
    lines = [
        f"Machine: {platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}, "
        f"NumPy {np.__version__}, Numba {numba.__version__}, Gymnasium {gym.__version__}, "
        f"Numba threads {numba.get_num_threads()}; "
        f"`benchmarks/bench_env.py{' --quick' if args.quick else ''}`, "
        f"median of {reps} interleaved round(s).",
        "",
        "| measurement | value | ratio |",
        "|---|---|---|",
        *(f"| {a} | {b} | {c} |" for a, b, c in rows),
        "",
        "| target | measured | met |",
        "|---|---|---|",
        *(f"| {t} | {m} | {'yes' if ok else '**no**'} |" for t, m, ok in targets),
    ]
    text = "\n".join(lines)
    print(text)
    if args.markdown:
        with open(args.markdown, "w", encoding="utf-8") as fh:
            fh.write(text + "\n")


if __name__ == "__main__":
    main()
