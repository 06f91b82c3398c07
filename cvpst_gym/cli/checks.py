"""Checks of command-line input, run before any work starts.

Each check raises ``ValueError`` with one line naming the option, the value and the rule
(``--seed must be an integer >= 0, got --seed=-1``); :func:`cvpst_gym.cli.main` prints it and exits
with status 2. Output paths are probed by creating (and removing) a file in the nearest existing
folder, so ``/proc/x`` or a read-only folder is refused before a long run, not after it.
"""

from __future__ import annotations

import math
import os
import tempfile
from pathlib import Path

from cvpst_gym.atomic import check_replaceable

__all__ = [
    "config_file",
    "env_id",
    "finite",
    "input_file",
    "int_at_least",
    "int_in_range",
    "output_file",
    "output_folder",
    "writable_folder",
]


def int_at_least(option: str, value: int, lo: int) -> int:
    """``value`` if it is an integer >= ``lo``."""
    if isinstance(value, bool) or not isinstance(value, int) or value < lo:
        raise ValueError(f"{option} must be an integer >= {lo}, got {option}={value!r}")
    return value


def int_in_range(option: str, value: int, lo: int, hi: int) -> int:
    """``value`` if it is an integer in ``[lo, hi]``."""
    if isinstance(value, bool) or not isinstance(value, int) or not lo <= value <= hi:
        raise ValueError(f"{option} must be an integer in [{lo}, {hi}], got {option}={value!r}")
    return value


def finite(option: str, value: float) -> float:
    """``value`` if it is a finite number."""
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise ValueError(f"{option} must be a finite number, got {option}={value!r}")
    return float(value)


def input_file(option: str, path: str | Path) -> Path:
    """``path`` if it is an existing, readable file."""
    p = Path(path)
    if not p.exists():
        raise ValueError(f"{option} must be an existing file, got {option}={path} (not found)")
    if not p.is_file():
        raise ValueError(f"{option} must be a file, got {option}={path} (a folder)")
    if not os.access(p, os.R_OK):
        raise ValueError(f"{option} must be a readable file, got {option}={path} (permission denied)")
    return p


def config_file(option: str, value: str | Path) -> Path:
    """The YAML file ``value`` names: an existing file, else a shipped config by name.

    A path that exists is read as given; otherwise ``ppo.yml``, ``ppo`` and ``configs/ppo.yml``
    name the shipped file (:func:`cvpst_gym.config.shipped_config`), from any working directory.
    """
    from cvpst_gym import config

    if Path(value).exists():
        return input_file(option, value)
    shipped = config.shipped_config(value)
    if shipped is None:
        raise ValueError(
            f"{option} must be an existing file or a shipped config ({', '.join(config.shipped_configs())}), "
            f"got {option}={value} (no such file)"
        )
    return shipped


def _writable_ancestor(option: str, path: Path, folder: bool = False) -> None:
    """Probe the nearest existing folder of ``path`` (of ``path`` itself if ``folder``)."""
    parent = path.absolute() if folder else path.absolute().parent
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir():
        raise ValueError(f"{option} must be inside a folder, got {option}={path} ({parent} is a file)")
    try:
        fd, probe = tempfile.mkstemp(prefix=".cvpst-probe-", dir=parent)
    except OSError as exc:
        raise ValueError(
            f"{option} must be in a writable folder, got {option}={path} ({parent}: {exc.strerror})"
        ) from None
    os.close(fd)
    os.unlink(probe)


def output_file(option: str, path: str | Path, suffix: str | None = None) -> Path:
    """``path`` if a file can be written there (not a folder; its folder writable or creatable)."""
    p = Path(path)
    if p.is_dir():
        raise ValueError(f"{option} must be a file name, got {option}={path} (a folder)")
    if suffix is not None and p.suffix.lower() != suffix:
        raise ValueError(f"{option} must end in {suffix}, got {option}={path}")
    _writable_ancestor(option, p)
    return p


def output_folder(option: str, path: str | Path) -> Path:
    """``path`` if it can become a command's output folder (:func:`cvpst_gym.atomic.output_dir`)."""
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise ValueError(f"{option} must be a folder, got {option}={path} (an existing file)")
    if p.resolve() == Path(p.resolve().anchor):
        raise ValueError(f"{option} must not be a file system root, got {option}={path}")
    check_replaceable(p, option)
    _writable_ancestor(option, p.resolve())
    return p


def writable_folder(option: str, path: str | Path) -> Path:
    """``path`` if it is a folder (or can be created as one) that files can be written into."""
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise ValueError(f"{option} must be a folder, got {option}={path} (an existing file)")
    _writable_ancestor(option, p, folder=True)
    return p


def env_id(option: str, value: str) -> str:
    """``value`` if it is a registered Gymnasium id (after importing :mod:`cvpst_gym`)."""
    import gymnasium as gym

    import cvpst_gym  # noqa: F401  (registers the ids)

    if value not in gym.registry:
        ids = sorted(k for k in gym.registry if k.startswith("cvpst_gym/"))
        raise ValueError(f"{option} must be a registered env id ({', '.join(ids)}), got {option}={value!r}")
    return value
