"""A trained model's deterministic action: SB3's ``predict`` against :class:`agents.act.DeterministicActor`.

Prints, for each shipped model, the median time of one call on one observation through
``policy.predict(obs, deterministic=True)`` and through ``DeterministicActor`` (interleaved
repeats, one torch thread), and a whole UDDS of ``ppo_cycle.zip`` as ``cvpst evaluate`` runs it
(:func:`agents.runner.run_episodes`), with the model agent acting through each. Both give the same
actions to the last bit (``tests/test_act.py``); here the fuel of the two episodes is compared too.

    .venv/bin/python benchmarks/bench_predict.py [--repeats 5]
"""

from __future__ import annotations

import argparse
import platform
import statistics
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch

from agents import runner
from agents.act import DeterministicActor
from agents.algos import algo_class
from agents.load import ModelAgent
from agents.model_meta import read_model_meta

MODELS = Path(__file__).resolve().parents[1] / "agents" / "models"


class PredictAgent(ModelAgent):
    """The model agent acting through SB3's ``model.predict`` (the path before agents.act)."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        """As :class:`ModelAgent`, its actor replaced by ``model.predict(x, deterministic=True)``."""
        super().__init__(*args, **kwargs)
        self._actor = lambda x: self.model.predict(x, deterministic=True)[0]


def per_call(policy: Any, repeats: int, calls: int = 2000) -> tuple[float, float]:
    """Median µs per call of ``predict`` and of the actor, on one observation."""
    actor = DeterministicActor(policy)
    obs = np.random.default_rng(0).uniform(-1, 1, (1, *policy.observation_space.shape)).astype(np.float32)
    a: list[float] = []
    b: list[float] = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(calls):
            policy.predict(obs, deterministic=True)
        a.append((time.perf_counter() - t0) / calls * 1e6)
        t0 = time.perf_counter()
        for _ in range(calls):
            actor(obs)
        b.append((time.perf_counter() - t0) / calls * 1e6)
    return statistics.median(a), statistics.median(b)


def udds(cls: type[ModelAgent], path: Path) -> tuple[float, float]:
    """Seconds and fuel of one whole UDDS with the model agent of class ``cls``."""
    t0 = time.perf_counter()
    rec = runner.run_episodes(
        "cvpst_gym/Cycle-v0", lambda p: cls(path, p), 1, 0, env_kwargs={"cycle": "udds"}
    )[0]
    return time.perf_counter() - t0, float(rec.summary()["fuel_g"])


def main() -> None:
    """Measure and print."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    torch.set_num_threads(1)
    py, tv = platform.python_version(), torch.__version__
    print(f"Machine: {platform.machine()}, Python {py}, torch {tv}, 1 thread")
    print(f"{'model':<28} {'predict µs':>11} {'actor µs':>9} {'ratio':>6}")
    for path in sorted(MODELS.glob("*.zip")):
        meta = read_model_meta(path, None)
        model = algo_class(meta.algo).load(str(path), device="cpu")
        p, q = per_call(getattr(model, "policy", model), args.repeats)
        print(f"{path.name:<28} {p:11.1f} {q:9.1f} {p / q:5.1f}×")
    cycle = MODELS / "ppo_cycle.zip"
    udds(ModelAgent, cycle)  # warm-up: the env's kernels, the model's load
    slow, fast = [], []
    for _ in range(args.repeats):
        s, fuel_s = udds(PredictAgent, cycle)
        f, fuel_f = udds(ModelAgent, cycle)
        slow.append(s)
        fast.append(f)
    same = "the same fuel to the last bit"
    if fuel_s != fuel_f:
        same = f"DIFFERENT fuel: {fuel_s} against {fuel_f}"
    print(
        f"\nwhole UDDS (13,690 steps), ppo_cycle.zip through cvpst evaluate's runner: predict "
        f"{statistics.median(slow):.2f} s, actor {statistics.median(fast):.2f} s (median of {args.repeats}; "
        f"{statistics.median(slow) / statistics.median(fast):.1f}×); {same}"
    )


if __name__ == "__main__":
    main()
