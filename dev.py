#!/usr/bin/env python3
"""Set-up and the project's two jobs, with nothing but Python 3.10+ and pip on the machine.

    python3 dev.py demo   # install, then reproduce the thesis and evaluate the agents
    python3 dev.py test   # install, then run the whole test suite

Installation goes into ``.venv/`` next to this file: the CPU build of PyTorch first
(``torch==2.13.0``; a bare ``torch`` requirement would pull a multi-GB CUDA build), then this
project in editable mode with its test and ray extras. It is skipped when ``pyproject.toml`` has not
changed since the last install. Extra arguments after the job name go to pytest (``test``).
"""

from __future__ import annotations

import hashlib
import os
import subprocess
import sys
import venv
from pathlib import Path

ROOT = Path(__file__).resolve().parent
VENV = ROOT / ".venv"
BIN = VENV / ("Scripts" if os.name == "nt" else "bin")
PY = BIN / ("python.exe" if os.name == "nt" else "python")
TORCH = "torch==2.13.0"
STAMP = VENV / ".cvpst-installed"


def run(*cmd: str | Path) -> None:
    """Run a command from the project root; exit with its status if it fails."""
    print("+", " ".join(str(c) for c in cmd), flush=True)
    rc = subprocess.call([str(c) for c in cmd], cwd=ROOT)
    if rc != 0:
        sys.exit(rc)


def install() -> None:
    """Create .venv and install CPU torch, then the project with its test and ray extras."""
    digest = hashlib.sha256((ROOT / "pyproject.toml").read_bytes() + TORCH.encode()).hexdigest()
    if STAMP.exists() and STAMP.read_text() == digest and PY.exists():
        return
    if not PY.exists():
        print(f"+ python -m venv {VENV}", flush=True)
        venv.EnvBuilder(with_pip=True).create(VENV)
    run(PY, "-m", "pip", "install", "--quiet", "--disable-pip-version-check", TORCH)
    run(PY, "-m", "pip", "install", "--quiet", "--disable-pip-version-check", "-e", ".[test,ray]")
    STAMP.write_text(digest)


def demo() -> None:
    """Reproduce table 6-4 and the thesis's figures; evaluate the shipped agents if present."""
    cvpst = BIN / "cvpst"
    run(cvpst, "reproduce", "--out", "out/reproduce")
    models = ROOT / "agents" / "models"
    if (models / "residual_ppo_accel.zip").exists():
        learnt = f"ppo:{models / 'residual_ppo_accel.zip'}"
        for algo in ("ppo", "sac", "es"):  # the agents from scratch beside the residual one
            if (models / f"{algo}_accel.zip").exists():
                learnt += f",{algo}:{models / f'{algo}_accel.zip'}"
        run(
            cvpst, "evaluate", "--env", "cvpst_gym/Accel-v0",
            "--agents", f"redline,thesis-bfe,ool,optimal,{learnt}",
            "--episodes", "10", "--out", "out/evaluate-accel",
        )  # fmt: skip
    if (models / "residual_ppo_ecoaccel.zip").exists():
        learnt = f"ppo:{models / 'residual_ppo_ecoaccel.zip'}"
        for algo in ("ppo", "es"):  # the agents from scratch beside the residual one
            if (models / f"{algo}_ecoaccel.zip").exists():
                learnt += f",{algo}:{models / f'{algo}_ecoaccel.zip'}"
        run(
            cvpst, "evaluate", "--env", "cvpst_gym/EcoAccel-v0",
            "--agents", f"redline,thesis-bfe,ool,optimal,{learnt}",
            "--episodes", "10", "--out", "out/evaluate-ecoaccel",
        )  # fmt: skip
    if (models / "residual_ppo_cycle.zip").exists():  # one held-out cycle, ~25 s; all four: ~3 min
        optimal = "optimal," if (ROOT / "agents" / "optima" / "cycle_us06").exists() else ""
        learnt = f"ppo:{models / 'residual_ppo_cycle.zip'}"
        for algo in ("ppo", "es"):  # from scratch, beside the residual
            if (models / f"{algo}_cycle.zip").exists():
                learnt += f",{algo}:{models / f'{algo}_cycle.zip'}"
        run(
            cvpst, "evaluate", "--env", "cvpst_gym/Cycle-v0",
            "--agents", f"cycle-tracker,{optimal}{learnt}",
            "--cycles", "us06", "--out", "out/evaluate-cycle",
        )  # fmt: skip


def test(extra: list[str]) -> None:
    """Run the default test suite on every core (pytest-xdist; the slow marker is excluded by
    pyproject's addopts). ``-n 0`` among the extra arguments runs it in one process."""
    run(PY, "-m", "pytest", "-n", "auto", "--dist", "loadgroup", *extra)


def main(argv: list[str]) -> None:
    """Dispatch ``demo`` or ``test``."""
    if not argv or argv[0] not in ("demo", "test"):
        print(__doc__.strip(), file=sys.stderr)
        sys.exit(2)
    install()
    if argv[0] == "demo":
        demo()
    else:
        test(argv[1:])


if __name__ == "__main__":
    main(sys.argv[1:])
