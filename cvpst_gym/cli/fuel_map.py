"""``cvpst fuel-map``: draw the engine map (BSFC contours, WOT curve, best-efficiency line).

The engine comes from a YAML file: a component file like the shipped ``engine.yml``, or a composed
powertrain file whose ``engine:`` section is used (default: the shipped ``engine.yml``). A shipped
config is named without a folder (``--engine thesis_vehicle.yml``). Units at the
command line: rpm, N·m, kW, g/kWh. ``--out`` is the PNG's file name (ending in ``.png``; a folder
is refused rather than guessed into); files are written to a temporary name and renamed into place.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from cvpst_gym import atomic, config
from cvpst_gym.cli import checks

MAX_DPI = 600
"""Largest ``--dpi`` (the map at 600 dpi is ~40 MB of pixels)."""
_POWERTRAIN_KEYS = {"vehicle", "engine", "cvpst", "gearbox", "transmission", "launch"}


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Register ``cvpst fuel-map`` and its options on the top-level sub-parsers."""
    p = subparsers.add_parser(
        "fuel-map",
        help="draw the engine's BSFC map, WOT curve and best-efficiency line",
        description=(
            "Draw the engine map: BSFC contours (g/kWh) over engine speed × brake torque below "
            "the WOT curve, the WOT curve, the best-efficiency operating line and constant-power "
            "hyperbolas; print where the minimum BSFC is."
        ),
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    p.add_argument(
        "--engine",
        type=Path,
        default=None,
        metavar="FILE",
        help="engine YAML (component file, or a powertrain file with an engine: section), a file or "
        "a shipped config by name; default: the shipped engine.yml",
    )
    p.add_argument("--out", type=Path, default=Path("bsfc_map.png"), metavar="PNG", help="figure to write")
    p.add_argument("--csv", type=Path, default=None, metavar="FILE", help="also write the BSFC grid as CSV")
    p.add_argument("--dpi", type=int, default=150, help="resolution of the PNG")
    p.set_defaults(func=run)
    return p


def load_engine_file(path: Path | None):
    """The engine of a component file or of a composed powertrain file."""
    if path is None:
        return config.load_engine(config.configs_dir() / "engine.yml")
    data = config.read_yaml(path)
    if data.keys() & _POWERTRAIN_KEYS:
        return config.load_powertrain(path).engine
    return config.load_engine(path)


def run(args: argparse.Namespace) -> int:
    """Draw the map, optionally write the CSV, print the minimum BSFC; return the exit code."""
    from cvpst_gym.plots.engine_map import bsfc_grid, minimum_bsfc, plot_engine_map, write_bsfc_csv

    checks.int_in_range("--dpi", args.dpi, 1, MAX_DPI)
    checks.output_file("--out", args.out, suffix=".png")
    if args.csv is not None:
        checks.output_file("--csv", args.csv)
    engine = load_engine_file(None if args.engine is None else checks.config_file("--engine", args.engine))
    grid = bsfc_grid(engine)
    best = minimum_bsfc(engine, grid)
    fig = plot_engine_map(engine, grid=grid)
    try:
        atomic.save_figure(fig, args.out, dpi=args.dpi)
        if args.csv is not None:
            with atomic.replace_path(args.csv) as tmp:
                write_bsfc_csv(grid, tmp)
    except OSError as exc:
        raise ValueError(f"cannot write {exc.filename}: {exc.strerror}") from None
    print(
        f"minimum BSFC {best.bsfc:.1f} g/kWh at {best.rpm:.0f} rpm, {best.torque:.1f} N·m "
        f"({100 * best.load:.0f} % of WOT torque, {best.power_kw:.1f} kW)"
    )
    print(f"wrote {args.out}" + (f" and {args.csv}" if args.csv is not None else ""))
    return 0
