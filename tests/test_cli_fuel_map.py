"""``cvpst fuel-map``: draws the engine map, writes the BSFC grid, refuses bad input with exit 2."""

from __future__ import annotations

import csv
import re
from pathlib import Path

import numpy as np
import pytest

from cvpst_gym import cli, config
from cvpst_gym.physics import engine as eng
from cvpst_gym.plots.engine_map import bsfc_grid, minimum_bsfc, plot_engine_map

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def test_fuel_map_writes_a_png_and_prints_the_minimum(tmp_path, capsys):
    out = tmp_path / "m.png"
    assert cli.main(["fuel-map", "--out", str(out)]) == 0
    data = out.read_bytes()
    assert data[:8] == PNG_MAGIC
    assert len(data) > 50_000  # contours, labels and legend, not an empty canvas
    printed = capsys.readouterr().out
    m = re.search(r"minimum BSFC ([\d.]+) g/kWh at (\d+) rpm, ([\d.]+) N·m \((\d+) % of WOT", printed)
    assert m, printed
    assert 240 <= float(m[1]) <= 270 and 1500 <= int(m[2]) <= 3000 and 60 <= int(m[4]) <= 90


def test_fuel_map_csv_is_the_bsfc_grid(tmp_path):
    out, table = tmp_path / "sub" / "m.png", tmp_path / "sub" / "bsfc.csv"
    assert cli.main(["fuel-map", "--out", str(out), "--csv", str(table)]) == 0
    rows = [r for r in csv.reader(table.open(encoding="utf-8")) if r and not r[0].startswith("#")]
    torques = [float(x) for x in rows[0][1:]]
    grid = bsfc_grid(eng.EngineParams())
    assert len(rows) - 1 == grid.rpm.size and len(torques) == grid.torque.size
    # spot check a cell against the engine model: 2000 rpm row, ~100 N·m column
    i = int(np.argmin(np.abs(grid.rpm - 2000)))
    j = int(np.argmin(np.abs(grid.torque - 100)))
    cell = float(rows[1 + i][1 + j])
    want = eng.bsfc(float(rows[1 + i][0]) * np.pi / 30, torques[j])
    assert cell == pytest.approx(want, abs=0.01)
    # empty above WOT
    assert rows[1][-1] == ""


def test_fuel_map_accepts_a_powertrain_file(tmp_path):
    assert cli.main(["fuel-map", "--engine", str(config.configs_dir() / "thesis_vehicle.yml"),
                     "--out", str(tmp_path / "m.png")]) == 0  # fmt: skip


@pytest.mark.parametrize("name", ["engine.yml", "thesis_vehicle", "configs/thesis_vehicle.yml"])
def test_fuel_map_reads_a_shipped_config_by_name_from_any_cwd(name, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # holds no config: the name can only mean the shipped file
    assert cli.main(["fuel-map", "--engine", name, "--out", "m.png"]) == 0
    assert (tmp_path / "m.png").is_file()


def test_fuel_map_prefers_an_existing_file_to_the_shipped_name(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "engine.yml").write_text("idle_speed_rpm: 4000\n", encoding="utf-8")
    assert cli.main(["fuel-map", "--engine", "engine.yml", "--out", "m.png"]) == 2
    assert "engine.yml: engine.idle_speed_rpm must be below" in capsys.readouterr().err


def test_bad_engine_path_exits_2_with_error_on_stderr(tmp_path, capsys):
    out = tmp_path / "m.png"
    code = cli.main(["fuel-map", "--engine", str(tmp_path / "missing.yml"), "--out", str(out)])
    assert code == 2
    err = capsys.readouterr()
    assert "cvpst fuel-map: error: --engine must be an existing file or a shipped config" in err.err
    assert "missing.yml (no such file)" in err.err
    assert err.out == ""
    assert not out.exists()


def test_bad_engine_value_exits_2_naming_file_and_field(tmp_path, capsys):
    bad = tmp_path / "engine.yml"
    bad.write_text("idle_speed_rpm: 4000\n", encoding="utf-8")
    assert cli.main(["fuel-map", "--engine", str(bad), "--out", str(tmp_path / "m.png")]) == 2
    assert f"{bad}: engine.idle_speed_rpm must be below engine.max_speed" in capsys.readouterr().err


def test_plot_engine_map_into_given_axes_with_operating_points():
    from matplotlib.figure import Figure

    fig = Figure()
    ax = fig.add_subplot()
    w = np.linspace(150, 350, 5)
    got = plot_engine_map(eng.EngineParams(), ax=ax, operating_points={"run": (w, 0.8 * eng.wot_torque(w))})
    assert got is fig
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert "run" in labels and "best-efficiency line" in labels
    assert ax.get_xlabel() == "Engine speed (rpm)" and ax.get_ylabel() == "Brake torque (N·m)"


def test_minimum_bsfc_matches_a_finer_search():
    p = eng.EngineParams()
    coarse = minimum_bsfc(p)
    fine = minimum_bsfc(p, bsfc_grid(p, 1001, 961))
    assert coarse.bsfc == pytest.approx(fine.bsfc, rel=1e-3)
    # the bowl is flat along speed (±30 rpm moves BSFC by ~0.02 g/kWh), so the reported point is
    # checked by what it burns, not by its rpm: the engine there is within 0.1 % of the minimum
    at_coarse = eng.bsfc(coarse.rpm * np.pi / 30, coarse.torque, p)
    assert at_coarse == pytest.approx(coarse.bsfc, rel=1e-12)
    assert at_coarse <= fine.bsfc * 1.001
    assert abs(coarse.load - fine.load) <= 0.02


def test_docs_image_exists():
    png = Path(__file__).resolve().parent.parent / "docs" / "img" / "bsfc_map.png"
    assert png.read_bytes()[:8] == PNG_MAGIC
