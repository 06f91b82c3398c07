"""``cvpst train``: PPO, SAC or TD3 on the native vector env (:mod:`agents.train`); ``cvpst.commands``."""

from __future__ import annotations

import argparse


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Register ``cvpst train``."""
    from agents.train import add_arguments

    p = subparsers.add_parser(
        "train",
        help="train a PPO, SAC or TD3 agent (rl-zoo3-style config, VecNormalize, eval, checkpoints, tb)",
        description="Train PPO, SAC or TD3 (--algo) on the native vector env (agents.train).",
    )
    add_arguments(p)
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    """Train; return the exit code."""
    from agents.train import run_from_args

    return run_from_args(args)
