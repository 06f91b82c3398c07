"""``cvpst simulate``: one acceleration run of the thesis car, summarised, optionally saved and plotted.

Transmissions: ``manual5`` (five-speed standard), ``automatic5`` (five-speed automatic, no torque
converter) and ``cvpst``. Schedules: ``tla`` (torque-limited, wide-open throttle) and ``bfea`` (best
fuel economy, the 82 → 148 N·m torque line). Each (transmission, schedule) pair is the schedule of a
table 6-4 row (:data:`SCHEDULE_ROWS`, via :func:`cvpst_gym.reproduce.schedule_for_row`), so this
command and ``cvpst reproduce`` run the same thing. Units at the command line: km/h and s.

The CSV and the PNGs are written only after the simulation succeeded; bad input exits with status
2 and one error line naming the option and its value, with nothing on stdout.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
from pathlib import Path

from cvpst_gym import atomic, schedules, strict_json
from cvpst_gym import reproduce as rp
from cvpst_gym.cli import checks
from cvpst_gym.config import load_powertrain
from cvpst_gym.ledger import ROWS as LEDGER_ROWS
from cvpst_gym.simulator import simulate
from cvpst_gym.units import kmh_to_ms
from cvpst_gym.variants import DEFAULT_VARIANT, VARIANTS, apply_variant

SCHEDULE_ROWS: dict[tuple[str, str], str] = {
    ("manual5", "tla"): "manual5_tla",
    ("automatic5", "tla"): "manual5_tla",  # same schedule: WOT, upshift at the redline
    ("manual5", "bfea"): "manual5_148",  # BFEA line, upshift at the redline (table 6-4 second block)
    ("automatic5", "bfea"): "automatic5_bfea",  # BFEA line, upshift at 2000 rpm (assumed)
    ("cvpst", "tla"): "cvpst_tla",
    ("cvpst", "bfea"): "cvpst_bfea",
}
"""(transmission, schedule) → the table 6-4 row whose schedule is used."""

_DT_MAX = 1.0


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Register ``cvpst simulate`` and its options on the top-level sub-parsers."""
    p = subparsers.add_parser(
        "simulate",
        help="simulate one acceleration run (five-speed or CVPST, TLA or BFEA)",
        description=(
            "Simulate one acceleration of the thesis car from standstill to --target-speed and "
            "print the times to 20 … 120 km/h, the events, distance, fuel and the energy ledger. "
            "--variant picks the model (default consistent); --launch and --inertia-model override it."
        ),
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    p.add_argument("--transmission", choices=("manual5", "automatic5", "cvpst"), required=True)
    p.add_argument("--schedule", choices=("tla", "bfea"), required=True)
    p.add_argument(
        "--variant",
        choices=VARIANTS,
        default=DEFAULT_VARIANT,
        help="model variant: consistent (clutch, inertias, grip, accessories) or thesis (the thesis's "
        "program: rigid launch, mass factor, no grip, no accessories); --launch/--inertia-model override it",
    )
    p.add_argument(
        "--launch",
        choices=("rigid", "clutch"),
        default=None,
        help="rigid (the thesis's program) or slipping clutch; default: the variant's",
    )
    p.add_argument(
        "--inertia-model",
        choices=("mass_factor", "inertias"),
        default=None,
        help="Gillespie mass factor (thesis) or explicit inertias; default: the variant's",
    )
    p.add_argument(
        "--vehicle",
        type=Path,
        default=None,
        metavar="FILE",
        help="composed powertrain YAML: a file, or a shipped config by name (default: thesis_vehicle.yml)",
    )
    p.add_argument(
        "--target-speed", type=float, default=120.0, metavar="KMH", help="stop at this speed, km/h"
    )
    p.add_argument(
        "--shift-time",
        type=float,
        default=0.0,
        metavar="S",
        help="torque interruption per shift, s (0 = the thesis's instantaneous shifts)",
    )
    p.add_argument("--dt", type=float, default=0.1, metavar="S", help="integration step, s")
    p.add_argument("--csv", type=Path, default=None, metavar="FILE", help="write the trajectory as CSV")
    p.add_argument("--plot", type=Path, default=None, metavar="DIR", help="write PNG figures of the run")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of the text summary")
    p.set_defaults(func=run)
    return p


def _check(args: argparse.Namespace) -> None:
    if not (math.isfinite(args.target_speed) and args.target_speed > 0):
        raise ValueError(
            f"--target-speed must be a finite speed > 0 km/h, got --target-speed={args.target_speed:g}"
        )
    if not (math.isfinite(args.dt) and 0 < args.dt <= _DT_MAX):
        raise ValueError(f"--dt must be in (0, {_DT_MAX:g}] s, got --dt={args.dt:g}")
    if not (math.isfinite(args.shift_time) and args.shift_time >= 0):
        raise ValueError(f"--shift-time must be a finite time >= 0 s, got --shift-time={args.shift_time:g}")
    if args.csv is not None:
        checks.output_file("--csv", args.csv)
    if args.plot is not None:
        checks.writable_folder("--plot", args.plot)


def _powertrain(args: argparse.Namespace):
    vehicle = None if args.vehicle is None else checks.config_file("--vehicle", args.vehicle)
    try:
        pt = load_powertrain(vehicle, transmission="cvpst" if args.transmission == "cvpst" else "step")
    except ValueError as exc:
        raise ValueError(f"--vehicle={args.vehicle}: {exc}") from None
    pt = apply_variant(pt, args.variant)
    if args.launch is not None:
        pt = dataclasses.replace(pt, launch=args.launch)
    if args.inertia_model is not None:
        pt = dataclasses.replace(
            pt, vehicle=dataclasses.replace(pt.vehicle, inertia_model=args.inertia_model)
        )
    return pt


def _schedule(args: argparse.Namespace):
    schedules.schedule_for(args.transmission, args.schedule, args.shift_time)  # validates the pair
    row = SCHEDULE_ROWS[(args.transmission, args.schedule)]
    return row, dataclasses.replace(rp.schedule_for_row(row), shift_time=args.shift_time)


def _fmt(t: float | None) -> str:
    return "—" if t is None else f"{t:.2f}"


def _text(result: dict) -> str:
    speeds = list(result["times_to_speed_s"])
    lines = [
        f"{result['transmission']} / {result['schedule']}: launch {result['launch']}, "
        f"inertia model {result['inertia_model']}, dt {result['dt_s']:g} s, "
        f"shift time {result['shift_time_s']:g} s",
        f"schedule of table 6-4 row {result['table_6_4_row']!r}",
        "",
        "times to speed (s):",
        "  " + " ".join(f"{'0–' + s:>8}" for s in speeds) + "  km/h",
        "  " + " ".join(f"{_fmt(t):>8}" for t in result["times_to_speed_s"].values()),
        "",
        "events:",
    ]
    lines += [f"  {e['time_s']:7.3f} s  {e['event']}" for e in result["events"]] or ["  (none)"]
    share = result["max_belt_power_share"]
    lines += [
        "",
        f"final speed {result['final_speed_kmh']:.2f} km/h at {result['final_time_s']:.2f} s, "
        f"distance {result['distance_m']:.1f} m",
        f"fuel {result['fuel_g']:.2f} g"
        + ("" if share is None else f", largest belt power share {100 * share:.1f} %"),
    ]
    ledger = result["energy_balance"]
    lines += ["", f"energy ledger (kJ): fuel {ledger['fuel_energy_j'] / 1e3:.1f}, engine work "
              f"{ledger['engine_work_j'] / 1e3:.1f} ="]  # fmt: skip
    lines += [f"  {k[:-2].replace('_', ' '):<20} {ledger[k] / 1e3:9.2f}" for k in LEDGER_ROWS]
    lines += [
        f"  {'residual':<20} {ledger['residual_j'] / 1e3:9.3f} ({100 * ledger['residual_fraction']:.4f} %)"
    ]
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    """Simulate, then print, and write the CSV and PNGs; return the exit code."""
    _check(args)
    pt = _powertrain(args)
    row, schedule = _schedule(args)
    tr = simulate(pt, schedule, target_speed=kmh_to_ms(args.target_speed), dt=args.dt)

    result = tr.summary()
    result["events"] = [{"time_s": float(e["time_s"]), "event": e["event"]} for e in result["events"]]
    result.update(
        transmission=args.transmission,
        schedule=args.schedule,
        table_6_4_row=row,
        target_speed_kmh=args.target_speed,
        shift_time_s=args.shift_time,
        vehicle=str(args.vehicle) if args.vehicle is not None else "thesis_vehicle.yml",  # shipped
    )
    reasons = {"times_to_speed_s": "null: speed not reached", "max_belt_power_share": "no CVPST"}
    text = strict_json.dumps(result, reasons, indent=None) if args.json else _text(result)

    figs = {}
    if args.plot is not None:
        from cvpst_gym.plots import figures

        name = f"{args.transmission}_{args.schedule}"
        title = f"{args.transmission}, {args.schedule}, {pt.launch} launch, {pt.vehicle.inertia_model}"
        figs[f"{name}_time.png"] = figures.fig_run_time_histories(
            tr, pt.vehicle.final_drive_ratio, title, label=name.replace("_", " ")
        )
        figs[f"{name}_engine_speed.png"] = figures.fig_run_engine_speed_chart(
            tr, pt, title, label=name.replace("_", " ")
        )

    written = []
    try:
        if args.csv is not None:
            with atomic.replace_path(args.csv) as tmp:
                tr.to_csv(tmp)
            written.append(args.csv)
        if figs:
            args.plot.mkdir(parents=True, exist_ok=True)
            for fname, fig in figs.items():
                figures.save_png(fig, args.plot / fname, dpi=100)
                written.append(args.plot / fname)
    except OSError as exc:
        raise ValueError(f"cannot write {exc.filename}: {exc.strerror}") from None

    print(text)
    if not args.json and written:
        print("\nwrote: " + ", ".join(str(p) for p in written))
    return 0
