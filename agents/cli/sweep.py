"""``cvpst sweep``: design or training sweeps on Ray Tune (:mod:`agents.sweep`)."""

from __future__ import annotations

import argparse


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Register ``cvpst sweep``."""
    p = subparsers.add_parser(
        "sweep",
        help="design or training sweeps on Ray Tune (embedded here, or on a cluster with --address)",
        description=(
            "Run a sweep file's trials on Ray Tune: CVPST designs x controllers (kind: design), or "
            "algorithms x hyperparameters x seeds (kind: train). Without --address a local Ray "
            "starts on this machine's cores; --resume continues an interrupted sweep in --out."
        ),
    )
    p.add_argument(
        "--config",
        required=True,
        help="sweep YAML: a file, or a shipped one (sweep_design.yml, sweep_train.yml)",
    )
    p.add_argument(
        "--out", required=True, help="sweep folder: Tune's state, the trials' records, the reports"
    )
    p.add_argument(
        "--address", default=None, help="join a Ray cluster: auto or HOST:PORT (default: a local Ray)"
    )
    p.add_argument("--num-samples", type=int, default=None, help="override the file's num_samples")
    p.add_argument("--resume", action="store_true", help="continue the interrupted sweep in --out")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    """Sweep; print the summary line; return the exit code."""
    from agents.sweep.tune_runner import run_sweep

    records = run_sweep(
        args.config, args.out, address=args.address, num_samples=args.num_samples, resume=args.resume,
        progress=not args.no_progress,
    )  # fmt: skip
    ok = sum(r["status"] == "ok" for r in records)
    print(f"{len(records)} trials ({ok} ok, {len(records) - ok} rejected or failed); wrote {args.out}")
    return 0
