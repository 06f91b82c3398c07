"""The shipped optima as a reference: the optimal agent replays them, and fractions of the optimum."""

from __future__ import annotations

import json

import gymnasium as gym
import numpy as np
import pytest

import cvpst_gym  # noqa: F401
from agents.evaluate import run_episodes
from agents.optimize import reference as ref
from agents.optimize import result as res

ACCEL, ECO = "cvpst_gym/Accel-v0", "cvpst_gym/EcoAccel-v0"


def params_of(env_id, **kw):
    return gym.make_vec(env_id, num_envs=1, vectorization_mode="vector_entry_point", **kw).unwrapped.params


@pytest.mark.parametrize("task", ["accel", "eco_accel"])
def test_the_shipped_optimum_replays_to_its_value_on_todays_physics(task):
    """Fails if the physics or the env changed without `cvpst optimize` being run again."""
    env_id = ACCEL if task == "accel" else ECO
    opt, _ = ref.load(task)
    (rec,) = run_episodes(env_id, ref.OptimalAgent, 1, 0)
    assert rec.summary()[opt["metric"]] == opt["replayed"]
    assert ref.fraction_of_optimum(task, rec.summary()) == pytest.approx(1.0, abs=1e-12)


def test_the_shipped_cycle_optimum_replays_to_its_value():
    """The DP's sequence for US06 driven by the optimal agent gives the shipped fuel (whole cycle)."""
    opt, _ = ref.load("cycle", "us06")
    (rec,) = run_episodes("cvpst_gym/Cycle-v0", ref.OptimalAgent, 1, 0, {"cycle": "us06"})
    s = rec.summary()
    assert s["fuel_g"] == opt["replayed"] == opt["dp_value"] and s["violation_steps"] == 0
    assert ref.fraction_of_optimum("cycle", s, "us06") == 1.0
    assert opt["lower_bound"] is None  # the DP's value is a trajectory's: an upper bound


def test_optimal_is_undefined_off_its_episode():
    with pytest.raises(ValueError, match="undefined"):
        ref.OptimalAgent(params_of(ACCEL, randomize={"grade_percent": [-1.0, 1.0]}))
    with pytest.raises(ValueError, match="undefined"):
        ref.OptimalAgent(params_of(ACCEL, wind_kmh=0.0))
    with pytest.raises(ValueError, match="undefined"):
        ref.OptimalAgent(params_of(ECO, time_limit_s=12.0))


def test_optimal_needs_a_shipped_optimum(tmp_path):
    with pytest.raises(ValueError, match="cvpst optimize --out"):
        ref.OptimalAgent(params_of(ACCEL), root=tmp_path)


def test_fractions_by_hand(tmp_path):
    """Accel: time ratio; EcoAccel: the front's fuel at the agent's time; Cycle: fuel ratio."""

    def write(name, optimum, front=None):
        extra = {} if front is None else {"front.json": json.dumps(front)}
        res.write(tmp_path / name, optimum, np.zeros((3, 2), np.float32), extra)

    write("accel", {"replayed": 8.0, "metrics": {"time_to_target_s": 8.0, "fuel_g": 40.0}})
    write("ecoaccel", {"replayed": 30.0}, [
        {"budget_s": 10.0, "time_s": 10.0, "fuel_g": 34.0},
        {"budget_s": 12.0, "time_s": 12.0, "fuel_g": 30.0},
        {"budget_s": 14.0, "time_s": 13.0, "fuel_g": 31.0},  # above the running minimum: ignored
        {"budget_s": 9.0, "time_s": None, "fuel_g": None},  # infeasible budget
    ])  # fmt: skip
    write("cycle_udds", {"replayed": 380.0})
    f = ref.fraction_of_optimum
    assert f("accel", {"time_to_target_s": 10.0}, root=tmp_path) == pytest.approx(0.8)
    assert f("accel", {"time_to_target_s": float("nan")}, root=tmp_path) is None
    eco = {"success": 1.0, "time_to_target_s": 11.0, "fuel_g": 40.0}
    assert f("eco_accel", eco, root=tmp_path) == pytest.approx(32.0 / 40.0)
    eco_early = {"success": 1.0, "time_to_target_s": 9.0, "fuel_g": 40.0}  # between accel (8 s) and 10 s
    assert f("eco_accel", eco_early, root=tmp_path) == pytest.approx(37.0 / 40.0)
    eco_late = {"success": 1.0, "time_to_target_s": 14.5, "fuel_g": 35.0}
    assert f("eco_accel", eco_late, root=tmp_path) == pytest.approx(30.0 / 35.0)
    assert f("eco_accel", {**eco, "success": 0.0}, root=tmp_path) is None
    assert f("eco_accel", {**eco, "time_to_target_s": 7.0}, root=tmp_path) is None  # faster than the optimum
    assert f("cycle", {"fuel_g": 400.0}, "udds", root=tmp_path) == pytest.approx(0.95)
    assert f("cycle", {"fuel_g": 400.0}, "hwfet", root=tmp_path) is None


