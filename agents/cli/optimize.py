"""``cvpst optimize``: the optimum of a task's nominal episode (:mod:`agents.optimize.run`)."""

from __future__ import annotations

import argparse


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Register ``cvpst optimize``."""
    from agents.optimize.run import add_arguments

    p = subparsers.add_parser(
        "optimize",
        help="the optimum of a task's nominal episode (shooting; DP on a drive cycle), replayed in the env",
        description=(
            "Compute a numerical optimum of the task's nominal episode (Accel/EcoAccel: cross-entropy "
            "shooting from the best baseline or --start agent, and the EcoAccel fuel-vs-time front; "
            "Cycle-v0: dynamic programming over one whole cycle), replay it in the env, write "
            "optimum.json and actions.csv."
        ),
    )
    add_arguments(p)
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    """Optimise; return the exit code."""
    from agents.optimize.run import run_from_args

    return run_from_args(args)
