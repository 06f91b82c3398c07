"""``cvpst sweep`` (issue 13): configs checked before Ray starts, design trials, the front, and
sweeps on an embedded Ray that finish, reject invalid designs and resume after Ctrl-C."""

from __future__ import annotations

import json
import math
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from agents.sweep.config import design_trials, load_sweep
from agents.sweep.design_trial import design_powertrain, run_design_trial
from agents.sweep.report import pareto_front, thesis_on_front
from cvpst_gym import cli
from tests.child import default_sigint

pytestmark = pytest.mark.xdist_group("ray")  # one worker runs the Ray sweeps: one local cluster at a time

CVPST = [sys.executable, "-c", "import sys; from cvpst_gym.cli import main; sys.exit(main())"]


TINY = """\
kind: design
num_samples: 1
designs:
  - {name: too-strong-belt-share, belt_share: 1.5}
search:
  belt_share: {uniform: [0.3, 0.6]}
controllers: [redline]
"""


def _write(tmp: Path, name: str, text: str) -> Path:
    p = tmp / name
    p.write_text(text)
    return p


# --- configuration: one error per bad field, exit 2, nothing written ---------------------------

BAD = [
    ("kind: nope\n", "kind"),
    (
        "kind: design\ncontrollers: [redline]\nsearch: {belt_share: {uniform: [0.6, 0.3]}}\n",
        "search.belt_share",
    ),
    ("kind: design\ncontrollers: [redline]\nsearch: {gear_teeth: 3}\n", "gear_teeth"),
    ("kind: design\ncontrollers: [warp-drive]\n", "controllers"),
    ("kind: design\ncontrollers: [redline]\ncolour: blue\n", "colour"),
    ("kind: design\ncontrollers: [redline]\nnum_samples: -3\n", "num_samples"),
    ("kind: design\ncontrollers: [redline]\ndesigns: [{belt_share: high}]\n", "designs[0].belt_share"),
    ("kind: design\ncontrollers: [redline]\ntasks: [accel, moon]\n", "tasks"),
    ("kind: train\nenv: cvpst_gym/Accel-v0\nseeds: [1]\nalgos: {a2c: {}}\n", "algos"),
    ("kind: train\nenv: nowhere-v0\nseeds: [1]\nalgos: {ppo: {}}\n", "env"),
    (
        "kind: train\nenv: cvpst_gym/Accel-v0\nseeds: [1]\nalgos: {ppo: {config: /no/such.yml}}\n",
        "algos.ppo.config",
    ),
    (
        "kind: train\nenv: cvpst_gym/Accel-v0\nseeds: [1]\nalgos: {ppo: {}}\nsearch: {ppo: {gamma: 5.0}}\n",
        "gamma",
    ),
    (
        "kind: train\nenv: cvpst_gym/Accel-v0\nseeds: [1]\nalgos: {ppo: {}}\nsearch: {ppo: {tau: 0.1}}\n",
        "tau",
    ),
    ("- just\n- a list\n", "mapping"),
]


@pytest.mark.parametrize(("text", "field"), BAD)
def test_bad_sweep_config_exits_2_naming_the_field(tmp_path, capsys, text, field):
    cfg = _write(tmp_path, "bad.yml", text)
    out = tmp_path / "out"
    rc = cli.main(["sweep", "--config", str(cfg), "--out", str(out), "--no-progress"])
    err = capsys.readouterr().err.strip()
    assert rc == 2
    assert len(err.splitlines()) == 1 and err.startswith("cvpst sweep: error:")
    assert field in err
    assert not out.exists()


def test_a_folder_with_other_files_is_refused_and_left_alone(tmp_path, capsys):
    cfg = _write(tmp_path, "tiny.yml", TINY)
    home = tmp_path / "home"
    home.mkdir()
    (home / "thesis.tex").write_text("precious")
    rc = cli.main(["sweep", "--config", str(cfg), "--out", str(home), "--no-progress"])
    assert rc == 2 and "other files" in capsys.readouterr().err
    assert [p.name for p in home.iterdir()] == ["thesis.tex"]


