"""Speed of the CVPST envs against Gymnasium's Pendulum-v1 and CartPole-v1, measured in one run.

Prints (and with ``--markdown PATH`` writes) a table: scalar ``step()`` time, native vector
env-steps/s at N = 1, 64, 1024, 4096 against CartPole's native vector env, SB3 PPO frames per
second (8 envs through :class:`cvpst_gym.wrappers.SB3VecEnv`) against PPO on Pendulum-v1 (8
``DummyVecEnv`` copies), and the memory of the N = 4096 vector env (tracemalloc peak over reset
and 20 steps). Ratios, not absolute times, are what to compare between machines.

    .venv/bin/python benchmarks/bench_env.py [--quick] [--markdown docs/benchmarks.md]
"""

from __future__ import annotations

import argparse
import platform
import time
import tracemalloc

import gymnasium as gym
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


def scalar_step_times(n_steps: int) -> dict[str, float]:
    """Seconds per step of the unwrapped scalar envs."""
    return {
        env_id: _per_step(gym.make(env_id).unwrapped, n_steps)
        for env_id in (OUR_ID, "Pendulum-v1", "CartPole-v1")
    }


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


def ppo_fps(total: int) -> dict[str, float]:
    """SB3 PPO frames per second (8 envs, n_steps 256) on our env via the adapter and on Pendulum."""
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_util import make_vec_env

    from cvpst_gym.wrappers import SB3VecEnv

    out = {}
    for name, make in (
        (
            OUR_ID,
            lambda: SB3VecEnv(gym.make_vec(OUR_ID, num_envs=8, vectorization_mode="vector_entry_point")),
        ),
        ("Pendulum-v1", lambda: make_vec_env("Pendulum-v1", n_envs=8, seed=0)),
    ):
        model = PPO("MlpPolicy", make(), n_steps=256, batch_size=256, n_epochs=4, seed=0, device="cpu")
        t0 = time.perf_counter()
        model.learn(total_timesteps=total)
        out[name] = model.num_timesteps / (time.perf_counter() - t0)
    return out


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
    ap.add_argument("--markdown", help="also write the table to this Markdown file")
    args = ap.parse_args()
    n_scalar = 500 if args.quick else 3000
    secs = 1.0 if args.quick else 3.0
    rows = []
    st = scalar_step_times(n_scalar)
    ours = st[OUR_ID]
    for k, v in st.items():
        rows.append(
            (f"scalar step() {k}", f"{v * 1e6:.1f} µs", f"ours {ours / v:.1f}× slower" if k != OUR_ID else "")
        )
    target_scalar = ours <= st["Pendulum-v1"]
    for n in (1, 64, 1024, 4096):
        a = vector_throughput(OUR_ID, n, secs)
        b = vector_throughput("CartPole-v1", n, secs)
        rows.append((f"vector N={n}: ours / CartPole", f"{a:,.0f} / {b:,.0f} steps/s", f"{a / b:.3f}"))
        if n == 4096:
            target_vec = a >= b
    fps = ppo_fps(2048 if args.quick else 8192)
    ratio = fps[OUR_ID] / fps["Pendulum-v1"]
    rows.append(
        (
            "PPO fps (8 envs): ours / Pendulum",
            f"{fps[OUR_ID]:,.0f} / {fps['Pendulum-v1']:,.0f}",
            f"{ratio:.2f}",
        )
    )
    mem = vector_memory()
    rows.append(("memory, vector env N=4096", f"{mem:.1f} MB", ""))
    targets = [
        ("scalar step no slower than Pendulum-v1", target_scalar),
        ("N=4096 at least CartPole's native vector throughput", target_vec),
        ("PPO fps >= 0.9 × Pendulum's", ratio >= 0.9),
        ("N=4096 under 50 MB", mem < 50.0),
    ]
    lines = [
        f"Machine: {platform.processor() or platform.machine()}, Python {platform.python_version()}, "
        f"NumPy {np.__version__}, Gymnasium {gym.__version__}; `benchmarks/bench_env.py"
        f"{' --quick' if args.quick else ''}`.",
        "",
        "| measurement | value | ratio |",
        "|---|---|---|",
        *(f"| {a} | {b} | {c} |" for a, b, c in rows),
        "",
        "| target | met |",
        "|---|---|",
        *(f"| {t} | {'yes' if ok else '**no**'} |" for t, ok in targets),
    ]
    text = "\n".join(lines)
    print(text)
    if args.markdown:
        with open(args.markdown, "w", encoding="utf-8") as fh:
            fh.write("# Environment benchmarks\n\n" + text + "\n")


if __name__ == "__main__":
    main()
