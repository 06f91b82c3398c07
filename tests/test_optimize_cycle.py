"""The drive-cycle DP (agents.optimize.cycle_dp): its recursion, its consistency with the env, its value."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from agents.cycle_baselines import CycleTracker
from agents.evaluate import run_episodes
from agents.optimize import cycle_dp
from agents.optimize.replay import replay
from cvpst_gym import integrate as itg
from cvpst_gym.envs import kernel as kn
from cvpst_gym.envs.params import make_params
from cvpst_gym.envs.state import EnvState, reset_batch

ENV_ID = "cvpst_gym/Cycle-v0"
WINDOW = {"window_s": 120.0}
"""The UDDS window of the replay and baseline tests: standstill, launch, two hills, shifts."""
FUEL_TOLERANCE = 2e-5
"""g: what the pedal's 1e-5 m/s speed tolerance can leave in a short cycle's fuel (see the test)."""
WINDOW_N_RATIO = 41
"""A coarser grid than the default's 101 keeps this file's runtime short; the checks do not depend on it."""


@pytest.fixture(scope="module")
def udds_window() -> dict:
    """The DP on the first 120 s of UDDS."""
    return cycle_dp.optimize_cycle("udds", env_kwargs=WINDOW, n_ratio=WINDOW_N_RATIO)


def _short_cycle(tmp_path: Path) -> str:
    """A 0.5 s trace from a rolling start: speeding up, then slowing down (throttle, then brake)."""
    path = tmp_path / "short.csv"
    t = np.array([0.0, 0.2, 0.3, 0.5])
    v = np.array([9.0, 9.25, 9.28, 9.1])  # m/s
    path.write_text("time_s,speed_mps\n" + "".join(f"{a},{b}\n" for a, b in zip(t, v, strict=True)))
    return str(path)


def _brute_force(params, grid: cycle_dp.Grid) -> tuple[float, float]:
    """Least and most fuel (g) over every sequence of the DP's decisions, by expanding the whole tree."""
    state, _, _ = reset_batch(params, [np.random.default_rng(0)])
    horizon = cycle_dp.targets(params, state, int(round(state.S[kn.S_HORIZON, 0] / params.dt)))
    fuel0 = float(state.S[itg.FUEL, 0])
    pedal = np.zeros(1)
    for v_target in horizon:
        parent = np.empty(cycle_dp.max_candidates(state.n, grid.moves.size), dtype=np.int64)
        a0 = np.empty(parent.size, dtype=np.float32)
        m = cycle_dp.candidates_k(
            grid.ratios, grid.moves, grid.jump_up, grid.jump_down, grid.rate_step, params.min_dwell,
            params.dt, state.S[itg.VARIATOR_RATIO], state.G[kn.G_GEAR], state.S[kn.S_SINCE_SHIFT],
            state.S[itg.SPEED], parent, a0,
        )  # fmt: skip
        parent, a0 = parent[:m], a0[:m]
        start = EnvState(state.S[:, parent], state.G[:, parent])
        sol = cycle_dp.solve_pedal(params, start, a0, float(v_target), pedal[parent])
        ok = ~sol.violated & (np.abs(sol.error) <= cycle_dp.ACCEPT_TOLERANCE)
        state = EnvState(sol.state.S[:, ok], sol.state.G[:, ok])
        pedal = sol.pedal[ok]
    fuel = (state.S[itg.FUEL] - fuel0) * 1000.0
    return float(fuel.min()), float(fuel.max())


def test_dp_equals_brute_force_on_a_short_cycle(tmp_path: Path) -> None:
    """On a 5-step trace and a 21-point grid the DP's value is the least fuel of the whole decision tree.

    To :data:`FUEL_TOLERANCE`: the pedal ends each step within 1e-5 m/s of the trace, and what that
    leaves in the last step's kinetic energy is ~0.7 g per m/s at 33 km/h, so leaves that differ
    only in that round-off differ by up to ~1e-5 g. With every decision competing on its fully
    solved fuel and with the default screening alike; never below the tree's least fuel.
    """
    cycle = _short_cycle(tmp_path)
    params = make_params(task="cycle", cycle=cycle)
    grid = cycle_dp.Grid.build(params, 21)
    best, worst = _brute_force(params, grid)
    exact = cycle_dp.run_dp(params, grid, screen_tolerance=cycle_dp.SPEED_TOLERANCE)
    assert exact["n_steps"] == 5
    assert exact["fuel_g"] == pytest.approx(best, rel=0.0, abs=FUEL_TOLERANCE)
    screened = cycle_dp.optimize_cycle(cycle, n_ratio=21)
    assert screened["lower_bound"] == pytest.approx(best, rel=0.0, abs=FUEL_TOLERANCE)
    assert min(exact["fuel_g"], screened["lower_bound"]) >= best - FUEL_TOLERANCE
    # ...and the tree is not trivial: its leaves differ by far more than the tolerance
    assert worst - best > 100 * FUEL_TOLERANCE


def test_replay_of_the_actions_gives_the_dp_value(udds_window: dict) -> None:
    """The actions replayed from reset in the registered env burn the DP's fuel (to 0.01 %) and track."""
    metrics, _ = replay(ENV_ID, udds_window["actions"], {"cycle": "udds", **WINDOW})
    assert udds_window["actions"].shape == (1200, 2) and udds_window["actions"].dtype == np.float32
    assert metrics["fuel_g"] == pytest.approx(udds_window["lower_bound"], rel=1e-4)
    assert metrics["tracking_rms_kmh"] < 1e-3
    assert metrics["time_in_band"] == 1.0
    assert metrics["violation_steps"] == 0
    assert udds_window["untracked_stages"] == 0


def test_dp_burns_less_than_the_cycle_tracker(udds_window: dict) -> None:
    """On the same window the cycle-tracker baseline burns more fuel than the DP's optimum."""
    (rec,) = run_episodes(ENV_ID, CycleTracker, 1, 0, {"cycle": "udds", **WINDOW})
    tracker = rec.summary()["fuel_g"]
    assert udds_window["lower_bound"] < tracker
