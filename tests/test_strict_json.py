"""Strict JSON everywhere: no NaN/Infinity in results.json, calibrate/simulate/design --json."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from cvpst_gym import cli, strict_json
from cvpst_gym.calibration import CalibrationResult


def _strict_loads(text: str):
    """json.loads that refuses NaN, Infinity and -Infinity (as JavaScript's JSON.parse does)."""

    def refuse(name: str):
        raise AssertionError(f"non-standard JSON constant {name}")

    return json.loads(text, parse_constant=refuse)


def test_non_finite_numbers_become_null_with_the_reason_beside_them():
    data = {"a": math.nan, "b": [1.0, math.inf, -np.inf], "c": np.float64("nan"), "d": np.int64(3)}
    out = _strict_loads(strict_json.dumps(data, {"a": "why a", "d": "never used"}))
    assert out == {"a": None, "a_reason": "why a", "b": [1.0, None, None], "c": None, "d": 3}


def test_arrays_tuples_and_numpy_scalars_are_plain_json():
    out = _strict_loads(strict_json.dumps({"x": np.array([1.5, np.nan]), "t": (1, 2), "f": np.float32(0.5)}))
    assert out == {"x": [1.5, None], "t": [1, 2], "f": 0.5}


def test_evaluate_results_json_is_strict_when_the_agent_misses_the_target(tmp_path):
    from agents.evaluate import evaluate

    # 180 km/h is beyond what the redline policy reaches within the 15 s episode.
    evaluate("cvpst_gym/Accel-v0", "redline", episodes=1, random_episodes=0, out=tmp_path / "ev",
             plots=False, progress=False, env_kwargs={"target_speed_kmh": 180.0})  # fmt: skip
    res = _strict_loads((tmp_path / "ev" / "results.json").read_text())
    agent = res["sets"]["nominal"]["agents"]["redline"]
    episode = agent["episodes"][0]
    assert episode["time_to_target_s"] is None
    assert episode["time_to_target_s_reason"] == "target speed not reached"
    assert episode["success"] == 0.0
    stat = agent["summary"]["time_to_target_s"]
    assert stat["mean"] is None and stat["n"] == 0 and "n = 0" in stat["mean_reason"]
    assert "time_to_target_s_reason" not in agent["summary"]  # reasons only beside a null


def test_calibrate_json_writes_null_for_an_unreached_speed(monkeypatch, capsys):
    from cvpst_gym.cli import calibrate as cal

    times = {"20": 1.0, "120": math.inf}
    fit = CalibrationResult(1.9, 0.9, "linear", times, {"20": 0.1, "120": math.inf})
    monkeypatch.setattr(cal, "calibrate", lambda pt: fit)
    monkeypatch.setattr(cal, "residuals", lambda pt: {"20": 0.2, "120": math.inf})
    assert cli.main(["calibrate", "--json"]) == 0
    out = _strict_loads(capsys.readouterr().out)
    assert out["fit"]["times_s"] == {"20": 1.0, "120": None}
    assert out["fit"]["times_s_reason"].startswith("null: the run did not reach")
    assert out["fit"]["rms_s"] is None and "rms_s_reason" in out["fit"]
    assert out["configured_car_residuals_s"]["120"] is None
    assert "configured_car_residuals_s_reason" in out


@pytest.mark.parametrize("argv", [[], ["--belt-torque", "unlimited"], ["--belt-share", "unlimited"]])
def test_design_json_is_strict(argv, capsys):
    assert cli.main(["design", *argv, "--json"]) == 0
    assert isinstance(_strict_loads(capsys.readouterr().out), dict)
