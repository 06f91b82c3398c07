"""Seed statistics of agents.curves: IQM and the bootstrap interval by hand."""

from __future__ import annotations

import numpy as np
import pytest

from agents.curves import CHECKPOINT, bootstrap_ci, iqm, seed_statistics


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
