"""``cvpst evaluate``: agents on the same episodes or drive cycles, tables, plots (:mod:`agents.evaluate`)."""

from __future__ import annotations

import argparse


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Register ``cvpst evaluate``."""
    from agents.evaluate import add_arguments

    p = subparsers.add_parser(
        "evaluate",
        help="evaluate baselines and trained agents on the same episodes (or whole drive cycles)",
        description=(
            "Run each agent on the same episodes of the registered task (nominal and randomised; "
            "on cvpst_gym/Cycle-v0 each whole cycle of --cycles); write Markdown/JSON tables and "
            "trajectory (and BSFC-map) plots."
        ),
    )
    add_arguments(p)
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    """Evaluate; return the exit code."""
    from agents.evaluate import run_from_args

    return run_from_args(args)
