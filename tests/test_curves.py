"""Seed statistics of agents.curves: IQM and the bootstrap interval by hand."""

from __future__ import annotations

import numpy as np
import pytest

from agents import curves
from agents.curves import CHECKPOINT, bootstrap_ci, iqm, seed_statistics

ECO = "cvpst_gym/EcoAccel-v0"


def test_iqm_is_the_mean_of_the_middle_half():
    assert iqm(np.array([1.0, 2.0, 3.0, 4.0, 100.0])) == pytest.approx(3.0)  # 2, 3, 4
    assert iqm(np.array([5.0])) == 5.0 and iqm(np.array([1.0, 2.0, 9.0])) == 4.0  # n < 4: no trim
    assert np.isnan(iqm(np.array([])))


def test_bootstrap_interval_brackets_the_mean_and_shrinks_with_n():
    rng = np.random.default_rng(1)
    small, large = rng.normal(10, 1, 5), rng.normal(10, 1, 500)
    lo_s, hi_s = bootstrap_ci(small)
    lo_l, hi_l = bootstrap_ci(large)
    assert lo_s < small.mean() < hi_s and lo_l < large.mean() < hi_l
    assert hi_l - lo_l < hi_s - lo_s


def test_seed_statistics_drop_misses():
    s = seed_statistics([9.0, None, float("nan"), 11.0])
    assert s["n"] == 2 and s["mean"] == 10.0 and s["std"] == pytest.approx(np.sqrt(2.0))


def test_checkpoint_names():
    assert CHECKPOINT.match("ppo_150000_steps.zip")["steps"] == "150000"
    assert CHECKPOINT.match("td3_200_steps.zip")["algo"] == "td3"  # a digit in the prefix
    assert CHECKPOINT.match("ppo_vecnormalize_150000_steps.pkl") is None


def test_a_cycle_run_is_scored_on_the_cycle_it_was_selected_on(tmp_path):
    from agents.curves import selection_cycle

    (tmp_path / "config.yml").write_text("env_id: cvpst_gym/Cycle-v0\neval_env_kwargs: {cycle: hwfet}\n")
    assert selection_cycle(tmp_path) == "hwfet"
    (tmp_path / "config.yml").write_text("env_id: cvpst_gym/Cycle-v0\neval_env_kwargs: {}\n")
    assert selection_cycle(tmp_path) == "udds"


def test_from_json_rescores_stored_checkpoints_against_todays_optimum_and_draws_them(tmp_path):
    import json

    from agents.optimize.reference import fraction_of_optimum

    reached = {"steps": 200, "wall_s": 2.0, "time_to_target_s": 11.67, "fuel_g": 33.14, "success": 1.0,
               "violation_steps": 0.0, "time_in_band": None, "fraction_of_optimum": 1.5}  # fmt: skip
    missed = {**reached, "steps": 100, "time_to_target_s": None, "fuel_g": 20.0, "success": 0.0}
    old = {"env_id": ECO, "runs": [{"run": "runs/gone", "checkpoints": [missed, reached], "cycle": None}]}
    src = tmp_path / "old.json"
    src.write_text(json.dumps(old))
    out = tmp_path / "new"
    assert curves.main(["--env", ECO, "--from-json", str(src), "--out", str(out)]) == 0
    new = json.loads((out / "curves.json").read_text())
    rows = new["runs"][0]["checkpoints"]
    want = fraction_of_optimum("eco_accel", {"time_to_target_s": 11.67, "fuel_g": 33.14, "success": 1.0})
    assert rows[1]["fraction_of_optimum"] == want and 0.9 < want < 1.05  # not the stale 1.5
    assert rows[0]["fraction_of_optimum"] is None  # a miss has none
    assert new["final"]["fraction_of_optimum"]["values"] == [want]
    assert (out / "learning_curves.png").stat().st_size > 10_000
    for argv in (["--from-json", str(src), "runs/x"], [], ["--from-json", str(src)]):
        env = "cvpst_gym/Accel-v0" if argv == ["--from-json", str(src)] else ECO
        with pytest.raises(SystemExit) as exc:
            curves.main(["--env", env, *argv, "--out", str(tmp_path / "bad")])
        assert exc.value.code == 2
    assert not (tmp_path / "bad").exists()


@pytest.mark.parametrize(
    ("content", "match"),
    [
        ("[1, 2]", "an object with an env_id"),
        (f'{{"env_id": "{ECO}"}}', "runs must be a non-empty list"),
        (f'{{"env_id": "{ECO}", "runs": []}}', "runs must be a non-empty list"),
        (f'{{"env_id": "{ECO}", "runs": [{{"run": "r"}}]}}', "non-empty list of checkpoints"),
        (
            f'{{"env_id": "{ECO}", "runs": [{{"run": "r", "checkpoints": [{{"steps": 1}}]}}]}}',
            "steps and wall_s",
        ),
        (
            f'{{"env_id": "{ECO}", "runs": [{{"run": "r", "checkpoints": [{{"steps": 1, "wall_s": 0, '
            f'"fuel_g": "abc"}}]}}]}}',
            "fuel_g must be a number or null, got 'abc'",
        ),
        ("{not json", "must be a readable curves.json"),
    ],
)
def test_from_json_refuses_a_file_that_is_not_a_curves_json_and_writes_nothing(
    content, match, tmp_path, capsys
):
    src = tmp_path / "c.json"
    src.write_text(content)
    with pytest.raises(SystemExit) as exc:
        curves.main(["--env", ECO, "--from-json", str(src), "--out", str(tmp_path / "out")])
    assert exc.value.code == 2 and match in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def test_a_run_without_checkpoints_is_one_error_and_writes_nothing(tmp_path, capsys):
    run = tmp_path / "run"
    (run / "checkpoints").mkdir(parents=True)  # a run shorter than its --checkpoint-freq
    with pytest.raises(SystemExit) as exc:
        curves.main([str(run), "--env", ECO, "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err.strip().splitlines()
    assert exc.value.code == 2 and f"run {run} has no checkpoints" in err[-1]
    assert "--checkpoint-freq" in err[-1]
    assert not (tmp_path / "out").exists()
