"""``cvpst simulate``: JSON summary, text summary, CSV and PNG output, and refusal of bad input."""

from __future__ import annotations

import csv
import json
import math

import pytest

from cvpst_gym import cli
from cvpst_gym import reproduce as rp
from cvpst_gym.cli.simulate import SCHEDULE_ROWS
from cvpst_gym.config import configs_dir
from cvpst_gym.ledger import ROWS as LEDGER_ROWS

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
SPEED_KEYS = ["20", "40", "60", "80", "100", "120"]


def _json(capsys, *argv: str) -> dict:
    assert cli.main(["simulate", *argv, "--json"]) == 0
    out = capsys.readouterr().out
    assert out.count("\n") == 1  # exactly one JSON object on one line
    return json.loads(out)


def test_json_has_the_summary_keys_and_the_thesis_five_speed_times(capsys):
    r = _json(
        capsys,
        "--transmission",
        "manual5",
        "--schedule",
        "tla",
        "--launch",
        "rigid",
        "--inertia-model",
        "mass_factor",
    )
    assert list(r["times_to_speed_s"]) == SPEED_KEYS
    for key in (
        "final_speed_kmh",
        "distance_m",
        "fuel_g",
        "max_belt_power_share",
        "launch",
        "inertia_model",
        "schedule",
        "events",
    ):
        assert key in r
    assert r["launch"] == "rigid" and r["inertia_model"] == "mass_factor" and r["schedule"] == "tla"
    assert r["max_belt_power_share"] is None  # no belt in the five-speed
    assert r["final_speed_kmh"] == pytest.approx(120.0, abs=1e-6)
    assert r["times_to_speed_s"]["100"] == pytest.approx(9.7, abs=0.1)  # table 6-4
    assert r["distance_m"] > 0 and r["fuel_g"] > 0


def test_target_speed_50_gives_nulls_above_50(capsys):
    r = _json(capsys, "--transmission", "cvpst", "--schedule", "bfea", "--target-speed", "50")
    t = r["times_to_speed_s"]
    assert t["20"] is not None and t["40"] is not None and t["20"] < t["40"]
    assert [t[k] for k in ("60", "80", "100", "120")] == [None] * 4
    assert r["final_speed_kmh"] == pytest.approx(50.0, abs=1e-6)
    assert 0.4 < r["max_belt_power_share"] < 1.0


def test_defaults_come_from_the_vehicle_file(capsys):
    r = _json(capsys, "--transmission", "cvpst", "--schedule", "tla", "--target-speed", "30")
    assert r["launch"] == "clutch" and r["inertia_model"] == "inertias"  # configs/thesis_vehicle.yml


@pytest.mark.parametrize("transmission", ["manual5", "automatic5", "cvpst"])
@pytest.mark.parametrize("schedule", ["tla", "bfea"])
def test_json_carries_a_closed_energy_balance(capsys, transmission, schedule):
    r = _json(capsys, "--transmission", transmission, "--schedule", schedule)
    e = r["energy_balance"]
    for key in ("fuel_energy_j", "engine_work_j", "residual_j", *LEDGER_ROWS):
        assert math.isfinite(e[key]), key
    assert abs(e["residual_j"]) <= 1e-3 * e["engine_work_j"]
    assert e["engine_work_j"] > 1e5 and e["fuel_energy_j"] > e["engine_work_j"]


def test_variant_thesis_is_the_thesis_program(capsys):
    r = _json(capsys, "--transmission", "manual5", "--schedule", "tla", "--variant", "thesis")
    assert r["launch"] == "rigid" and r["inertia_model"] == "mass_factor"
    want = rp.run_row(rp.variant(rp.thesis_car(), "thesis"), "manual5_tla").times_to_speed()
    assert r["times_to_speed_s"] == pytest.approx(want)


def test_cli_runs_the_same_schedules_as_the_reproduction(capsys):
    """'automatic5 bfea' is table 6-4's automatic row, 'manual5 bfea' its 148 N·m five-speed row."""
    pt = rp.variant(rp.thesis_car(), "thesis")
    for (transmission, schedule), row in SCHEDULE_ROWS.items():
        if row not in ("automatic5_bfea", "manual5_148"):
            continue
        r = _json(
            capsys,
            "--transmission",
            transmission,
            "--schedule",
            schedule,
            "--variant",
            "thesis",
        )
        want = rp.run_row(pt, row).times_to_speed()
        assert r["times_to_speed_s"] == pytest.approx(want)


def test_text_summary_csv_and_plots(tmp_path, capsys):
    table, plots = tmp_path / "run.csv", tmp_path / "plots"
    argv = [
        "simulate",
        "--transmission",
        "automatic5",
        "--schedule",
        "bfea",
        "--csv",
        str(table),
        "--plot",
        str(plots),
        "--shift-time",
        "0.2",
    ]
    assert cli.main(argv) == 0
    out = capsys.readouterr().out
    assert "times to speed" in out and "events:" in out and "fuel" in out and "gear 2" in out
    rows = list(csv.reader(table.open(encoding="utf-8")))
    assert rows[0][:3] == ["time [s]", "speed [km/h]", "acceleration [m/s2]"]
    assert len(rows) > 50 and float(rows[-1][1]) == pytest.approx(120.0, abs=1e-3)
    pngs = sorted(plots.glob("*.png"))
    assert len(pngs) == 2
    for p in pngs:
        data = p.read_bytes()
        assert data[:8] == PNG_MAGIC and len(data) > 15_000


@pytest.mark.parametrize(
    ("option", "value", "field"),
    [
        ("--target-speed", "-5", "--target-speed=-5"),
        ("--target-speed", "0", "--target-speed=0"),
        ("--dt", "0", "--dt=0"),
        ("--dt", "-0.1", "--dt=-0.1"),
        ("--dt", "nan", "--dt=nan"),
        ("--shift-time", "-1", "--shift-time=-1"),
        ("--vehicle", "missing.yml", "missing.yml (no such file)"),
    ],
)
def test_bad_input_exits_2_names_the_option_and_writes_nothing(tmp_path, capsys, option, value, field):
    if option == "--vehicle":
        value = str(tmp_path / value)
    table, plots = tmp_path / "run.csv", tmp_path / "plots"
    argv = [
        "simulate",
        "--transmission",
        "cvpst",
        "--schedule",
        "tla",
        option,
        value,
        "--csv",
        str(table),
        "--plot",
        str(plots),
    ]
    assert cli.main(argv) == 2
    cap = capsys.readouterr()
    assert cap.out == ""
    assert cap.err.startswith("cvpst simulate: error:") and cap.err.count("\n") == 1
    assert option in cap.err and field in cap.err
    assert not table.exists() and not plots.exists()


def test_bad_vehicle_contents_name_the_option(tmp_path, capsys):
    bad = tmp_path / "car.yml"
    bad.write_text(f"vehicle: {{from: {configs_dir() / 'vehicle.yml'}, mass: -5}}\n", encoding="utf-8")
    assert (
        cli.main(["simulate", "--transmission", "manual5", "--schedule", "tla", "--vehicle", str(bad)]) == 2
    )
    cap = capsys.readouterr()
    assert cap.out == "" and "--vehicle" in cap.err and "mass" in cap.err
