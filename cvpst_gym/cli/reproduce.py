"""``cvpst reproduce``: table 6-4 beside the thesis's numbers, and the thesis's figures redrawn.

Runs every row of table 6-4 (:mod:`cvpst_gym.reproduce`) in the chosen model variants, prints the
table with the thesis's time, ours and the difference in every cell, writes it as
``table_6_4.md`` and ``table_6_4.json``, and writes one PNG per thesis figure
(:mod:`cvpst_gym.plots.figures`). Everything is computed before anything is written, and the
folder is assembled beside ``--out`` and swapped in whole (:func:`cvpst_gym.atomic.output_dir`): a
killed run leaves the previous complete output or none. ``--out`` must be new, empty or an earlier
output of a cvpst command, since its whole content is replaced.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from cvpst_gym import atomic, strict_json
from cvpst_gym import reproduce as rp
from cvpst_gym.cli import checks
from cvpst_gym.config import configs_dir, load_cvpst
from cvpst_gym.simulator import THRESHOLDS_KMH
from cvpst_gym.thesis_data import APPENDIX_B_CVPST_TLA, TABLE_6_4, TABLE_6_4_LABELS

MODEL_DESCRIPTIONS = {
    "thesis": "thesis model: rigid launch (engine tied to the wheels from standstill) + Gillespie mass "
    "factor k = 1.04 + 0.0025 rtf², no grip limit, no accessories, as the thesis's program",
    "consistent": "consistent model: slipping launch clutch + explicit inertias with the ratio-change term "
    "+ tyre grip (traction control at μ N) + 300 W of accessories",
}
"""One line per variant: which launch and inertia model it uses."""

MAX_DPI = 600
"""Largest ``--dpi``: the biggest figure at 600 dpi is ~60 MB of pixels; 100000 dpi would need
terabytes."""

SHORT_LABELS = {
    "manual5_tla": "5-speed, TLA (WOT)",
    "cvpst_tla": "CVPST, TLA (WOT)",
    "manual5_148": "5-speed, 148 N·m line",
    "cvpst_bfea": "CVPST, BFEA",
    "automatic5_bfea": "automatic, BFEA (upshift 2000 rpm)",
}
"""Legend labels of the table 6-4 rows on the engine map."""


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Register ``cvpst reproduce`` and its options on the top-level sub-parsers."""
    p = subparsers.add_parser(
        "reproduce",
        help="reproduce table 6-4 and the thesis's figures",
        description=(
            "Run every row of the thesis's table 6-4 on the thesis car, print the thesis's times, "
            "ours and the difference in every cell, write the table (Markdown and JSON) and the "
            "thesis's figures (PNG) into --out."
        ),
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    p.add_argument("--out", type=Path, default=Path("out/reproduce"), metavar="DIR", help="output folder")
    p.add_argument(
        "--variant",
        choices=("thesis", "consistent", "both"),
        default="both",
        help="model variant(s): thesis = rigid launch + mass factor, no grip, no accessories; "
        "consistent = clutch + inertias + tyre grip + accessories",
    )
    p.add_argument("--dpi", type=int, default=100, help="resolution of the PNGs")
    p.set_defaults(func=run)
    return p


def table_markdown(rep: rp.Reproduction, variants: tuple[str, ...]) -> str:
    """The Markdown document: one table 6-4 per variant, with a header naming its model."""
    parts = [
        "# Table 6-4: acceleration times (s), thesis / ours / difference",
        "",
        "Every cell: the thesis's time / our time / ours − thesis, in seconds (— = not reached).",
    ]
    for v in variants:
        parts += ["", f"## Variant `{v}`", "", MODEL_DESCRIPTIONS[v] + ".", "", rp.format_table(rep, v)]
    return "\n".join(parts) + "\n"


def table_json(rep: rp.Reproduction, variants: tuple[str, ...]) -> dict:
    """JSON-able tables and run summaries per variant."""
    out: dict = {"speeds_kmh": list(THRESHOLDS_KMH), "thesis": {k: list(v) for k, v in TABLE_6_4.items()}}
    out["labels"] = dict(TABLE_6_4_LABELS)
    out["variants"] = {}
    for v in variants:
        summaries = {}
        for row, tr in rep.runs[v].items():
            s = tr.summary()
            s["events"] = [{"time_s": float(e["time_s"]), "event": e["event"]} for e in s["events"]]
            summaries[row] = s
        out["variants"][v] = {"model": MODEL_DESCRIPTIONS[v], "table": rep.table(v), "runs": summaries}
    return out


def build_figures(rep: rp.Reproduction, pt, variants: tuple[str, ...]) -> dict:
    """``{file name: Figure}`` for every thesis figure (nothing written)."""
    from cvpst_gym.plots import figures as f

    def runs(row: str) -> dict:
        return {v: rep.runs[v][row] for v in variants}

    table63 = load_cvpst(configs_dir() / "cvpst_table63.yml")
    order = ("automatic5_bfea", "manual5_148", "manual5_tla", "cvpst_bfea", "cvpst_tla")  # CVPST on top
    engine_runs = {SHORT_LABELS[row]: rep.runs[variants[0]][row] for row in order}
    return {
        "fig_5_2_cvpst_efficiency.png": f.fig_5_2_cvpst_efficiency(pt.cvpst),
        "fig_6_4_engine_speed_five_speed.png": f.fig_6_4_engine_speed_chart(runs("manual5_tla"), pt),
        "fig_6_9_five_speed_tla.png": f.fig_6_9_five_speed_tla(
            runs("manual5_tla"), pt, TABLE_6_4["manual5_tla"]
        ),
        "fig_6_13_automatic_bfea.png": f.fig_6_13_automatic_bfea(
            runs("automatic5_bfea"), TABLE_6_4["automatic5_bfea"]
        ),
        "fig_6_17_engine_speed_cvpst.png": f.fig_6_17_engine_speed_chart_cvpst(runs("cvpst_tla"), pt),
        "fig_6_19_cvpst_ratios_tla.png": f.fig_6_19_cvpst_ratios_tla(runs("cvpst_tla"), pt),
        "fig_6_20_cvpst_tla.png": f.fig_6_20_cvpst_tla(
            runs("cvpst_tla"), TABLE_6_4["cvpst_tla"], APPENDIX_B_CVPST_TLA
        ),
        "fig_6_21_cvpst_ratios_bfea.png": f.fig_6_21_cvpst_ratios_bfea(runs("cvpst_bfea"), pt),
        "fig_6_22_cvpst_bfea.png": f.fig_6_22_cvpst_bfea(runs("cvpst_bfea"), TABLE_6_4["cvpst_bfea"]),
        "fig_6_23_power_split.png": f.fig_6_23_power_split(
            {
                f"configured (rg {pt.cvpst.rg:g}, rcg {pt.cvpst.rcg:g})": pt.cvpst,
                f"table 6-3 set (rg {table63.rg:g}, rcg {table63.rcg:.3g})": table63,
            }
        ),
        "engine_map_operating_points.png": f.fig_engine_map_runs(
            pt.engine,
            engine_runs,
            title="Engine map (cf. thesis fig. 6-3, 6-11): table 6-4 runs' operating points, "
            f"{variants[0]} model",
        ),
    }


def run(args: argparse.Namespace) -> int:
    """Run the rows, print and write the tables and figures; return the exit code."""
    checks.int_in_range("--dpi", args.dpi, 1, MAX_DPI)
    checks.output_folder("--out", args.out)
    variants = ("thesis", "consistent") if args.variant == "both" else (args.variant,)
    pt = rp.thesis_car()
    rep = rp.Reproduction({v: {row: rp.run_row(rp.variant(pt, v), row) for row in rp.ROWS} for v in variants})
    md = table_markdown(rep, variants)
    js = strict_json.dumps(table_json(rep, variants), indent=2)
    figs = build_figures(rep, pt, variants)
    from cvpst_gym.plots.figures import save_png

    names = ["table_6_4.md", "table_6_4.json", *figs]
    try:
        with atomic.output_dir(args.out, "cvpst reproduce") as staging:
            (staging / "table_6_4.md").write_text(md, encoding="utf-8")
            (staging / "table_6_4.json").write_text(js + "\n", encoding="utf-8")
            for name, fig in figs.items():
                save_png(fig, staging / name, dpi=args.dpi)
    except OSError as exc:
        raise ValueError(f"--out {args.out}: cannot write {exc.filename}: {exc.strerror}") from None
    written = [args.out / name for name in names]

    for v in variants:
        print(f"Table 6-4, variant {v!r} ({MODEL_DESCRIPTIONS[v]})")
        print("cells: thesis / ours / ours − thesis, seconds")
        print(rp.format_table(rep, v))
        print()
    print("wrote:")
    for path in written:
        print(f"  {path}")
    return 0
