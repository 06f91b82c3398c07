"""The ``cvpst`` command line: the core sub-commands of this package, and those other packages add.

Each sub-command defines ``add_parser(subparsers)`` (which registers its arguments and sets
``func``) and returns an exit code from ``func(args)``. The core commands (:data:`SUBCOMMANDS`:
design, simulate, reproduce, calibrate, fuel-map) are modules of this package. Commands that need
more than the core (``cvpst train``, ``cvpst evaluate`` and the other agent commands, with the
``[rl]`` extra) are found through the Python entry-point group :data:`ENTRY_POINT_GROUP`: a
distribution declares ``name = "module:add_parser"`` under ``[project.entry-points."cvpst.commands"]``
(this project's pyproject.toml does for the ``agents`` package), and the installed metadata lists
it. This package imports none of them by name; an entry point's module is imported only when its
command is invoked, or when the whole command list is shown (``cvpst --help``, an unknown command).
A new entry point appears once the distribution is (re)installed (``pip install -e .``;
``python3 dev.py`` reinstalls whenever pyproject.toml changes).

Errors in user input are printed to stderr as ``cvpst <command>: error: ...`` and exit with
status 2; nothing is written to stdout then. Ctrl-C (SIGINT) prints one line, ``cvpst <command>:
interrupted``, and exits with status 130 (as a shell reports a process killed by SIGINT); a closed
stdout (``cvpst ... | head``) ends the command quietly with status 141 (128 + SIGPIPE, as ``cat``
ends).
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
from collections.abc import Iterable, Sequence
from importlib import metadata

SUBCOMMANDS = ("design", "simulate", "reproduce", "calibrate", "fuel_map")
"""The core sub-commands: modules of this package."""
CORE_NAMES = ("design", "simulate", "reproduce", "calibrate", "fuel-map")
"""Their names on the command line (``fuel_map`` is ``cvpst fuel-map``)."""
ENTRY_POINT_GROUP = "cvpst.commands"
"""Entry-point group of the sub-commands other packages add: ``name = "module:add_parser"``."""


def command_entry_points() -> dict[str, metadata.EntryPoint]:
    """The installed sub-commands of :data:`ENTRY_POINT_GROUP` by name (a core name is never replaced)."""
    found = metadata.entry_points(group=ENTRY_POINT_GROUP)
    return {ep.name: ep for ep in sorted(found, key=lambda ep: ep.name) if ep.name not in CORE_NAMES}


def build_parser(extra: Iterable[str] | None = None) -> argparse.ArgumentParser:
    """Build the top-level parser: every core sub-command, and the installed ones named in ``extra``.

    ``extra`` None adds every installed entry-point command (:func:`command_entry_points`); an empty
    ``extra`` builds the core parser only, importing nothing outside this package's core.
    """
    parser = argparse.ArgumentParser(
        prog="cvpst",
        description="CVPST vehicle: design, simulate, reproduce the thesis, train and evaluate.",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name in SUBCOMMANDS:
        importlib.import_module(f"cvpst_gym.cli.{name}").add_parser(sub)
    installed = command_entry_points()
    for name in installed if extra is None else extra:
        if name in installed:
            installed[name].load()(sub)
    return parser


def _command_in(argv: Sequence[str]) -> str | None:
    """The sub-command ``argv`` names: its first argument that is not an option (None if none)."""
    return next((a for a in argv if not a.startswith("-")), None)


def _parser_for(argv: Sequence[str]) -> argparse.ArgumentParser:
    """The parser ``argv`` needs: a core command's skips the entry points, an added one loads only itself."""
    command = _command_in(argv)
    if command in CORE_NAMES:
        return build_parser(extra=())
    if command is not None and command in command_entry_points():
        return build_parser(extra=(command,))
    return build_parser()  # help, no command or an unknown one: list them all


RL_MODULES = ("stable_baselines3", "torch", "tensorboard", "tqdm", "rich")
"""Modules of the ``[rl]`` extra (the entry-point commands: ``cvpst train``, ``cvpst evaluate``); the
core needs none of them."""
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
        argv = sys.argv[1:] if argv is None else list(argv)
        args = _parser_for(argv).parse_args(argv)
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
