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
    assert nominal["redline"]["summary"]["time_to_target_s"]["mean"] == pytest.approx(8.128, abs=2e-3)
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


def test_evaluate_rejects_unknown_agent(capsys):
    assert main(["evaluate", "--env", "cvpst_gym/Accel-v0", "--agents", "bogus", "--no-progress"]) == 2
    assert "agent must be one of" in capsys.readouterr().err