def test_resume_without_an_interrupted_sweep_is_refused(tmp_path, capsys):
    cfg = _write(tmp_path, "tiny.yml", TINY)
    rc = cli.main(["sweep", "--config", str(cfg), "--out", str(tmp_path / "o"), "--resume"])
    assert rc == 2 and "--resume" in capsys.readouterr().err


def test_expansion_is_deterministic_and_num_samples_overrides(tmp_path):
    cfg = _write(tmp_path, "tiny.yml", TINY.replace("[redline]", "[redline, ool]"))
    a, b = load_sweep(cfg), load_sweep(cfg)
    assert a.trials == b.trials
    assert len(a.trials) == 2 * 3  # (thesis, explicit, one sample) x two controllers
    assert len(load_sweep(cfg, num_samples=4).trials) == 2 * 6
    shares = [
        t["design"]["belt_share"]
        for t in load_sweep(cfg, num_samples=4).trials
        if "sample" in t["design"]["name"]
    ]
    assert all(0.3 <= s <= 0.6 for s in shares) and len(set(shares)) == 4


def test_shipped_sweep_configs_load():
    design = load_sweep("sweep_design.yml")
    assert len(design.trials) >= 64 * 2 and design.kind == "design"
    optimal = load_sweep("sweep_design_optimal.yml")
    assert {t["controller"] for t in optimal.trials} == {"optimal"} and optimal.trials[0]["design"][
        "name"
    ] == "thesis"
    train = load_sweep("configs/sweep_train.yml")
    assert {t["algo"] for t in train.trials} == {"ppo", "sac"} and {t["seed"] for t in train.trials} == {
        1,
        2,
        3,
    }


# --- design trials --------------------------------------------------------------------------------


def test_the_procedure_reproduces_the_thesis_car_to_its_printed_digits():
    pt, out = design_powertrain({"name": "p", "crossover": 0.75, "continuity_remedy": "lower_rt_min"})
    c = pt["cvpst"]
    assert round(c["rg"], 2) == 0.20 and round(c["rcg"], 2) == 0.70  # thesis prints 0.19, 0.71
    assert c["step_up_ratios"][0] == pytest.approx(1.55) and round(c["step_up_ratios"][1], 2) == 0.46
    assert out is not None and out["remedy"] == "lower_rt_min"
    assert design_powertrain({"name": "thesis"}) == ({}, None)


def test_an_invalid_design_is_rejected_with_the_rule_and_runs_nothing():
    trials = design_trials({"kind": "design", "num_samples": 0, "include_thesis": False,
                            "designs": [{"name": "x", "rt_max": 2.0, "rt_min": 2.4}],
                            "controllers": ["redline"]}, Path("x.yml"))  # fmt: skip
    rec = run_design_trial(trials[0])
    assert rec["status"] == "rejected"
    assert "rt_max" in rec["reason"] and "rt_min" in rec["reason"]
    assert "metrics" not in rec


def test_a_design_the_car_refuses_is_rejected_too():
    # rc_max 4 takes the variator far outside the efficiency fit: the car's own rule refuses it.
    trials = design_trials({"kind": "design", "num_samples": 0, "include_thesis": False,
                            "designs": [{"name": "x", "rc_max": 6.0, "rt_max": 3.0}],
                            "controllers": ["redline"], "tasks": ["accel"]}, Path("x.yml"))  # fmt: skip
    rec = run_design_trial(trials[0])
    assert rec["status"] == "rejected", rec
    assert "efficiency" in rec["reason"] or "rg" in rec["reason"]


