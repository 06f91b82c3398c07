"""Writers that cannot leave half a file or a half-replaced folder behind.

* A **file** is written to a temporary name in its own directory (``.<name>.<pid>-<random>.tmp``),
  flushed to disk and renamed over the target with :func:`os.replace`, which is atomic on POSIX
  and Windows: a reader, or a run killed at any moment, sees the old file or the new one, never
  a mix (git and SQLite write their files so). The temporaries a killed process left behind are
  removed by :func:`remove_stale_temporaries` (``cvpst train`` calls it on its run folder).
* An **output folder** (``cvpst reproduce --out D``, ``cvpst evaluate --out D``) is assembled in
  a sibling staging folder (``.<D>.staging-<pid>-<random>``) and swapped in whole when complete.
  On Linux the swap is one ``renameat2(RENAME_EXCHANGE)``; elsewhere two renames, so a kill between
  them leaves no ``D`` (never a mixed one) with the previous output kept under ``.<D>.old-…``.

A swapped-in folder holds a manifest, ``.cvpst-output.json`` (the command and the files it wrote),
and only such a folder, or an empty one, may be replaced: :func:`check_replaceable` refuses to
replace ``--out ~`` or a folder of someone else's files.

Staging and old folders left by killed runs are removed by the next run into the same folder
once the process that made them is gone.

A Ctrl-C is a signal, not a kill: :func:`uninterrupted` holds it back until a write has finished
(a ``KeyboardInterrupt`` raised inside a C writer such as torch's zip writer would surface as
an unrelated error, and the program could not save on the way out).
"""

from __future__ import annotations

import contextlib
import ctypes
import ctypes.util
import json
import os
import re
import shutil
import signal
import tempfile
import threading
from collections.abc import Iterator
from pathlib import Path
from typing import Any

__all__ = [
    "MANIFEST",
    "check_replaceable",
    "output_dir",
    "remove_stale_temporaries",
    "rename_onto",
    "replace_path",
    "save_figure",
    "uninterrupted",
    "write_bytes",
    "write_text",
]

_STAGING, _OLD = "staging", "old"
MANIFEST = ".cvpst-output.json"
"""Name of the manifest :func:`output_dir` writes last into every folder it swaps in."""


