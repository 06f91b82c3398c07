"""cvpst optimize on Accel-v0 and EcoAccel-v0: the claimed value is its replay, it beats every
baseline, the relaxation bound holds, and bad input is refused before any work."""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np
import pytest

from agents.optimize import result as res
from agents.optimize import run
from agents.optimize import shooting as sh
from agents.optimize.bounds import accel_time_bound
from agents.optimize.replay import SequenceAgent, replay
from agents.optimize.run import optimize
from cvpst_gym import cli

ACCEL, ECO = "cvpst_gym/Accel-v0", "cvpst_gym/EcoAccel-v0"


@pytest.fixture(scope="module")
def accel_optimum(tmp_path_factory):
    out = tmp_path_factory.mktemp("opt") / "accel"
    return optimize(ACCEL, out=out, effort=0.35, population=64), out


def test_the_written_optimum_is_its_replay(accel_optimum):
    opt, out = accel_optimum
    data = json.loads((out / "optimum.json").read_text())
    for key in (
        "env_id",
        "task",
        "metric",
        "lower_bound",
        "replayed",
        "actions_file",
        "assumptions",
        "metrics",
    ):
        assert key in data, key
    assert data["metric"] == "time_to_target_s" and data["task"] == "accel"
    _, actions = res.read(out)
    metrics, _ = replay(ACCEL, actions)
    assert metrics["time_to_target_s"] == data["replayed"] == opt["replayed"]
    assert metrics["violation_steps"] == 0 and metrics["success"] == 1.0


def test_the_optimum_beats_every_baseline_and_the_bound_holds(accel_optimum):
    opt, _ = accel_optimum
    seqs = sh.starts(ACCEL)
    times = {k: replay(ACCEL, s)[0]["time_to_target_s"] for k, s in seqs.items()}
    assert all(opt["replayed"] <= t for t in times.values()), (opt["replayed"], times)
    assert 0.0 < opt["lower_bound"] < opt["replayed"]
    assert opt["gap"] == pytest.approx(opt["replayed"] / opt["lower_bound"] - 1.0)


def test_shooting_finds_the_end_of_run_dump_from_a_plain_hold():
    """From the redline hold without its dump rule, CEM on the last steps finds a faster ending."""
    import gymnasium as gym

    import cvpst_gym  # noqa: F401
    from agents.baselines import RedlineHold

    params = gym.make_vec(ACCEL, num_envs=1, vectorization_mode="vector_entry_point").unwrapped.params
    hold = sh.record_controller(ACCEL, RedlineHold(params, dump_time_s=0.0))
    t_hold = replay(ACCEL, hold)[0]["time_to_target_s"]
    best, obj, history, _ = sh.cem(
        ACCEL, "accel", hold, free=(True, False), knot_steps=1, sigma=0.6, population=128, iterations=30,
        window=(len(hold) - 15, len(hold)),
    )  # fmt: skip
    metrics = replay(ACCEL, best)[0]
    assert metrics["time_to_target_s"] == obj < t_hold - 0.03 and metrics["violation_steps"] == 0
    assert history == sorted(history, reverse=True)  # the best so far never gets worse
    assert np.all(best[-15:, 0] <= hold[-15:, 0] + 1.0)  # only the window moved
    assert np.array_equal(best[:-15], hold[:-15])


