"""Compile the Numba kernels the test suite uses into the cache, once, before its workers start.

``tests/conftest.py`` runs this file in two processes at once (:data:`GROUPS`) when
pytest-xdist's controller starts a parallel run (``python3 dev.py test``), before its workers.
On an empty cache (a fresh clone, or any edit of ``cvpst_gym``'s sources, which renames the
cache: :func:`cvpst_gym.physics.jit.source_tag`) every worker, every CLI subprocess and every
Ray trial that starts before the kernels it needs are written would otherwise compile them
itself, the same kernels several times over on the same two cores. Here they compile once;
everything after loads them from the cache.

Each first use below is cheap once compiled. A kernel this file misses compiles where a test
first needs it, as without the warm-up: the suite's results do not depend on it.

    .venv/bin/python tests/warm_kernels.py [NAME ...]   # prints the seconds of each first use
"""

from __future__ import annotations

import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path


def _envs() -> None:
    import gymnasium as gym

    import cvpst_gym  # noqa: F401

    for env_id, kwargs in (
        ("cvpst_gym/Accel-v0", {}),
        ("cvpst_gym/EcoAccel-v0", {}),
        ("cvpst_gym/Cycle-v0", {"cycle": "udds"}),
    ):
        env = gym.make(env_id, **kwargs)
        env.reset(seed=0)
        env.step(env.action_space.sample())
        env.close()


def _vector_env() -> None:
    import gymnasium as gym

    venv = gym.make_vec("cvpst_gym/Accel-v0", num_envs=4096, vectorization_mode="vector_entry_point")
    venv.reset(seed=0)
    venv.step(venv.action_space.sample())
    venv.close()


def _simulator() -> None:
    from cvpst_gym.powertrain import Powertrain
    from cvpst_gym.schedules import schedule_for
    from cvpst_gym.simulator import simulate

    simulate(Powertrain(), schedule_for("cvpst", "bfea"))
    simulate(Powertrain(transmission="step"), schedule_for("manual5", "tla"))


def _evaluate() -> None:
    import numpy as np

    from cvpst_gym import powertrain as ptm

    pt = ptm.Powertrain()
    ptm.evaluate(pt, np.array([10.0, 20.0]), np.array([1.0, 1.5]), np.array([0, 1]), np.zeros(2), np.ones(2))
    ptm.evaluate(pt, 10.0, 1.0, 0, 0.0, 1.0)


def _tracker(compiled: bool) -> None:
    from agents.load import make_agent
    from agents.runner import run_episodes

    window = {"cycle": "udds", "window_s": 2.0}
    agent = lambda p: make_agent("cycle-tracker", None, p, None)  # noqa: E731
    run_episodes("cvpst_gym/Cycle-v0", agent, 1, 0, window, compiled)


def _tracker_loop() -> None:
    _tracker(compiled=True)  # its closed loop: the control law and the env's step inlined in one kernel


def _tracker_predict() -> None:
    _tracker(compiled=False)  # its predict beside env.step


def _setpoint() -> None:
    import gymnasium as gym
    import numpy as np

    from agents.setpoint import EngineSpeedAction

    venv = gym.make_vec("cvpst_gym/Accel-v0", num_envs=2, vectorization_mode="vector_entry_point")
    obs, _ = venv.reset(seed=0)
    action_map = EngineSpeedAction(venv.unwrapped.params, lookahead=True)
    action_map.compose(obs, np.zeros((2, 2), dtype=np.float32))
    venv.close()


def _cycle_dp() -> None:
    from agents.optimize import cycle_dp

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "short.csv"
        path.write_text("time_s,speed_mps\n0.0,9.0\n0.2,9.25\n0.3,9.28\n0.5,9.1\n")
        cycle_dp.optimize_cycle(str(path), n_ratio=21)
    cycle_dp.optimize_cycle("udds", env_kwargs={"window_s": 3.0}, n_ratio=21)  # a registered cycle's window


FIRST_USES: tuple[tuple[str, Callable[[], None]], ...] = (
    ("scalar envs", _envs),
    ("vector env N=4096", _vector_env),
    ("simulator", _simulator),
    ("powertrain.evaluate", _evaluate),
    ("cycle tracker's closed loop", _tracker_loop),
    ("cycle tracker's predict", _tracker_predict),
    ("engine-speed action", _setpoint),
    ("cycle DP", _cycle_dp),
)


_FIRST = ("simulator", "cycle tracker's closed loop", "cycle tracker's predict")
GROUPS: tuple[tuple[str, ...], ...] = (_FIRST, tuple(name for name, _ in FIRST_USES if name not in _FIRST))
"""The first uses split into two processes of about equal compile time on an empty cache, one per
core of the 2-core machine. On 2026-12-21 the simulator took 27 s, the closed loop 84 s (it
compiles the env's step inlined in itself) and the tracker's predict 43 s, against 136 s for the
rest. The predict path's env step loads from the cache that the other process has written by
then."""


def main(names: list[str] | None = None) -> int:
    """Run the first uses ``names`` (default all), print each one's seconds; exit 1 if one raised.

    The others still run after a first use that raises.
    """
    unknown = sorted(set(names or ()) - {name for name, _ in FIRST_USES})
    if unknown:
        print(f"warm_kernels.py: no first use named {unknown[0]!r}", file=sys.stderr)
        return 2
    failed = 0
    for name, use in FIRST_USES:
        if names and name not in names:
            continue
        t0 = time.perf_counter()
        try:
            use()
        except Exception as exc:  # noqa: BLE001 - a warm-up, not a test: report and go on
            failed += 1
            print(f"{name}: {type(exc).__name__}: {exc}", file=sys.stderr)
            continue
        print(f"{name}: {time.perf_counter() - t0:.1f} s")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
