"""``cvpst reproduce``: tables and figures written, the thesis's numbers printed, and the results.

The physics claims checked here: the "thesis" variant (the thesis's program) reproduces the
five-speed column of table 6-4 within ±0.15 s at every speed, and in both variants the CVPST's
torque-limited run beats the five-speed at 60 km/h and above.
"""

from __future__ import annotations

import json

import pytest

from cvpst_gym import cli
from cvpst_gym import reproduce as rp
from cvpst_gym.thesis_data import TABLE_6_4, TABLE_6_4_SPEEDS_KMH

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
FIGURES = (
    "fig_5_2_cvpst_efficiency.png",
    "fig_6_4_engine_speed_five_speed.png",
    "fig_6_9_five_speed_tla.png",
    "fig_6_13_automatic_bfea.png",
    "fig_6_17_engine_speed_cvpst.png",
    "fig_6_19_cvpst_ratios_tla.png",
    "fig_6_20_cvpst_tla.png",
    "fig_6_21_cvpst_ratios_bfea.png",
    "fig_6_22_cvpst_bfea.png",
    "fig_6_23_power_split.png",
    "engine_map_operating_points.png",
)


@pytest.fixture(scope="module")
def reproduction() -> rp.Reproduction:
    return rp.reproduce()


def test_reproduce_writes_tables_and_figures_and_prints_the_thesis_numbers(tmp_path, capsys):
    out = tmp_path / "rep"
    assert cli.main(["reproduce", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    for v in ("thesis", "consistent"):
        assert f"variant {v!r}" in printed
    assert (
        "rigid launch" in printed
        and "Gillespie mass factor" in printed
        and "slipping launch clutch" in printed
    )
    # every thesis number appears as "thesis / ours / diff" in its row
    for row, times in TABLE_6_4.items():
        for t in times:
            assert f"| {t:g} / " in printed, (row, t)
    md = (out / "table_6_4.md").read_text(encoding="utf-8")
    assert md.count("| standard 5-speed, torque-limited") == 2 and "## Variant `consistent`" in md
    data = json.loads((out / "table_6_4.json").read_text(encoding="utf-8"))
    assert set(data["variants"]) == {"thesis", "consistent"}
    cells = data["variants"]["thesis"]["table"][0]["cells"]
    assert [c["kmh"] for c in cells] == list(TABLE_6_4_SPEEDS_KMH)
    assert [c["thesis"] for c in cells] == list(TABLE_6_4["manual5_tla"])
    for name in FIGURES:
        blob = (out / name).read_bytes()
        assert blob[:8] == PNG_MAGIC, name
        assert 20_000 < len(blob) < 150_000, (name, len(blob))  # drawn, and small enough for docs/img
        assert f"  {out / name}" in printed
    assert "  " + str(out / "table_6_4.md") in printed


def test_reproduce_single_variant(tmp_path, capsys):
    out = tmp_path / "rep"
    assert cli.main(["reproduce", "--out", str(out), "--variant", "consistent", "--dpi", "40"]) == 0
    printed = capsys.readouterr().out
    assert "variant 'consistent'" in printed and "variant 'thesis'" not in printed
    data = json.loads((out / "table_6_4.json").read_text(encoding="utf-8"))
    assert set(data["variants"]) == {"consistent"}


def test_reproduce_refuses_a_file_as_out_folder(tmp_path, capsys):
    out = tmp_path / "not_a_dir"
    out.write_text("x", encoding="utf-8")
    assert cli.main(["reproduce", "--out", str(out)]) == 2
    cap = capsys.readouterr()
    assert cap.out == "" and "--out" in cap.err and str(out) in cap.err


def test_thesis_variant_five_speed_within_015_s_of_table_6_4(reproduction):
    ours = reproduction.runs["thesis"]["manual5_tla"].times_to_speed()
    for kmh, t_ref in zip(TABLE_6_4_SPEEDS_KMH, TABLE_6_4["manual5_tla"], strict=True):
        assert ours[f"{kmh}"] == pytest.approx(t_ref, abs=0.15), kmh


@pytest.mark.parametrize("variant", rp.VARIANTS)
def test_cvpst_tla_beats_the_five_speed_from_60_kmh(reproduction, variant):
    cvpst = reproduction.runs[variant]["cvpst_tla"].times_to_speed()
    five = reproduction.runs[variant]["manual5_tla"].times_to_speed()
    for kmh in (60, 80, 100, 120):
        assert cvpst[f"{kmh}"] < five[f"{kmh}"], (variant, kmh, cvpst[f"{kmh}"], five[f"{kmh}"])
