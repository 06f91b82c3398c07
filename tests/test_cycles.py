"""Drive cycles: the shipped traces against their published totals, and the loaders' validation."""

from __future__ import annotations

import numpy as np
import pytest

from cvpst_gym.cycles import CYCLES, DATA_DIR, cycle_from_arrays, cycle_from_csv, load_cycle

MILE = 1.609344  # km

# Published totals (PROVENANCE.md). The EPA gives miles to two decimals (±0.005 mi = ±8 m) and
# GTR No. 15 gives km to two decimals (±5 m): the trace integral must fall inside that rounding.
PUBLISHED = {
    # name: (distance km, rounding half-width km, duration s, samples, top speed km/h)
    "udds": (7.45 * MILE, 0.005 * MILE, 1369.0, 1370, 91.25),
    "hwfet": (10.26 * MILE, 0.005 * MILE, 765.0, 766, 96.40),
    "us06": (8.01 * MILE, 0.005 * MILE, 600.0, 601, 129.23),
    "wltc_3b": (23.27, 0.005, 1800.0, 1801, 131.3),
}


@pytest.mark.parametrize("name", sorted(CYCLES))
def test_shipped_cycle_totals(name):
    dist, tol, duration, samples, vmax = PUBLISHED[name]
    c = load_cycle(name)
    assert c.name == name
    assert c.time.size == samples and c.duration == duration
    assert np.all(np.diff(c.time) == 1.0)  # 1 Hz
    assert c.speed[0] == 0.0 and c.speed[-1] == 0.0
    assert abs(c.distance / 1000.0 - dist) <= tol, (c.distance, dist)
    assert c.max_speed * 3.6 == pytest.approx(vmax, abs=0.01)


def test_brief_figures():
    """The issue's figures: UDDS 11.99 km, HWFET 16.51 km, US06 12.89 km, WLTC 3b 23.27 km."""
    got = {n: round(load_cycle(n).distance / 1000.0, 2) for n in CYCLES}
    assert got == {"udds": 11.99, "hwfet": 16.51, "us06": 12.89, "wltc_3b": 23.27}


def test_data_files_are_clean_and_documented():
    for f in CYCLES.values():
        raw = (DATA_DIR / f).read_bytes()
        assert not raw.startswith(b"\xef\xbb\xbf") and b"\r" not in raw
        assert raw.startswith(b"time_s,speed_mps\n")
    text = (DATA_DIR / "PROVENANCE.md").read_text()
    for word in ("40 CFR", "GTR No. 15", "1 Hz", "m/s", "FASTSim 2.1.5"):
        assert word in text


def test_interpolation_and_window():
    c = load_cycle("udds")
    assert c.speed_at(20.5) == pytest.approx(0.5 * (c.speed[20] + c.speed[21]))
    assert c.speed_at(-5.0) == 0.0 and c.speed_at(1e5) == 0.0
    w = c.window(100.5, 50.0)
    assert w.time[0] == 0.0 and w.duration == pytest.approx(50.0)
    assert w.speed_at(10.0) == pytest.approx(c.speed_at(110.5))
    whole = c.window(0.0, c.duration)
    assert whole.distance == pytest.approx(c.distance)
    with pytest.raises(ValueError, match="window length"):
        c.window(1300.0, 100.0)
    with pytest.raises(ValueError, match="window start"):
        c.window(-1.0, 10.0)


def test_arrays_and_units():
    c = cycle_from_arrays([0, 10, 20], [0, 36, 0], name="tri", speed_unit="km/h")
    assert c.distance == pytest.approx(100.0)
    m = cycle_from_arrays([0, 1], [0, 1], speed_unit="mph")
    assert m.speed[1] == 0.44704
    with pytest.raises(ValueError, match="speed_unit must be one of"):
        cycle_from_arrays([0, 1], [0, 1], speed_unit="knots")


@pytest.mark.parametrize(
    "time, speed, match",
    [
        ([0, 1, 1], [0, 1, 2], r"time must be strictly increasing, got time=1.0 after 1.0 at sample 2"),
        ([0, 2, 1], [0, 1, 2], "strictly increasing"),
        ([0, np.nan], [0, 1], "time must be finite"),
        ([0, 1], [0, -0.5], r"speed must be finite and >= 0, got speed=-0.5 at sample 1"),
        ([0, 1], [0, np.inf], "speed must be finite"),
        ([0], [0], "at least 2 samples"),
        ([0, 1, 2], [0, 1], "same length"),
    ],
)
def test_array_validation(time, speed, match):
    with pytest.raises(ValueError, match=match):
        cycle_from_arrays(time, speed)


def test_csv_with_header_units_and_comments(tmp_path):
    p = tmp_path / "mine.csv"
    p.write_text("# my commute\nt,v_kmh,grade\n0,0,0\n1,3.6,0\n2,7.2,0\n3,0,0\n", encoding="utf-8-sig")
    c = cycle_from_csv(p, speed_unit="km/h", time_column="t", speed_column="v_kmh")
    assert c.name == "mine" and c.speed[2] == pytest.approx(2.0)
    assert load_cycle(p).speed[2] == pytest.approx(7.2)  # by path: m/s, first two columns


@pytest.mark.parametrize(
    "text, match",
    [
        (
            "t,v\n0,0\n1,1\n1,2\n",
            r"mine.csv: time must be strictly increasing, got time=1.0 after 1.0 at line 4",
        ),
        ("t,v\n0,0\n1,-3\n", r"mine.csv: speed must be finite and >= 0, got speed=-3.0 at line 3"),
        ("t,v\n0,0\n1,fast\n", r"mine.csv: speed must be a number, got 'fast' at line 3"),
        ("t,v\n0,0\n1\n", "line 3 has no speed column"),
        ("t,v\n", "at least 2 samples"),
        ("", "no data rows"),
    ],
)
def test_csv_validation_names_file_line_value_rule(tmp_path, text, match):
    p = tmp_path / "mine.csv"
    p.write_text(text)
    with pytest.raises(ValueError, match=match):
        cycle_from_csv(p)


def test_unknown_cycle_and_column(tmp_path):
    with pytest.raises(ValueError, match="cycle must be one of"):
        load_cycle("nedc")
    with pytest.raises(ValueError, match="no such cycle file"):
        load_cycle(tmp_path / "missing.csv")
    p = tmp_path / "c.csv"
    p.write_text("a,b\n0,0\n1,1\n")
    with pytest.raises(ValueError, match="speed_column='v' is not a column"):
        cycle_from_csv(p, speed_column="v")