@contextlib.contextmanager
def replace_path(path: str | Path) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; on success rename it onto ``path``, else delete it.

    The temporary name keeps the suffix of ``path`` (writers that pick the format from the
    suffix, like matplotlib's ``savefig``, still work). Missing parent folders are created.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    prefix = f".{path.name}.{os.getpid()}-"
    fd, tmp = tempfile.mkstemp(prefix=prefix, suffix=f".tmp{path.suffix}", dir=path.parent)
    os.close(fd)
    tmp_path = Path(tmp)
    os.chmod(tmp_path, _mode(path, 0o666))  # mkstemp makes 0600; keep the target's or the umask's
    try:
        yield tmp_path
        rename_onto(tmp_path, path)
    finally:
        with contextlib.suppress(FileNotFoundError):
            tmp_path.unlink()


def rename_onto(src: str | Path, path: str | Path) -> Path:
    """Flush the finished file ``src`` to disk and rename it onto ``path`` (same folder), atomically.

    An existing ``path`` keeps its permission bits.
    """
    src, path = Path(src), Path(path)
    with contextlib.suppress(FileNotFoundError):
        os.chmod(src, path.stat().st_mode & 0o7777)
    _fsync(src)
    os.replace(src, path)
    return path


@contextlib.contextmanager
def uninterrupted() -> Iterator[None]:
    """Hold back SIGINT (Ctrl-C) inside the block and deliver it when the block has finished.

    A SIGINT received inside the block is passed to the handler that was installed before it
    (Python's default raises ``KeyboardInterrupt``) once the block ends, normally or not. A
    second SIGINT inside the block raises ``KeyboardInterrupt`` at once: the way out of a write
    that hangs (an atomic write abandoned so leaves the previous file); whatever a C writer
    turns it into on the way out (torch's zip writer raises ``RuntimeError``) leaves the block as
    ``KeyboardInterrupt``. Blocks nest: an inner block delivers to the outer one. Outside the
    main thread (where Python cannot install handlers), with SIGINT ignored, or with a handler
    not installed from Python (it could not be put back), the block runs as it is.
    """
    previous = signal.getsignal(signal.SIGINT)
    if (
        threading.current_thread() is not threading.main_thread()
        or previous is None
        or previous == signal.SIG_IGN
    ):
        yield
        return
    received: list[int] = []

    def hold(signum: int, frame: Any) -> None:
        received.append(signum)
        if len(received) > 1:
            raise KeyboardInterrupt

    signal.signal(signal.SIGINT, hold)
    try:
        yield
    except Exception as exc:
        if len(received) > 1:  # the second Ctrl-C, as a C writer reported it
            raise KeyboardInterrupt from exc
        raise
    finally:
        signal.signal(signal.SIGINT, previous)
        if len(received) == 1 and callable(previous):
            previous(signal.SIGINT, None)
        elif len(received) == 1 and previous == signal.SIG_DFL:
            signal.raise_signal(signal.SIGINT)


def write_bytes(path: str | Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically; return ``path``."""
    with replace_path(path) as tmp:
        tmp.write_bytes(data)
    return Path(path)


def write_text(path: str | Path, text: str, encoding: str = "utf-8") -> Path:
    """Write ``text`` to ``path`` atomically; return ``path``."""
    return write_bytes(path, text.encode(encoding))


def save_figure(fig: Any, path: str | Path, **savefig_kwargs: Any) -> Path:
    """``fig.savefig`` to a temporary name, then rename it onto ``path`` (format from its suffix)."""
    path = Path(path)
    savefig_kwargs.setdefault("format", path.suffix.lstrip(".") or "png")
    with replace_path(path) as tmp:
        fig.savefig(tmp, **savefig_kwargs)
    return path


def _mode(path: Path, default: int) -> int:
    """The permission bits of ``path`` if it exists, else ``default`` minus the umask."""
    try:
        return path.stat().st_mode & 0o7777
    except FileNotFoundError:
        umask = os.umask(0)
        os.umask(umask)
        return default & ~umask


def _fsync(path: Path) -> None:
    with path.open("rb") as fh:
        os.fsync(fh.fileno())


def _sibling(target: Path, kind: str) -> Path:
    return Path(tempfile.mkdtemp(prefix=f".{target.name}.{kind}-{os.getpid()}-", dir=target.parent))


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except (ProcessLookupError, OverflowError):  # OverflowError: no such pid can exist
        return False
    except PermissionError:
        return True
    return True


_TEMPORARY = re.compile(r"\.(?P<name>.+)\.(?P<pid>[0-9]{1,10})-[a-z0-9_]{8}\.tmp(?P<suffix>\.[^.]+)?")
"""A :func:`replace_path` temporary: ``.<name>.<pid>-<mkstemp's 8 characters>.tmp<name's suffix>``."""


def remove_stale_temporaries(*folders: str | Path) -> list[Path]:
    """Delete the temporaries of :func:`replace_path` in ``folders`` whose process has ended.

    A process killed during a write leaves its temporary (``.<name>.<pid>-<random>.tmp…``) beside
    the untouched target. Only the files directly in each folder are looked at, only names of
    that exact form whose suffix is their target's, and those of running processes (on this
    machine) are kept. Returns the deleted paths.
    """
    removed = []
    for folder in map(Path, folders):
        if not folder.is_dir():
            continue
        for p in sorted(folder.glob(".*.tmp*")):
            m = _TEMPORARY.fullmatch(p.name)
            if m is None or Path(m["name"]).suffix != (m["suffix"] or "") or not p.is_file():
                continue
            pid = int(m["pid"])
            if pid != os.getpid() and not _pid_alive(pid):
                with contextlib.suppress(FileNotFoundError):
                    p.unlink()
                    removed.append(p)
    return removed


def _remove_leftovers(target: Path) -> None:
    """Delete staging/old siblings of ``target`` whose process has ended (killed runs)."""
    for kind in (_STAGING, _OLD):
        for p in target.parent.glob(f".{target.name}.{kind}-*"):
            pid = p.name[len(f".{target.name}.{kind}-") :].split("-", 1)[0]
            if pid.isdigit() and int(pid) != os.getpid() and not _pid_alive(int(pid)):
                shutil.rmtree(p, ignore_errors=True)


def _exchange(a: Path, b: Path) -> bool:
    """Swap ``a`` and ``b`` in one step (Linux ``renameat2(RENAME_EXCHANGE)``); False if unsupported."""
    name = ctypes.util.find_library("c")
    if os.name != "posix" or name is None:
        return False
    libc = ctypes.CDLL(name, use_errno=True)
    renameat2 = getattr(libc, "renameat2", None)
    if renameat2 is None:
        return False
    at_fdcwd, rename_exchange = -100, 2
    rc = renameat2(at_fdcwd, os.fsencode(a), at_fdcwd, os.fsencode(b), rename_exchange)
    return rc == 0


def _swap_in(staging: Path, target: Path) -> None:
    if not target.exists():
        os.rename(staging, target)
        return
    if _exchange(staging, target):  # staging now holds the previous output
        shutil.rmtree(staging, ignore_errors=True)
        return
    old = _sibling(target, _OLD)
    os.rename(target, old / target.name)
    os.rename(staging, target)
    shutil.rmtree(old, ignore_errors=True)


def check_replaceable(target: str | Path, option: str = "output folder") -> None:
    """Raise ``ValueError`` unless ``target`` is missing, empty, or an earlier :func:`output_dir`."""
    target = Path(target)
    if not target.is_dir() or (target / MANIFEST).is_file() or not any(target.iterdir()):
        return
    raise ValueError(
        f"{option} must be a new or empty folder or an earlier cvpst output (with {MANIFEST}), "
        f"got {option}={target} (holds other files; its whole content would be replaced)"
    )


@contextlib.contextmanager
def output_dir(target: str | Path, command: str) -> Iterator[Path]:
    """Yield an empty staging folder beside ``target``; on success swap it in as ``target``.

    Everything the caller writes into the staging folder appears in ``target`` at once, and
    replaces what ``target`` held (the whole folder), with the manifest :data:`MANIFEST` naming
    ``command`` and the files. On an exception the staging folder is deleted and ``target`` is
    left as it was. Raises ``ValueError`` if ``target`` may not be replaced
    (:func:`check_replaceable`).
    """
    target = Path(target).absolute()
    check_replaceable(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    _remove_leftovers(target)
    staging = _sibling(target, _STAGING)
    os.chmod(staging, _mode(target, 0o777))  # mkdtemp makes 0700
    try:
        yield staging
        files = sorted(str(p.relative_to(staging)) for p in staging.rglob("*") if p.is_file())
        manifest = {"command": command, "files": files}
        write_text(staging / MANIFEST, json.dumps(manifest, indent=2) + "\n")
        _swap_in(staging, target)
    finally:
        if staging.exists():
            shutil.rmtree(staging, ignore_errors=True)