def test_the_bound_lies_above_the_grip_limited_time():
    """The bound is more than the time the tyres alone allow (closed form): the engine's power binds."""
    import gymnasium as gym

    import cvpst_gym  # noqa: F401
    from cvpst_gym.physics import vehicle as veh

    params = gym.make_vec(ACCEL, num_envs=1, vectorization_mode="vector_entry_point").unwrapped.params
    b = accel_time_bound(params)
    m = params.powertrain.vehicle.total_mass + params.payload
    p = veh.pack(params.powertrain.vehicle)
    v = np.linspace(0.0, params.task.target_speed, 20001)
    r = np.asarray(veh.road_load(v, params.powertrain.vehicle, grade_percent=0.0, wind=params.wind, mass=m))
    a_grip = np.array([veh.grip_acceleration_k(p, m, 1.0, x, 0.0) for x in r])
    t_grip = float(np.sum(np.diff(v) / (0.5 * (a_grip[1:] + a_grip[:-1]))))
    assert b["time_s"] > t_grip  # the engine's power binds above ~25 km/h
    assert b["time_s"] < b["time_without_credit_s"]  # the stored energy shortens it
    assert 0.85 < b["eta_max"] < 1.0 and b["credit_j"] > 0
    # Tighter than the constant-power relaxation it replaced: the car's power at its own speed
    # lies under the engine's best power through the best efficiency, at every speed.
    assert all(0 < p < b["eta_max"] * b["p_max_w"] / 1e3 for p in b["p_car_kw_at"].values())


def _step_energies(venv, policy, steps: int):
    """Per step and car: the energy that reached the car and the most the bound's laws allow."""
    from agents.optimize.bounds import car_power_bound, ratio_extremes

    params = venv.unwrapped.params
    pt = params.powertrain
    v, e = pt.vehicle, pt.engine
    m = v.total_mass + params.payload
    m_eff = m + v.wheel_side_inertia / v.wheel_radius**2
    i_in = e.inertia + v.transmission_inertia
    eta_max, _ = ratio_extremes(pt)
    grid = np.linspace(0.0, 40.0, 8001)  # m/s; the bound's power is smooth between its points
    p_grid = car_power_bound(pt, grid)

    def state(info):
        return (
            info["speed_kmh"] / 3.6,
            info["road_work_j"],
            info["engine_speed_rpm"] * np.pi / 30,
            info["time_s"],
        )

    obs, info = venv.reset(seed=0)
    prev, got, cap = state(info), [], []
    for _ in range(steps):
        obs, _, term, trunc, info = venv.step(policy(obs))
        cur = state(info)
        (v0, w0, we0, t0), (v1, w1, we1, t1) = prev, cur
        ok = (t1 > t0) & ~(term | trunc)  # a reset's info is not the step's end
        lo, hi = np.minimum(v0, v1), np.maximum(v0, v1)
        inside = [p_grid[(grid >= a) & (grid <= b)] for a, b in zip(lo, hi, strict=True)]
        ends = np.maximum(car_power_bound(pt, v0), car_power_bound(pt, v1))
        p_most = np.array([max(x.max(initial=-np.inf), y) for x, y in zip(inside, ends, strict=True)])
        released = eta_max * np.maximum(0.5 * i_in * (we0**2 - we1**2), 0.0)
        got.append(np.where(ok, 0.5 * m_eff * (v1**2 - v0**2) + (w1 - w0), 0.0))
        cap.append(np.where(ok, (t1 - t0) * p_most + released, np.inf))
        prev = cur
    return np.concatenate(got), np.concatenate(cap)


@pytest.mark.parametrize("who", ["redline", "ool", "random"])
def test_no_step_passes_more_energy_to_the_car_than_the_bound_allows(who):
    """The bound's power law and stored-energy credit hold step by step on real trajectories.

    The energy that reaches the car in a step (its kinetic energy, the wheels' included, plus the
    road's work) is at most the step's length times the bound's largest power at the speeds the
    step passes, plus what the input side's rotational energy gave back, at the best efficiency.
    """
    import gymnasium as gym

    import cvpst_gym  # noqa: F401
    from agents.load import make_agent

    n = 1 if who != "random" else 32
    venv = gym.make_vec(ACCEL, num_envs=n, vectorization_mode="vector_entry_point")
    if who == "random":
        rng = np.random.default_rng(3)

        def policy(obs):
            a = rng.uniform(-1.0, 1.0, (n, 2))
            a[:, 1] = np.where(rng.random(n) < 0.8, 1.0, a[:, 1])  # mostly wide open: power binds
            return a
    else:
        agent = make_agent(who, None, venv.unwrapped.params)

        def policy(obs):
            return agent.predict(obs, deterministic=True)[0]

    got, cap = _step_energies(venv, policy, 120)
    assert np.max(got) > 0.3 * np.max(cap[np.isfinite(cap)])  # the runs do accelerate hard
    assert np.all(got <= cap), float(np.max(got / cap))


