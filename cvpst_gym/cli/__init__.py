"""The ``cvpst`` command line: one sub-command per module in this package.

Each sub-command module defines ``add_parser(subparsers)`` (which registers its arguments and sets
``func``) and returns an exit code from ``func(args)``. Errors in user input are printed to stderr
as ``cvpst <command>: error: ...`` and exit with status 2; nothing is written to stdout then.
"""

from __future__ import annotations

import argparse
import importlib
import sys

SUBCOMMANDS = ("design", "simulate", "reproduce", "calibrate", "fuel_map", "evaluate", "train")


def build_parser() -> argparse.ArgumentParser:
    """Build the top-level parser with every sub-command that is installed."""
    parser = argparse.ArgumentParser(
        prog="cvpst",
        description="CVPST vehicle: design, simulate, reproduce the thesis, train and evaluate.",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name in SUBCOMMANDS:
        try:
            module = importlib.import_module(f"cvpst_gym.cli.{name}")
        except ModuleNotFoundError as exc:  # sub-command not written yet
            if exc.name == f"cvpst_gym.cli.{name}":
                continue
            raise
        module.add_parser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``cvpst`` console script."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except ValueError as exc:
        print(f"cvpst {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