def test_evaluate_reports_the_optimal_agent_and_every_fraction(tmp_path):
    from agents.evaluate import evaluate

    res_ = evaluate(ACCEL, "redline,thesis-bfe,optimal", episodes=1, random_episodes=1, plots=False,
                    progress=False, out=tmp_path / "ev")  # fmt: skip
    nominal = res_["sets"]["nominal"]["agents"]
    frac = {k: v["summary"]["fraction_of_optimum"]["mean"] for k, v in nominal.items()}
    t = {k: v["summary"]["time_to_target_s"]["mean"] for k, v in nominal.items()}
    assert frac["optimal"] == 1.0
    assert frac["thesis-bfe"] == pytest.approx(t["optimal"] / t["thesis-bfe"])
    assert set(res_["sets"]["randomized"]["agents"]) == {"redline", "thesis-bfe"}  # undefined there
    data = json.loads((tmp_path / "ev" / "results.json").read_text())
    rnd = data["sets"]["randomized"]["agents"]["redline"]["episodes"][0]
    assert rnd["fraction_of_optimum"] is None and "randomised" in rnd["fraction_of_optimum_reason"]
    assert "| optimal | 8.73 |" in res_["markdown"] and "of optimum" in res_["markdown"]


def _nominal(env_id, name, cycle=None):
    """The summary of agent ``name`` on the nominal episode (the whole ``cycle`` on Cycle-v0)."""
    from agents.runner import run_agent  # what cvpst evaluate runs for a row

    _, (summary,) = run_agent(env_id, name, None, 1, 0, {} if cycle is None else {"cycle": cycle})
    return summary


@pytest.mark.parametrize("env_id", [ACCEL, ECO])
def test_the_optimal_agent_is_never_worse_than_a_baseline_on_its_episode(env_id):
    """Every baseline reaches 100 km/h; on Accel none sooner than optimal, on EcoAccel none with less fuel."""
    from agents.baselines import BASELINES

    best = _nominal(env_id, "optimal")
    assert best["success"] == 1.0 and best["violation_steps"] == 0
    metric = "time_to_target_s" if env_id == ACCEL else "fuel_g"
    for name in BASELINES:
        s = _nominal(env_id, name)
        assert s["success"] == 1.0, name  # every baseline reaches the target on the nominal episode
        assert best[metric] <= s[metric], (name, best[metric], s[metric])


@pytest.mark.parametrize("cycle", ["udds", "hwfet", "us06", "wltc_3b"])
def test_the_optimal_agent_burns_less_than_the_cycle_tracker_on_a_whole_cycle(cycle):
    best, tracker = (
        _nominal("cvpst_gym/Cycle-v0", "optimal", cycle),
        _nominal("cvpst_gym/Cycle-v0", "cycle-tracker", cycle),
    )
    assert best["violation_steps"] == 0 and best["time_in_band"] >= 0.98
    assert best["fuel_g"] < tracker["fuel_g"], (best["fuel_g"], tracker["fuel_g"])