def test_eco_accel_optimum_and_front(tmp_path):
    out = tmp_path / "eco"
    opt = optimize(ECO, out=out, effort=0.1, population=32)
    seqs = sh.starts(ECO)
    base = {k: replay(ECO, s)[0] for k, s in seqs.items()}
    clean = [m["fuel_g"] for m in base.values() if m["violation_steps"] == 0 and m["success"]]
    assert opt["replayed"] <= min(clean)
    assert opt["metrics"]["success"] == 1.0 and opt["metrics"]["time_to_target_s"] <= 15.0
    front = json.loads((out / "front.json").read_text())
    assert [p["budget_s"] for p in front] == [9.0, 10.0, 11.0, 12.0, 13.0, 14.0, 15.0]
    assert {"budget_s", "time_s", "fuel_g"} <= set(front[0])
    ok = [p for p in front if p["time_s"] is not None]
    assert len(ok) >= 5
    assert all(p["time_s"] <= p["budget_s"] + 1e-9 for p in ok)
    assert (out / "front.png").stat().st_size > 10_000
    # A longer budget never needs more fuel: each budget starts from the shorter budgets' optima.
    fuels = [p["fuel_g"] for p in ok]
    assert all(b <= a for a, b in zip(fuels, fuels[1:], strict=False)) and fuels[-1] < fuels[0]
    assert opt["replayed"] == ok[-1]["fuel_g"]  # the nominal (15 s) optimum is the front's last point


ES_ECO = str(Path(__file__).resolve().parent.parent / "agents" / "models" / "es_ecoaccel.zip")


def test_a_start_agent_nearer_the_optimum_than_every_baseline_is_where_the_shooting_starts(tmp_path):
    """``--start``: the shipped ES policy burns less than every baseline, so the search starts from it."""
    model = ES_ECO
    starts = run.agent_starts(ECO, f"es:{model}")
    assert list(starts) == [f"es:{model}"]
    own = replay(ECO, starts[f"es:{model}"])[0]
    base = [replay(ECO, s)[0]["fuel_g"] for s in sh.starts(ECO).values()]
    assert own["success"] == 1.0 and own["violation_steps"] == 0 and own["fuel_g"] < min(base)
    r = sh.optimize_reach(ECO, effort=0.05, population=16, extra_starts=starts)
    assert r.start == f"es:{model}" and r.start_objective == pytest.approx(own["fuel_g"])
    assert replay(ECO, r.actions)[0]["fuel_g"] == r.objective <= own["fuel_g"]
    # Without it the search starts from a baseline.
    assert sh.optimize_reach(ECO, effort=0.05, population=16).start in sh.starts(ECO)
    # The caller's sequences are not changed (Accel sets the throttle of its starts to 1 on copies).
    accel = run.agent_starts(ACCEL, "thesis-bfe")
    before = accel["thesis-bfe"].copy()
    assert before[:, 1].min() < 1.0
    sh.optimize_reach(ACCEL, effort=0.01, population=8, extra_starts=accel)
    assert np.array_equal(accel["thesis-bfe"], before)


def test_optimize_with_start_reaches_the_front_and_records_its_starts(tmp_path):
    """End to end: ``optimize(start=...)`` hands the agent's episode to every budget of the front."""
    out = tmp_path / "eco"
    opt = optimize(ECO, out=out, effort=0.05, population=16, start=f"es:{ES_ECO}")
    own = replay(ECO, run.agent_starts(ECO, f"es:{ES_ECO}")[f"es:{ES_ECO}"])[0]
    assert opt["extra_starts"] == [f"es:{ES_ECO}"]
    assert json.loads((out / "optimum.json").read_text())["extra_starts"] == [f"es:{ES_ECO}"]
    front = json.loads((out / "front.json").read_text())
    late = [p for p in front if p["budget_s"] >= own["time_to_target_s"]]
    assert late and all(p["fuel_g"] <= own["fuel_g"] for p in late)  # each could start from it
    assert any(p["start"] == f"es:{ES_ECO}" for p in front)
    assert opt["replayed"] <= own["fuel_g"]


