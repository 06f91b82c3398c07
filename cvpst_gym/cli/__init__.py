"""The ``cvpst`` command line: one sub-command per module in this package.

Each sub-command module defines ``add_parser(subparsers)`` (which registers its arguments and sets
``func``) and returns an exit code from ``func(args)``. Errors in user input are printed to stderr
as ``cvpst <command>: error: ...`` and exit with status 2; nothing is written to stdout then.
Ctrl-C (SIGINT) prints one line, ``cvpst <command>: interrupted``, and exits with status 130 (as a
shell reports a process killed by SIGINT); a closed stdout (``cvpst ... | head``) ends the command
quietly with status 141 (128 + SIGPIPE, as ``cat`` ends).
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys

SUBCOMMANDS = ("design", "simulate", "reproduce", "calibrate", "fuel_map", "evaluate", "train", "optimize")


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


RL_MODULES = ("stable_baselines3", "torch", "tensorboard", "tqdm", "rich")
"""Modules of the ``[rl]`` extra (``cvpst train``, ``cvpst evaluate``); the core needs none of them."""
EXIT_USAGE, EXIT_SIGINT, EXIT_SIGPIPE = 2, 130, 141
"""Exit statuses: bad input; interrupted by Ctrl-C; stdout closed by its reader."""


def _quiet_stdout() -> None:
    """Point stdout at /dev/null so that the interpreter's final flush does not fail again."""
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):  # stdout without a file descriptor (captured in tests)
        pass
    finally:
        os.close(devnull)


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``cvpst`` console script."""
    command = "?"
    try:
        parser = build_parser()
        args = parser.parse_args(argv)
        command = args.command
        code = int(args.func(args) or 0)
        sys.stdout.flush()
        return code
    except ValueError as exc:
        print(f"cvpst {command}: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt as exc:
        detail = f": {exc}" if str(exc) else ""
        print(f"cvpst {command}: interrupted{detail}", file=sys.stderr)
        return EXIT_SIGINT
    except BrokenPipeError:
        _quiet_stdout()
        return EXIT_SIGPIPE
    except ModuleNotFoundError as exc:
        if (exc.name or "").split(".")[0] not in RL_MODULES:
            raise
        print(f"cvpst {command}: error: needs the rl extra: pip install 'cvpst-gym[rl]' "
              f"(module {exc.name!r} is missing)", file=sys.stderr)  # fmt: skip
        return EXIT_USAGE


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
