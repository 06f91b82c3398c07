"""Agents on Cycle-v0: the evaluate path on drive cycles, the cycle baseline by hand, the shipped PPO."""

from __future__ import annotations

import json
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import cvpst_gym  # noqa: F401  (registers the ids)
from agents.cycle_baselines import CycleTracker
from agents.evaluate import ModelAgent, evaluate
from cvpst_gym.cli import main

ID = "cvpst_gym/Cycle-v0"
MODEL = Path(__file__).resolve().parent.parent / "agents" / "models" / "residual_ppo_cycle.zip"
WINDOW = {"window_s": 25.0}  # the first 25 s of each cycle: a launch, a cruise, a stop on UDDS


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    out = tmp_path_factory.mktemp("ev")
    md = out / "results.md"
    md.write_text("# Results\n\nkept text\n")
    res = evaluate(ID, "cycle-tracker", cycles="udds,us06", out=out / "cyc", results_md=md,
                   progress=False, env_kwargs=WINDOW)  # fmt: skip
    return out, md, res


def test_evaluate_cycles_writes_tables_and_plots(tiny):
    out, md, res = tiny
    saved = json.loads((out / "cyc" / "results.json").read_text())
    assert list(saved["sets"]) == ["udds", "us06"]
    for cycle in ("udds", "us06"):
        s = saved["sets"][cycle]["agents"]["cycle-tracker"]["summary"]
        assert s["time_in_band"]["mean"] >= 0.9 and s["fuel_l_per_100km"]["mean"] > 0
        assert (out / "cyc" / f"trajectories_{cycle}.png").stat().st_size > 20_000
    table = (out / "cyc" / "results.md").read_text()
    assert "**udds**" in table and "**us06**" in table and "| cycle-tracker |" in table
    assert "in ±2 km/h band (%)" in table and "fuel economy (mpg US)" in table
    text = md.read_text()
    assert "kept text" in text and text.count(f"<!-- cvpst evaluate {ID}: begin -->") == 1


def test_cycle_baseline_through_evaluate_equals_by_hand(tiny):
    """The same metrics as driving the scalar env by hand with the tracker (vector/scalar parity)."""
    _, _, res = tiny
    env = gym.make(ID, cycle="udds", **WINDOW)
    pol = CycleTracker(env.unwrapped.params)
    obs, _ = env.reset(seed=0)
    state, start = None, np.array([True])
    while True:
        action, state = pol.predict(obs, state, start)
        start = np.array([False])
        obs, _, term, trunc, info = env.step(action)
        if term or trunc:
            break
    got = res["sets"]["udds"]["agents"]["cycle-tracker"]["summary"]
    assert info["time_s"] == pytest.approx(25.0)
    for key in ("fuel_l_per_100km", "fuel_mpg", "tracking_rms_kmh", "engine_efficiency", "shift_count"):
        assert got[key]["mean"] == pytest.approx(float(info[key]), rel=1e-9, abs=1e-12), key
    assert got["time_in_band"]["mean"] == pytest.approx(1.0 - float(info["outside_band_frac"]), abs=1e-12)


def test_the_fuel_by_phase_sums_to_the_cycles_fuel(tiny):
    out, _, res = tiny
    for cycle in ("udds", "us06"):
        s = res["sets"][cycle]["agents"]["cycle-tracker"]["summary"]
        parts = sum(s[k]["mean"] for k in ("fuel_accel_g", "fuel_cruise_g", "fuel_decel_g", "fuel_stop_g"))
        assert parts == pytest.approx(s["fuel_g"]["mean"], rel=1e-12) and s["fuel_accel_g"]["mean"] > 0
        cut = s["closed_throttle_cut"]["mean"]
        assert np.isnan(cut) or 0.0 <= cut <= 1.0  # NaN: the throttle never closed on a moving car
    assert "| agent | trace accelerating (g) | cruising (g) |" in (out / "cyc" / "results.md").read_text()
    hill = evaluate(ID, "cycle-tracker", cycles="udds", progress=False, env_kwargs={"window_s": 150.0})
    s = hill["sets"]["udds"]["agents"]["cycle-tracker"]["summary"]
    assert 0.5 <= s["closed_throttle_cut"]["mean"] <= 1.0  # UDDS's first hill: it coasts on the fuel cut
    assert s["fuel_decel_g"]["mean"] > 0 and s["fuel_stop_g"]["mean"] > 0


def test_fuel_by_phase_classifies_each_step_by_the_trace():
    """Six steps: at rest, rising, a gentle rise (cruise), falling, a gentler fall (cruise), to rest."""
    from agents.metrics import fuel_by_phase

    kmh = 3.6 * 0.1  # a 1 m/s² slope over a 0.1 s step, in km/h
    target = np.cumsum([0.0, 0.0, kmh, 0.04 * kmh, -0.5 * kmh, -0.01 * kmh])
    tr = {
        "time_s": np.arange(7) * 0.1,
        "target_speed_kmh": np.append(target, 0.0),
        "fuel_g": np.cumsum([0.0, 1.0, 10.0, 100.0, 1000.0, 0.0, 100_000.0]),
        "throttle": np.array([0.0, 1.0, 1.0, 0.0, 0.0, 0.0, 0.0]),
        "speed_kmh": np.array([0.0, 0.0, 0.4, 0.4, 0.2, 0.2, 0.0]),
    }
    got = fuel_by_phase(tr)
    # Step 3 rises at 0.04 m/s² (0.144 km/h/s): cruise, below the 0.05 m/s² of a ramp. Step 6 falls
    # to rest: a deceleration, not a stop. Steps 3-5 end with the throttle closed on a moving car
    # (step 6 ends at rest), and only step 5 burns nothing: the cut on one in three.
    assert got == {"fuel_accel_g": 10.0, "fuel_cruise_g": 100.0, "fuel_decel_g": 1000.0 + 100_000.0,
                   "fuel_stop_g": 1.0, "closed_throttle_cut": pytest.approx(1 / 3)}  # fmt: skip


def test_evaluate_rejects_cycle_arguments_where_they_do_not_apply(capsys):
    assert main(["evaluate", "--env", ID, "--cycles", "nedc", "--no-progress"]) == 2
    assert "cycles must be a comma list" in capsys.readouterr().err
    assert main(["evaluate", "--env", "cvpst_gym/Accel-v0", "--cycles", "udds", "--no-progress"]) == 2
    assert "drive-cycle env" in capsys.readouterr().err
    assert main(["evaluate", "--env", ID, "--agents", "redline", "--cycles", "udds", "--no-progress"]) == 2
    assert "reach-speed env" in capsys.readouterr().err


def test_shipped_cycle_model_loads_and_predicts_deterministically():
    env = gym.make(ID, cycle="us06")  # held out of training, whole cycle: obs rescaled to the windows
    obs = [env.reset(seed=0)[0]]
    for a in ([0.0, 0.5], [0.2, 0.8], [-0.1, -0.3]):
        obs.append(env.step(np.array(a, dtype=np.float32))[0])
    obs = np.stack(obs)
    first = ModelAgent(MODEL, env.unwrapped.params)
    assert first.residual is not None and first.residual.base_name == "cycle-tracker"
    assert first.meta.env_kwargs["window_s"] < env.unwrapped.params.task.time_limit
    a, _ = first.predict(obs, None, np.array([True, False, False, False]))
    b, _ = ModelAgent(MODEL, env.unwrapped.params).predict(obs, None, np.array([True, False, False, False]))
    np.testing.assert_array_equal(a, b)
    assert a.shape == (4, 2) and np.all(np.abs(a) <= 1.0) and env.action_space.contains(a[0])
