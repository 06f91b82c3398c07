"""``python -m agents.fuel_cut``: the closed-throttle steps of a drive cycle by speed."""

from __future__ import annotations

import math

import numpy as np
import pytest

from agents.fuel_cut import closed_throttle_by_speed, main
from agents.metrics import fuel_by_phase
from agents.runner import run_agent


def _trace(speed, throttle, fuel_step, gear, rc):
    n = len(speed)
    return {
        "speed_kmh": np.asarray(speed, dtype=float),
        "throttle": np.asarray(throttle, dtype=float),
        "fuel_g": np.concatenate([[0.0], np.cumsum(fuel_step[1:])]),
        "step_up_gear": np.asarray(gear, dtype=float),
        "variator_ratio": np.asarray(rc, dtype=float),
        "time_s": 0.1 * np.arange(n),
        "target_speed_kmh": np.asarray(speed, dtype=float),
    }


def test_steps_are_split_by_the_speed_at_their_end():
    # row 0 is the reset; rows 1-6 are the steps
    tr = _trace(
        speed=[40, 30, 20, 12, 8, 0, 50],
        throttle=[0, 0, 0, 0, 0, 0, 0.5],  # the last step has the throttle open
        fuel_step=np.array([0, 0.0, 0.02, 0.0, 0.015, 0.015, 0.3]),
        gear=[1, 1, 1, 0, 0, 0, 1],
        rc=[2.0, 2.1, 2.2, 1.0, 1.5, 2.5, 1.0],
    )
    low, mid, high = closed_throttle_by_speed(tr, (10, 25))
    assert (low["steps"], mid["steps"], high["steps"]) == (1, 2, 1)  # 8 km/h; 20 and 12; 30 (0: at rest)
    assert low["cut"] == 0.0 and low["fuel_g"] == pytest.approx(0.015) and low["first_gear"] == 1.0
    assert mid["cut"] == 0.5 and mid["first_gear"] == 0.5 and mid["variator_ratio"] == pytest.approx(1.6)
    assert mid["fuel_g"] == pytest.approx(0.02)
    assert high["cut"] == 1.0 and high["fuel_g"] == 0.0 and high["hi_kmh"] == math.inf
    # a speed on an edge belongs to the band above it: 10 km/h is 10-25, 25 km/h is >= 25
    edge = _trace(speed=[30, 25, 10], throttle=[0, 0, 0], fuel_step=np.array([0, 0.0, 0.01]), gear=[1, 1, 0],
                  rc=[2.0, 2.0, 1.0])  # fmt: skip
    assert [r["steps"] for r in closed_throttle_by_speed(edge, (10, 25))] == [0, 1, 1]
    empty = closed_throttle_by_speed(tr, (50, 60))[2]
    assert empty["steps"] == 0 and math.isnan(empty["cut"]) and empty["fuel_g"] == 0.0
    with pytest.raises(ValueError, match="edges must be increasing"):
        closed_throttle_by_speed(tr, (25, 10))


def test_the_bands_add_up_to_the_cut_share_evaluate_reports():
    recs, _ = run_agent(
        "cvpst_gym/Cycle-v0", "cycle-tracker", None, 1, 0, {"cycle": "udds", "window_s": 200.0}
    )
    tr = recs[0].trace()
    rows = closed_throttle_by_speed(tr)
    steps = sum(r["steps"] for r in rows)
    assert steps > 100
    fuel = np.diff(tr["fuel_g"])
    closed = (tr["throttle"][1:] <= 0.0) & (tr["speed_kmh"][1:] > 0.0)  # fuel_by_phase's steps
    assert steps == closed.sum()
    assert sum(r["fuel_g"] for r in rows) == pytest.approx(fuel[closed].sum(), rel=1e-12)
    cut = sum(r["cut"] * r["steps"] for r in rows if r["steps"]) / steps
    assert cut == pytest.approx(fuel_by_phase(tr)["closed_throttle_cut"], rel=1e-12)


def test_cli_prints_a_row_per_agent_and_band_and_refuses_bad_input(capsys, monkeypatch):
    assert main(["--agents", "cycle-tracker", "--cycle", "hwfet"]) == 0
    out = capsys.readouterr().out
    assert out.count("| cycle-tracker |") == 3 and "hwfet" in out
    driven = []
    monkeypatch.setattr("agents.fuel_cut.run_agent", lambda *a, **k: driven.append(a))
    cases = (
        (["--cycle", "udds,us06"], "--cycle="),
        (["--cycle", "foo"], "--cycle="),
        (["--edges", "25,x"], "--edges="),
        (["--edges", "25,10"], "--edges=[25.0, 10.0]"),
        (["--edges", "0"], "increasing"),
    )
    for argv, word in cases:
        assert main(["--agents", "cycle-tracker", *argv]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and word in err[0], err
    assert driven == []  # refused before any cycle is driven