def test_a_trial_that_raises_is_an_error_record_and_its_task_goes_on(tmp_path):
    from agents.sweep.tune_runner import chunks, run_task

    raw = {"kind": "design", "num_samples": 0, "designs": [{"name": "x", "rt_max": 2.0, "rt_min": 2.4}],
           "include_thesis": False, "controllers": ["redline"]}  # fmt: skip
    good = design_trials(raw, Path("x.yml"))[0]
    broken = {k: v for k, v in good.items() if k != "controller"}  # a malformed trial: KeyError inside
    recs = run_task([broken, good], tmp_path, [0, 1])
    assert [r["index"] for r in recs] == [0, 1]
    assert (
        recs[0]["status"] == "error" and "KeyError" in recs[0]["reason"] and "controller" in recs[0]["reason"]
    )
    assert recs[1]["status"] == "rejected"
    assert chunks(5, 2) == [[0, 1], [2, 3], [4]] and chunks(2, 8) == [[0], [1]]
    sizes = [len(c) for c in chunks(64, 8, 2)]
    assert sizes == [8, 8, 8, 8, 8, 6, 5, 4, 3, 2, 1, 1, 1, 1]
    assert sum(chunks(64, 8, 2), []) == list(range(64))


# --- the front ------------------------------------------------------------------------------------


def _rec(i, name, t, f, controller="redline"):
    return {"index": i, "name": name, "controller": controller, "status": "ok",
            "metrics": {"accel_time_s": t, "udds_l_per_100km": f, "violation_steps": 0.0}}  # fmt: skip


def test_pareto_front_and_the_thesis_place_on_it():
    recs = [
        _rec(0, "thesis", 9.0, 5.0),
        _rec(1, "fast", 8.0, 5.5),
        _rec(2, "frugal", 10.0, 4.0),
        _rec(3, "dominates-thesis", 8.5, 4.8),
        _rec(4, "dominated", 9.5, 5.2),
        {"index": 5, "name": "bad", "controller": "redline", "status": "rejected", "reason": "r"},
        _rec(6, "missed", float("nan"), 4.0),
    ]
    assert [r["name"] for r in pareto_front(recs)] == ["fast", "dominates-thesis", "frugal"]
    e = thesis_on_front(recs)["redline"]
    assert e["slower_than_fastest_at_equal_fuel"] == pytest.approx(9.0 / 8.5 - 1)
    assert e["more_fuel_than_best_at_equal_time"] == pytest.approx(5.0 / 4.8 - 1)
    assert e["thesis_on_front"] is False and e["trials_compared"] == 5


# --- on Ray ---------------------------------------------------------------------------------------


def test_tiny_local_sweep_writes_the_tables_and_matches_a_direct_run(tmp_path):
    cfg = _write(tmp_path, "tiny.yml", TINY)
    out = tmp_path / "out"
    t0 = time.perf_counter()
    # On an empty cache without the suite's warm-up (tests/warm_kernels.py: -n 0, or
    # CVPST_TEST_WARMUP=0) its Ray trials compile the kernels themselves: 194 s for this sweep
    # alone on an idle host, 12-21, over 300 s beside the other xdist worker (29 s with the
    # warm-up). The timeout only guards against a hang; the wall is printed, not asserted.
    proc = subprocess.run([*CVPST, "sweep", "--config", str(cfg), "--out", str(out), "--no-progress"],
                          capture_output=True, text=True, timeout=900)  # fmt: skip
    wall = time.perf_counter() - t0
    assert proc.returncode == 0, proc.stderr[-3000:]
    for name in ("results.json", "results.csv", "results.md", "summary.json", "front.png", "ratio_maps.png"):
        assert (out / name).stat().st_size > 0, name
    results = json.loads((out / "results.json").read_text())
    assert [r["status"] for r in results] == ["ok", "rejected", "ok"]
    assert "belt_share" in results[1]["reason"] and "1.5" in results[1]["reason"]
    direct = run_design_trial(results[2]["config"])
    assert direct["metrics"] == pytest.approx(results[2]["metrics"], rel=0, abs=0)
    assert all(math.isfinite(v) for v in results[0]["metrics"].values())
    lines = (out / "results.csv").read_text().splitlines()
    assert len(lines) == 1 + 3
    print(f"tiny sweep: {wall:.1f} s")  # the target is < 60 s (not a timed assert)


