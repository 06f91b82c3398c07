"""Drive cycles: standard speed traces (UDDS, HWFET, US06, WLTC class 3b) and user cycles.

A :class:`DriveCycle` is a named speed trace, time in s and speed in m/s, interpolated linearly
between its samples. The shipped cycles live in ``cvpst_gym/data/cycles/`` (provenance, units and
sampling in ``PROVENANCE.md`` there); :func:`load_cycle` reads them by name or reads a user's CSV by
path, :func:`cycle_from_csv` reads a CSV with any speed unit, :func:`cycle_from_arrays` takes arrays.
Every entry point validates the trace (time strictly increasing and finite, speed finite and ≥ 0)
and raises ``ValueError`` naming the file, the row, the value and the rule.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from functools import cache
from pathlib import Path

import numpy as np

DATA_DIR = Path(__file__).parent / "data" / "cycles"
"""Directory of the shipped cycle files."""

CYCLES: dict[str, str] = {
    "udds": "udds.csv",
    "hwfet": "hwfet.csv",
    "us06": "us06.csv",
    "wltc_3b": "wltc_3b.csv",
}
"""Shipped cycles: name → file in :data:`DATA_DIR` (time_s, speed_mps at 1 Hz)."""

SPEED_UNITS: dict[str, float] = {"m/s": 1.0, "km/h": 1.0 / 3.6, "mph": 0.44704}
"""Speed units accepted by the loaders → factor to m/s (1 mph = 0.44704 m/s exactly)."""


@dataclass(frozen=True, slots=True, eq=False)
class DriveCycle:
    """A speed trace.

    Attributes:
        name: Name of the cycle (``"udds"``, a file stem, or the caller's).
        time: Sample times, s, strictly increasing (need not start at 0; a window starts at its
            start time).
        speed: Vehicle speed at each sample, m/s, finite and ≥ 0.
    """

    name: str
    time: np.ndarray
    speed: np.ndarray

    def __post_init__(self) -> None:
        """Freeze the arrays (read-only float64 copies) and validate them."""
        t = np.array(self.time, dtype=float).reshape(-1)
        v = np.array(self.speed, dtype=float).reshape(-1)
        _validate(t, v, f"cycle {self.name!r}")
        t.setflags(write=False)
        v.setflags(write=False)
        object.__setattr__(self, "time", t)
        object.__setattr__(self, "speed", v)

    @property
    def duration(self) -> float:
        """Length of the trace, s."""
        return float(self.time[-1] - self.time[0])

    @property
    def distance(self) -> float:
        """Distance driven by following the trace exactly, m (trapezoidal integral)."""
        return float(np.sum(0.5 * (self.speed[1:] + self.speed[:-1]) * np.diff(self.time)))

    @property
    def max_speed(self) -> float:
        """Largest speed of the trace, m/s."""
        return float(np.max(self.speed))

    def speed_at(self, t):
        """Speed (m/s) at time(s) ``t`` (s), linearly interpolated; held at the end values outside."""
        out = np.interp(t, self.time, self.speed)
        return float(out) if np.ndim(t) == 0 else out

    def window(self, start: float, length: float) -> DriveCycle:
        """The part of the trace from ``start`` to ``start + length`` (s), re-timed to start at 0.

        The end points are interpolated, so a window need not fall on samples.
        """
        t0, t1 = float(self.time[0]), float(self.time[-1])
        if not (math.isfinite(start) and t0 <= start < t1):
            raise ValueError(f"window start must be in [{t0:g}, {t1:g}) s, got start={start}")
        if not (math.isfinite(length) and 0.0 < length <= t1 - start + 1e-9):
            raise ValueError(
                f"window length must be in (0, {t1 - start:g}] s for start={start:g}, got length={length}"
            )
        end = min(start + length, t1)
        inner = (self.time > start) & (self.time < end)
        t = np.concatenate([[start], self.time[inner], [end]])
        return DriveCycle(f"{self.name}[{start:g}:{end:g}]", t - start, self.speed_at(t))


def _validate(t: np.ndarray, v: np.ndarray, where: str, rows: list[int] | None = None) -> None:
    """Check a trace; ``rows`` maps a sample index to the file's line number (None: the index)."""

    def row(i: int) -> str:
        return f"line {rows[i]}" if rows is not None else f"sample {i}"

    if t.shape != v.shape:
        raise ValueError(f"{where}: time and speed must have the same length, got {t.size} and {v.size}")
    if t.size < 2:
        raise ValueError(f"{where}: a cycle needs at least 2 samples, got {t.size}")
    bad = np.flatnonzero(~np.isfinite(t))
    if bad.size:
        i = int(bad[0])
        raise ValueError(f"{where}: time must be finite, got time={t[i]} at {row(i)}")
    bad = np.flatnonzero(~np.isfinite(v) | (v < 0))
    if bad.size:
        i = int(bad[0])
        raise ValueError(
            f"{where}: speed must be finite and >= 0, got speed={v[i]} at {row(i)} (time {t[i]} s)"
        )
    bad = np.flatnonzero(np.diff(t) <= 0)
    if bad.size:
        i = int(bad[0]) + 1
        raise ValueError(
            f"{where}: time must be strictly increasing, got time={t[i]} after {t[i - 1]} at {row(i)}"
        )


def cycle_from_arrays(time, speed, name: str = "custom", speed_unit: str = "m/s") -> DriveCycle:
    """A cycle from arrays of time (s) and speed (in ``speed_unit``: "m/s", "km/h" or "mph")."""
    factor = _unit(speed_unit)
    t = np.asarray(time, dtype=float).reshape(-1)
    v = np.asarray(speed, dtype=float).reshape(-1) * factor
    return DriveCycle(name, t, v)


def _unit(speed_unit: str) -> float:
    if speed_unit not in SPEED_UNITS:
        raise ValueError(f"speed_unit must be one of {sorted(SPEED_UNITS)}, got speed_unit={speed_unit!r}")
    return SPEED_UNITS[speed_unit]


def cycle_from_csv(
    path: str | Path,
    speed_unit: str = "m/s",
    time_column: int | str = 0,
    speed_column: int | str = 1,
    name: str | None = None,
) -> DriveCycle:
    """Read a cycle from a CSV file.

    Lines starting with ``#`` are comments. An optional header row (any non-numeric first row)
    names the columns, which may then be picked by name; otherwise by index.

    Args:
        path: The CSV file.
        speed_unit: Unit of the speed column: "m/s", "km/h" or "mph".
        time_column: Index or header name of the time column (seconds).
        speed_column: Index or header name of the speed column.
        name: Name of the cycle (default: the file's stem).
    """
    path = Path(path)
    factor = _unit(speed_unit)
    if not path.is_file():
        raise ValueError(f"{path}: no such cycle file")
    with path.open(newline="", encoding="utf-8-sig") as fh:
        rows = [(i + 1, r) for i, r in enumerate(csv.reader(fh)) if r and not r[0].lstrip().startswith("#")]
    if not rows:
        raise ValueError(f"{path}: the file has no data rows")
    header: list[str] | None = None
    try:
        [float(x) for x in rows[0][1][:2]]
    except ValueError:
        header = [h.strip() for h in rows[0][1]]
        rows = rows[1:]
    cols = []
    for what, col in (("time_column", time_column), ("speed_column", speed_column)):
        if isinstance(col, str):
            if header is None or col not in header:
                raise ValueError(f"{path}: {what}={col!r} is not a column of the header {header}")
            cols.append(header.index(col))
        else:
            cols.append(int(col))
    t, v = [], []
    for line, r in rows:
        vals = []
        for what, c in zip(("time", "speed"), cols, strict=True):
            if c >= len(r):
                raise ValueError(f"{path}: line {line} has no {what} column {c} (it has {len(r)} columns)")
            try:
                vals.append(float(r[c]))
            except ValueError:
                raise ValueError(f"{path}: {what} must be a number, got {r[c]!r} at line {line}") from None
        t.append(vals[0])
        v.append(vals[1] * factor)
    ta, va = np.array(t), np.array(v)
    _validate(ta, va, str(path), [line for line, _ in rows])
    return DriveCycle(name or path.stem, ta, va)


@cache
def _shipped(key: str) -> DriveCycle:
    """A shipped cycle, read once per process (every env build reads them); its arrays read-only."""
    cycle = cycle_from_csv(DATA_DIR / CYCLES[key], "m/s", "time_s", "speed_mps", name=key)
    cycle.time.flags.writeable = False
    cycle.speed.flags.writeable = False
    return cycle


def load_cycle(name_or_path: str | Path) -> DriveCycle:
    """A shipped cycle by name (:data:`CYCLES`) or a CSV file by path (time s, speed m/s).

    For a CSV in another unit use :func:`cycle_from_csv` with ``speed_unit``.
    """
    key = str(name_or_path)
    if key in CYCLES:
        return _shipped(key)
    path = Path(name_or_path)
    if path.suffix.lower() == ".csv" or path.exists():
        return cycle_from_csv(path)
    raise ValueError(f"cycle must be one of {sorted(CYCLES)} or a path to a CSV file, got {key!r}")
