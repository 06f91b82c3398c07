"""The evaluate command on a tiny episode count."""

from __future__ import annotations

import json

import pytest

from cvpst_gym.cli import main


def test_evaluate_cli_tiny(tmp_path, capsys):
    md = tmp_path / "results.md"
    md.write_text("# Results\n\nkept text\n")
    rc = main(["evaluate", "--env", "cvpst_gym/Accel-v0", "--agents", "redline,thesis-bfe,ool",
               "--episodes", "1", "--random-episodes", "2", "--out", str(tmp_path / "ev"),
               "--results-md", str(md), "--no-progress"])  # fmt: skip
    assert rc == 0
    res = json.loads((tmp_path / "ev" / "results.json").read_text())
    nominal = res["sets"]["nominal"]["agents"]
    assert set(nominal) == {"redline", "thesis-bfe", "ool"}
    assert nominal["redline"]["summary"]["time_to_target_s"]["mean"] == pytest.approx(8.732, abs=2e-3)
    assert len(res["sets"]["randomized"]["agents"]["redline"]["episodes"]) == 2
    for png in ("trajectories.png", "operating_points.png"):
        assert (tmp_path / "ev" / png).stat().st_size > 10_000
    text = md.read_text()
    assert "kept text" in text and "| redline |" in text
    main(["evaluate", "--env", "cvpst_gym/Accel-v0", "--agents", "redline", "--episodes", "1",
          "--random-episodes", "0", "--results-md", str(md), "--no-progress", "--no-plots"])  # fmt: skip
    assert md.read_text().count("<!-- cvpst evaluate cvpst_gym/Accel-v0: begin -->") == 1
    assert "| thesis-bfe |" not in md.read_text()  # the section was replaced, not appended
    assert "| redline |" in capsys.readouterr().out


def test_two_models_of_one_file_name_are_two_rows(tmp_path):
    """``runs/a/final_model.zip`` and ``runs/b/final_model.zip`` used to share one label, one row."""
    import shutil
    from pathlib import Path

    from agents.load import agent_labels, parse_agents

    model = Path(__file__).resolve().parent.parent / "agents" / "models" / "ppo_accel.zip"
    for run in ("a", "b"):
        (tmp_path / run).mkdir()
        shutil.copy(model, tmp_path / run / "final_model.zip")
        shutil.copy(model.with_suffix(".json"), tmp_path / run / "final_model.json")
    a, b = (str(tmp_path / run / "final_model.zip") for run in ("a", "b"))
    parsed = parse_agents(f"redline,ppo:{a},ppo:{b},ppo:{a}")
    assert parsed == [("redline", None), ("ppo", a), ("ppo", b)]  # the same agent twice is one row
    assert agent_labels(parsed) == ["redline", "ppo (a/final_model.zip)", "ppo (b/final_model.zip)"]
    assert agent_labels([("ppo", a), ("sac", b)]) == ["ppo (final_model.zip)", "sac (final_model.zip)"]
    assert parse_agents("ppo:./m.zip,ppo:m.zip,ppo:x/../m.zip") == [("ppo", "m.zip")]  # one file, one row
    out = str(tmp_path / "ev")
    rc = main(["evaluate", "--env", "cvpst_gym/Accel-v0", "--agents", f"ppo:{a},ppo:{b}", "--episodes", "1",
               "--random-episodes", "0", "--out", out, "--no-progress", "--no-plots"])  # fmt: skip
    assert rc == 0
    rows = json.loads((tmp_path / "ev" / "results.json").read_text())["sets"]["nominal"]["agents"]
    assert set(rows) == {"ppo (a/final_model.zip)", "ppo (b/final_model.zip)"}


def test_evaluate_rejects_unknown_agent(capsys):
    assert main(["evaluate", "--env", "cvpst_gym/Accel-v0", "--agents", "bogus", "--no-progress"]) == 2
    assert "agent must be one of" in capsys.readouterr().err


def test_run_episodes_records_what_stepping_by_hand_records():
    """Episodes of different lengths in one vector env: the rows of EpisodeRecorder.add per step."""
    import gymnasium as gym
    import numpy as np

    from agents.evaluate import RANDOMIZE, make_agent, run_episodes
    from agents.metrics import TRACE_KEYS, EpisodeRecorder

    env_id, kwargs, n = "cvpst_gym/Accel-v0", {"randomize": RANDOMIZE}, 3
    recs = run_episodes(env_id, lambda p: make_agent("redline", None, p), n, 5, kwargs)
    venv = gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", **kwargs)
    agent = make_agent("redline", None, venv.unwrapped.params)
    obs, info = venv.reset(seed=5)
    hand = [EpisodeRecorder() for _ in range(n)]
    for i, r in enumerate(hand):
        r.add({k: v[i] for k, v in info.items()})
    done = np.zeros(n, dtype=bool)
    while not done.all():
        action, _ = agent.predict(obs, deterministic=True)
        obs, _, term, trunc, info = venv.step(action)
        for i in np.flatnonzero(~done):
            hand[i].add({k: v[i] for k, v in info.items()})
        done |= term | trunc
    assert len({r.n_steps for r in hand}) == n  # three different lengths
    for got, want in zip(recs, hand, strict=True):
        assert got.n_steps == want.n_steps
        g, w = got.trace(), want.trace()
        for k in TRACE_KEYS:
            np.testing.assert_array_equal(g[k], w[k], err_msg=k)
        np.testing.assert_equal(got.summary(), want.summary())


def test_episode_recorder_from_arrays_checks_its_input():
    import numpy as np

    from agents.metrics import EpisodeRecorder

    rec = EpisodeRecorder.from_arrays(
        {"time_s": np.arange(3.0), "speed_kmh": np.ones(3), "other": np.ones(5)}
    )
    assert rec.n_steps == 3 and "other" not in rec.arrays and np.isnan(rec.trace()["fuel_g"]).all()
    with pytest.raises(ValueError, match="one length"):
        EpisodeRecorder.from_arrays({"time_s": np.arange(3.0), "speed_kmh": np.ones(4)})
    with pytest.raises(ValueError, match="from_arrays"):
        rec.add({"time_s": 4.0})


def test_agents_of_one_figure_are_drawn_distinctly():
    """Up to 12 agents get 12 different (colour, line style) and (colour, marker) pairs."""
    from agents.plots import agent_style

    styles = [agent_style(k) for k in range(12)]
    assert len({(s["color"], s["ls"]) for s in styles}) == 12
    assert len({(s["color"], s["marker"]) for s in styles}) == 12
    assert [s["ls"] for s in styles[:6]] == ["-", "--"] * 3  # the first six as before


def test_cycle_table_says_the_optimum_is_missing_only_when_it_is():
    """Without an ``optimal`` row the fractions may still be defined (an optimum is shipped)."""
    from agents.report import CYCLE_KEYS, format_cycle_markdown

    def results(fraction: float) -> dict:
        summary = {k: {"mean": 1.0, "std": 0.0, "n": 1} for k in CYCLE_KEYS}
        summary["fraction_of_optimum"] = {"mean": fraction, "std": 0.0, "n": 1}
        agents = {"ppo (m.zip)": {"summary": summary, "episodes": []}}
        return {"env_id": "cvpst_gym/Cycle-v0", "seed": 0, "cycle_band_kmh": 2.0,
                "sets": {"udds": {"episodes": 1, "agents": agents}}}  # fmt: skip

    assert "No optimum is shipped" not in format_cycle_markdown(results(0.806))
    assert "No optimum is shipped" in format_cycle_markdown(results(float("nan")))