# Twenty trials of one CPU each, one at a time, on all four tasks: ~0.3 s a trial warm here (about
# half that on a faster CI machine), so the 18 left after the second record take seconds, far longer
# than the SIGINT takes to arrive. With five trials of ~0.1 s the last three could finish inside the
# poll interval and the sweep exit 0 before the signal was handled (CI, stop 36).
SLOW_SWEEP = """\
kind: design
num_samples: 20
include_thesis: false
max_concurrent_trials: 1
trials_per_task: 1
search:
  belt_share: {uniform: [0.3, 0.6]}
controllers: [redline]
tasks: [accel, ecoaccel, udds, hwfet]
"""
SLOW_SWEEP_TRIALS = 20


@pytest.mark.skipif(sys.platform == "win32", reason="POSIX signals")
def test_interrupted_sweep_resumes_without_rerunning_finished_trials(tmp_path):
    cfg = _write(tmp_path, "slow.yml", SLOW_SWEEP)
    out = tmp_path / "out"
    argv = [*CVPST, "sweep", "--config", str(cfg), "--out", str(out), "--no-progress"]
    proc = subprocess.Popen(
        argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=default_sigint
    )
    deadline = time.time() + 240
    while time.time() < deadline and len(list((out / "trials").glob("*.json"))) < 2:
        time.sleep(0.02)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err[-3000:]
    assert "--resume" in err
    before = {p.name: p.read_bytes() for p in (out / "trials").glob("*.json")}
    assert 2 <= len(before) < SLOW_SWEEP_TRIALS
    assert not (out / "results.json").exists()
    done = subprocess.run([*argv, "--resume"], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-3000:]
    after = {p.name: p.read_bytes() for p in (out / "trials").glob("*.json")}
    assert len(after) == SLOW_SWEEP_TRIALS
    for name, data in before.items():  # a rerun would write a new pid and trial time
        assert after[name] == data
    assert len(json.loads((out / "results.json").read_text())) == SLOW_SWEEP_TRIALS


