"""SIGKILL ``cvpst reproduce`` and ``cvpst evaluate`` at many moments: --out is always one whole run.

Each command first writes a complete output A into --out; then a run B (other arguments, so
every file differs) is killed at a series of moments: before it writes, and at spread delays
after its staging folder appears (the writing phase). After each kill every file under --out
must open (PNG decodes, JSON parses, Markdown is UTF-8) and the folder must be byte for byte A
(the previous complete output) or B (checked against B's uninterrupted run at the end).
"""

from __future__ import annotations

import io
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

CVPST = [sys.executable, "-c", "import sys; from cvpst_gym.cli import main; sys.exit(main())"]
REPRODUCE = ["reproduce", "--variant", "thesis"]
EVALUATE = ["evaluate", "--env", "cvpst_gym/Accel-v0", "--episodes", "1", "--random-episodes", "0",
            "--no-progress"]  # fmt: skip


def _snapshot(out: Path) -> dict[str, bytes] | None:
    if not out.exists():
        return None
    return {str(p.relative_to(out)): p.read_bytes() for p in sorted(out.rglob("*")) if p.is_file()}


def _check_opens(snap: dict[str, bytes] | None) -> None:
    from PIL import Image

    for name, blob in (snap or {}).items():
        if name.endswith(".png"):
            with Image.open(io.BytesIO(blob)) as im:
                im.load()  # decodes every row: a truncated file raises
        elif name.endswith(".json"):
            json.loads(blob)
        else:
            blob.decode("utf-8")


def _staging(out: Path) -> bool:
    return any(out.parent.glob(f".{out.name}.staging-*"))


def _run(args: list[str], out: Path, kill_after_staging: float | None = None, kill_at: float | None = None):
    """Run ``cvpst args --out out``; SIGKILL it ``kill_at`` s after start, or that long after staging."""
    proc = subprocess.Popen([*CVPST, *args, "--out", str(out)], stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, env={**os.environ, "MPLBACKEND": "Agg"})  # fmt: skip
    t0 = time.monotonic()
    t_stage = None
    while proc.poll() is None:
        now = time.monotonic()
        if t_stage is None and _staging(out):
            t_stage = now
        if kill_at is not None and now - t0 >= kill_at:
            break
        if kill_after_staging is not None and t_stage is not None and now - t_stage >= kill_after_staging:
            break
        time.sleep(0.002)
    if proc.poll() is None:
        proc.send_signal(signal.SIGKILL)
    _, err = proc.communicate()
    if proc.returncode != -signal.SIGKILL:
        assert proc.returncode == 0, err.decode()
    end = time.monotonic()
    return (t_stage or end) - t0, end - (t_stage or end)


def _kill_series(tmp_path: Path, args_a: list[str], args_b: list[str], n_writing: int) -> int:
    ref_a, out = tmp_path / "ref_a", tmp_path / "out"
    _, write_time = _run(args_a, ref_a)
    a = _snapshot(ref_a)
    _check_opens(a)
    moments = [{"kill_at": 0.5}] + [
        {"kill_after_staging": write_time * k / (n_writing - 1)} for k in range(n_writing)
    ]
    seen = []
    for i, moment in enumerate(moments):
        shutil.rmtree(out, ignore_errors=True)
        if i != len(moments) - 1:  # the last kill has no previous output: none or B
            shutil.copytree(ref_a, out)
        _run(args_b, out, **moment)
        snap = _snapshot(out)
        _check_opens(snap)
        seen.append((moment, snap, i == len(moments) - 1))
    shutil.rmtree(out, ignore_errors=True)
    shutil.copytree(ref_a, out)
    _run(args_b, out)  # uninterrupted: also removes the killed runs' staging folders
    b = _snapshot(out)
    assert b is not None and set(b) == set(a) and all(b[k] != a[k] for k in a if k.endswith(".png"))
    for moment, snap, fresh in seen:
        allowed = [None, b] if fresh else [a, b]
        assert snap in allowed, f"killed {moment}: --out is a mix of runs ({sorted(snap or {})})"
    assert not _staging(out) and not list(tmp_path.glob(".out.old-*"))
    return len(moments)


@pytest.mark.skipif(sys.platform == "win32", reason="SIGKILL is POSIX")
def test_killed_reproduce_leaves_the_previous_output_or_the_new_one(tmp_path):
    n = _kill_series(tmp_path, [*REPRODUCE, "--dpi", "40"], [*REPRODUCE, "--dpi", "50"], n_writing=5)
    assert n >= 5


@pytest.mark.skipif(sys.platform == "win32", reason="SIGKILL is POSIX")
def test_killed_evaluate_leaves_the_previous_output_or_the_new_one(tmp_path):
    n = _kill_series(tmp_path, [*EVALUATE, "--agents", "redline"], [*EVALUATE, "--agents", "redline,ool"],
                     n_writing=7)  # fmt: skip
    assert n >= 7