def test_a_start_model_that_cannot_be_loaded_is_one_error_line(tmp_path, capsys):
    bad = tmp_path / "m.zip"
    bad.write_bytes(Path(ES_ECO).read_bytes()[:100])  # truncated
    (tmp_path / "m.json").write_bytes(Path(ES_ECO).with_suffix(".json").read_bytes())
    for cmd in (["optimize", "--env", ECO, "--start"], ["evaluate", "--env", ECO, "--agents"]):
        out = tmp_path / "o"
        assert cli.main([*cmd, f"es:{bad}", "--out", str(out), "--no-progress"]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and f"es:{bad} cannot be loaded" in err[0], err
        assert not out.exists()


def test_sequence_agent_replays_rows_and_refuses_bad_actions():
    import gymnasium as gym

    params = gym.make_vec(ACCEL, num_envs=1, vectorization_mode="vector_entry_point").unwrapped.params
    a = SequenceAgent(params, np.array([[0.5, 1.0], [-0.5, 0.0]]))
    assert a.predict(np.zeros(12))[0].tolist() == [0.5, 1.0]
    assert a.predict(np.zeros((3, 12)))[0].tolist() == [[-0.5, 0.0]] * 3
    assert a.predict(np.zeros(12))[0].tolist() == [-0.5, 0.0]  # past the end: the last row
    with pytest.raises(ValueError, match="finite"):
        SequenceAgent(params, np.array([[np.nan, 0.0]]))
    with pytest.raises(ValueError, match="shape"):
        SequenceAgent(params, np.zeros((4, 3)))


@pytest.mark.parametrize(
    ("argv", "option"),
    [
        (["--env", "cvpst_gym/Nope-v0"], "--env"),
        (["--env", ACCEL, "--cycle", "udds"], "--cycle"),
        (["--env", "cvpst_gym/Cycle-v0", "--cycle", "ftp99"], "--cycle"),
        (["--env", "cvpst_gym/Cycle-v0"], "--cycle"),
        (["--env", ACCEL, "--budget-s", "nan"], "--budget-s"),
        (["--env", ACCEL, "--budget-s", "-3"], "--budget-s"),
        (["--env", ACCEL, "--out", "/proc/x"], "--out"),
        (["--env", ACCEL, "--start", "bogus"], "--start"),
        (["--env", ACCEL, "--start", ","], "--start"),
        (["--env", "cvpst_gym/Cycle-v0", "--cycle", "udds", "--start", "redline"], "--start"),
        (["--env", "cvpst_gym/Cycle-v0", "--cycle", "udds", "--budget-s", "20"], "--budget-s"),
        (["--env", ACCEL, "--start", "es:no/such/model.zip"], "no/such/model.zip"),
    ],
)
def test_bad_input_exits_2_with_one_line(argv, option, tmp_path, capsys):
    if "--out" not in argv:
        argv = [*argv, "--out", str(tmp_path / "o")]
    t0 = time.monotonic()
    assert cli.main(["optimize", *argv, "--no-progress"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("cvpst optimize: error: ") and option in err[0], err
    assert not (tmp_path / "o").exists()
    assert time.monotonic() - t0 < 5.0


def test_actions_csv_round_trips(tmp_path):
    a = np.random.default_rng(0).uniform(-1, 1, (17, 2)).astype(np.float32)
    p = Path(tmp_path) / "a.csv"
    p.write_text(res.actions_csv(a))
    assert np.array_equal(res.read_actions(p), a)