def test_an_address_without_a_cluster_is_one_error_and_writes_nothing(tmp_path, monkeypatch):
    monkeypatch.delenv("RAY_ADDRESS", raising=False)
    cfg = _write(tmp_path, "tiny.yml", TINY)
    out = tmp_path / "out"
    argv = ["sweep", "--config", str(cfg), "--out", str(out), "--address", "127.0.0.1:9"]  # nothing listens
    proc = subprocess.run([*CVPST, *argv], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2, proc.stderr[-2000:]
    assert "--address" in proc.stderr.strip().splitlines()[-1]
    assert not out.exists()


def test_without_ray_the_sweep_names_the_extra(tmp_path):
    hide = "import sys; sys.modules['ray'] = None; from cvpst_gym.cli import main; sys.exit(main())"
    cfg = _write(tmp_path, "tiny.yml", TINY)
    argv = ["sweep", "--config", str(cfg), "--out", str(tmp_path / "o")]
    proc = subprocess.run([sys.executable, "-c", hide, *argv], capture_output=True, text=True)
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines() == [
        "cvpst sweep: error: cvpst sweep needs Ray Tune: pip install 'cvpst-gym[ray]' "
        "(module 'ray' is missing)"
    ]
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize(
    ("algo", "hyper"), [("ppo", {"n_steps": 64, "batch_size": 64}), ("sac", {"learning_starts": 100})]
)
def test_a_training_trial_is_a_cvpst_train_run_scored_on_the_nominal_episode(tmp_path, algo, hyper):
    from agents.sweep.train_trial import run_train_trial

    text = "kind: train\nenv: cvpst_gym/Accel-v0\nseeds: [3]\ntimesteps: 256\nn_envs: 2\n"
    cfg = _write(tmp_path, "t.yml", text + f"algos: {{{algo}: {{config: {algo}.yml}}}}\n")
    [trial] = load_sweep(cfg).trials
    trial["hyperparameters"] = hyper
    rec = run_train_trial(trial, tmp_path / "sweep", 7)
    assert rec["status"] == "ok"
    run = Path(rec["run_dir"])
    assert (run / "best_model.zip").exists() and (tmp_path / "sweep" / "runs" / "00007.yml").exists()
    resolved = (run / "config.yml").read_text()
    assert f"algo: {algo}" in resolved and "seed: 3" in resolved
    m = rec["metrics"]
    assert m["timesteps_done"] >= 256 and math.isfinite(m["fuel_g"]) and m["fuel_g"] > 0


def test_a_training_trial_on_the_drive_cycle_is_scored_on_its_selection_cycle(tmp_path):
    # Cycle-v0 has no time to target: the trial drives the EvalCallback's cycle (here a 20 s window
    # of UDDS, so no whole-cycle optimum applies) and reports fuel and tracking.
    from agents.sweep.report import _train_summary
    from agents.sweep.train_trial import CYCLE_TRIAL_KEYS, run_train_trial

    algo = _write(tmp_path, "a.yml", (
        "agents:\n  cvpst_gym/Cycle-v0:\n    eval_env_kwargs: {cycle: udds, window_s: 20.0}\n"
        "cvpst_gym/Cycle-v0:\n  policy: MlpPolicy\n  n_steps: 64\n  batch_size: 64\n"
        "  env_kwargs: {cycle: udds, window_s: 20.0}\n"
    ))  # fmt: skip
    text = "kind: train\nenv: cvpst_gym/Cycle-v0\nseeds: [3]\ntimesteps: 128\nn_envs: 2\n"
    cfg = _write(tmp_path, "t.yml", text + f"algos: {{ppo: {{config: {algo}}}}}\n")
    [trial] = load_sweep(cfg).trials
    rec = run_train_trial(trial, tmp_path / "sweep", 0)
    assert rec["status"] == "ok", rec
    m = rec["metrics"]
    assert set(CYCLE_TRIAL_KEYS) <= set(m) and m["fraction_of_optimum"] is None
    assert m["fuel_g"] > 0 and 0.0 <= m["time_in_band"] <= 1.0 and math.isfinite(m["tracking_rms_kmh"])
    summary = _train_summary([{**rec, "index": 0, "config": trial}])
    assert summary["ppo"]["n"] == 1 and summary["ppo"]["fuel_l_per_100km_mean"] == m["fuel_l_per_100km"]


def test_a_resumed_task_keeps_the_finished_records_it_finds_and_reruns_the_others(tmp_path, monkeypatch):
    """After a kill -9 Tune re-runs unfinished tasks; their trials with ok or rejected records do not run."""
    from agents.sweep import tune_runner as tr
    from cvpst_gym import strict_json

    raw = {"kind": "design", "num_samples": 0, "designs": [{"name": "x", "rt_max": 2.0, "rt_min": 2.4}],
           "include_thesis": False, "controllers": ["redline"]}  # fmt: skip
    trial = design_trials(raw, Path("x.yml"))[0]
    first = tr.run_task([trial], tmp_path, [0])[0]
    assert first["status"] == "rejected" and tr.REUSED not in first
    path = tr.record_path(tmp_path, 0)
    path.parent.mkdir(parents=True)
    path.write_text(strict_json.dumps({"index": 0, "config": trial, **first}))  # as TrialRecords writes it

    def must_not_run(*args):
        raise AssertionError("a finished trial ran again")

    monkeypatch.setattr(tr, "run_trial", must_not_run)
    again = tr.run_task([trial], tmp_path, [0])[0]
    assert again.pop(tr.REUSED) is True and again == first
    other = dict(trial, controller="ool")  # another config at that index: the record is not its own
    assert tr.run_task([other], tmp_path, [0])[0]["status"] == "error"  # so it ran (must_not_run raised)
    path.write_text(strict_json.dumps({"index": 0, "config": trial, "status": "error", "reason": "x"}))
    assert tr.run_task([trial], tmp_path, [0])[0]["status"] == "error"  # an errored trial runs again
    assert "AssertionError" in tr.run_task([trial], tmp_path, [0])[0]["reason"]
