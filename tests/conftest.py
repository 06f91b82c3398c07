"""Test-suite settings shared by every module.

Hypothesis's per-example deadline is a timed assertion, and the suite asserts no timings (speed is
measured by ``benchmarks/``): the first example of a property may compile Numba kernels on a cold
cache, which takes seconds on a loaded machine. The deadline is therefore off everywhere.

SB3 models that ``learn`` with no logger of their own (the adapter and zoo tests) make an empty
``SB3-<time>`` folder in the temporary directory each; ``SB3_LOGDIR`` puts them in pytest's.

A parallel run (pytest-xdist, ``python3 dev.py test``) first compiles the Numba kernels once
(``tests/warm_kernels.py``, in two processes, before the workers start): on an empty cache each
worker, CLI subprocess and Ray trial would otherwise compile the same kernels itself.
``CVPST_TEST_WARMUP=0`` skips it; so do a run in one process (``-n 0``), ``--collect-only`` and
``NUMBA_DISABLE_JIT=1``.
"""

import contextlib
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest
from hypothesis import settings

settings.register_profile("cvpst", deadline=None)
settings.load_profile("cvpst")

WARMUP_TIMEOUT_S = 1800
"""The warm-up's hang guard (on an empty cache it takes ~3 min on the 2-core machine)."""


def _warmup_wanted(session) -> bool:
    if not session.config.pluginmanager.has_plugin("dsession"):
        return False  # no xdist workers to start: a worker itself, -n 0, --collect-only, -p no:xdist
    from cvpst_gym.physics.jit import DISABLED  # NUMBA_DISABLE_JIT=1: nothing to compile

    return os.environ.get("CVPST_TEST_WARMUP", "1") != "0" and not DISABLED


def _warm_up() -> str:
    """Run ``warm_kernels.GROUPS`` in two processes at once; what they printed, and their failures."""
    from tests import warm_kernels  # only its names: the first uses run in the subprocesses

    script = Path(warm_kernels.__file__)
    t0 = time.perf_counter()
    lines, failed = [], []
    with contextlib.ExitStack() as stack:
        runs = []  # (process, its stdout, its stderr): files, so that neither can fill a pipe and stall
        for group in warm_kernels.GROUPS:
            out, err = (
                stack.enter_context(tempfile.TemporaryFile("w+", encoding="utf-8", errors="replace"))
                for _ in range(2)
            )
            proc = subprocess.Popen([sys.executable, str(script), *group], stdout=out, stderr=err)
            stack.callback(_stop, proc)  # on any way out, Ctrl-C included: no process left compiling
            runs.append((proc, out, err))
        for proc, out, err in runs:
            try:
                proc.wait(timeout=max(WARMUP_TIMEOUT_S - (time.perf_counter() - t0), 1.0))
                why = f"exit code {proc.returncode}"
            except subprocess.TimeoutExpired:
                _stop(proc)
                why = f"stopped after {WARMUP_TIMEOUT_S} s"
            out.seek(0)
            err.seek(0)
            lines += out.read().splitlines()
            if proc.returncode != 0:
                failed.append(f"{why}: {err.read()[-2000:]}")
    wall = time.perf_counter() - t0
    report = f"Numba kernels compiled or loaded from the cache in {wall:.0f} s ({'; '.join(lines)})"
    return "\n".join(
        [report, *(f"warm_kernels.py failed ({f}); the tests compile as they go" for f in failed)]
    )


def _stop(proc) -> None:
    if proc.poll() is None:
        proc.kill()
        proc.wait()


@pytest.hookimpl(tryfirst=True)
def pytest_sessionstart(session):
    """Before xdist's workers start (its own ``pytest_sessionstart`` runs last): compile the kernels once.

    A failure is printed, not raised: the tests then compile what the warm-up missed, and fail on
    their own if something is broken.
    """
    if not _warmup_wanted(session):
        return
    try:
        sys.stderr.write(_warm_up() + "\n")
    except Exception as exc:  # noqa: BLE001 - the suite must run without its warm-up
        sys.stderr.write(
            f"warm_kernels.py could not run ({type(exc).__name__}: {exc}); the tests compile as they go\n"
        )


@pytest.fixture(autouse=True, scope="session")
def _sb3_logdir(tmp_path_factory):
    """SB3's default log folder inside pytest's temporary directory (subprocesses inherit it)."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("SB3_LOGDIR", str(tmp_path_factory.mktemp("sb3-log")))
        yield
