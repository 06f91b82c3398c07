"""Every bad input of issue 12 → exit 2, one stderr line naming the option, no traceback, nothing written.

Also: Ctrl-C → exit 130 with one line; a closed stdout → a quiet exit.
"""

from __future__ import annotations

import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from cvpst_gym import cli
from tests.child import default_sigint

MODELS = Path(__file__).resolve().parent.parent / "agents" / "models"
RESIDUAL = MODELS / "residual_ppo_accel.zip"
CVPST = [sys.executable, "-c", "import sys; from cvpst_gym.cli import main; sys.exit(main())"]


ACCEL = ["--env", "cvpst_gym/Accel-v0"]
EV = ["evaluate", *ACCEL, "--episodes", "1", "--random-episodes", "0", "--no-progress"]
TR = ["train", *ACCEL, "--no-progress", "--n-envs", "8"]
SIM = ["simulate", "--transmission", "cvpst", "--schedule", "tla"]


def _setup(tmp: Path) -> None:
    (tmp / "folder").mkdir()
    (tmp / "home").mkdir()
    (tmp / "home" / "thesis.tex").write_text("precious")
    shutil.copy(RESIDUAL, tmp / "bare.zip")  # no sidecar, no run directory
    (tmp / "nan.yml").write_text("cvpst_gym/Accel-v0:\n  n_steps: 128\n  gamma: .nan\n")
    (tmp / "notzip.zip").write_text("not a zip")


CASES = [
    # (argv with {tmp} for the temporary folder, option the message must name, a word of the rule)
    ([*EV, "--agents", "redline", "--out", "/proc/x"], "--out", "writable"),
    (["evaluate", "--env", "garbage-v0", "--no-progress"], "--env", "registered"),
    ([*EV, "--seed", "-1"], "--seed", "integer in"),
    ([*EV, "--agents", "ppo:/tmp"], "ppo:/tmp", "best_model.zip"),
    ([*EV, "--agents", "ppo:{tmp}/bare.zip"], "bare.zip", "no metadata"),
    (
        [
            "evaluate",
            "--env",
            "cvpst_gym/EcoAccel-v0",
            "--agents",
            f"ppo:{RESIDUAL}",
            "--episodes",
            "1",
            "--random-episodes",
            "0",
            "--no-progress",
        ],
        "--env",
        "trained on",
    ),  # fmt: skip
    ([*EV, "--results-md", "/proc/x.md"], "--results-md", "writable"),
    ([*EV, "--out", "{tmp}/home"], "--out", "other files"),
    ([*TR, "--config", "/nonexistent.yml"], "--config", "existing file"),
    ([*TR, "--config", "{tmp}/folder"], "--config", "a folder"),
    ([*TR, "--config", "nope.yml"], "--config", "shipped config (cvpst.yml, "),
    ([*SIM, "--vehicle", "nope"], "--vehicle", "no such file"),
    (["calibrate", "--vehicle", "configs/nope.yml"], "--vehicle", "shipped config"),
    ([*TR, "--threads", "0"], "--threads", ">= 1"),
    ([*TR, "--hyperparams", "gamma:1.5"], "--hyperparams: gamma", "in (0, 1]"),
    ([*TR, "--hyperparams", "n_epochs"], "--hyperparams", "KEY:VALUE"),
    ([*TR, "--resume", "/nonexistent.zip"], "--resume", "existing file"),
    ([*TR, "--resume", "{tmp}/notzip.zip"], "--resume", "saved by SB3"),
    ([*TR, "--resume", f"{RESIDUAL}"], "n_envs", "must match"),
    ([*TR, "--algo", "sac", "--resume", f"{RESIDUAL}"], "--resume", "trained with ppo"),
    ([*TR, "--algo", "sac", "--config", "ppo.yml"], "for algo sac: ['clip_range'", "unknown keys"),
    ([*TR, "--algo", "td3", "--timesteps", "5000"], "--timesteps", "exceed learning_starts (5000"),
    ([*EV, "--agents", f"td3:{RESIDUAL}"], "td3:", "trained with ppo"),
    ([*TR, "--export", "/proc/x.zip"], "--export", "writable"),
    ([*TR, "--timesteps", "0"], "--timesteps", ">= 1"),
    ([*TR, "--timesteps", "1000"], "--timesteps", "one rollout"),
    ([*TR, "--config", "{tmp}/nan.yml"], "gamma", "(0, 1]"),
    (["train", "--env", "garbage-v0"], "--env", "registered"),
    (["fuel-map", "--out", "{tmp}/folder"], "--out", "a folder"),
    (["fuel-map", "--out", "{tmp}/map"], "--out", ".png"),
    (["fuel-map", "--dpi", "100000"], "--dpi", "[1, 600]"),
    (
        [
            "simulate",
            "--transmission",
            "cvpst",
            "--schedule",
            "tla",
            "--csv",
            "{tmp}/ok.csv",
            "--plot",
            "/proc/x",
        ],
        "--plot",
        "writable",
    ),  # fmt: skip
    (["reproduce", "--dpi", "100000", "--out", "{tmp}/rep"], "--dpi", "[1, 600]"),
    (["reproduce", "--out", "/proc/x"], "--out", "writable"),
    (["reproduce", "--out", "{tmp}/home"], "--out", "other files"),
]


def _listing(root: Path) -> list[str]:
    return sorted(str(p.relative_to(root)) for p in root.rglob("*"))


IDS = [" ".join(c[0][:1] + c[0][-2:]) for c in CASES]


@pytest.mark.parametrize(("argv", "option", "rule"), CASES, ids=IDS)
def test_bad_input_exits_2_one_line_nothing_written(argv, option, rule, tmp_path, monkeypatch, capsys):
    _setup(tmp_path)
    monkeypatch.chdir(tmp_path)  # default outputs (runs/, bsfc_map.png) would land here
    before = _listing(tmp_path)
    t0 = time.monotonic()
    assert cli.main([a.replace("{tmp}", str(tmp_path)) for a in argv]) == 2
    cap = capsys.readouterr()
    lines = cap.err.strip().splitlines()
    assert len(lines) == 1, cap.err
    assert lines[0].startswith(f"cvpst {argv[0]}: error: ")
    assert option in lines[0] and rule in lines[0], lines[0]
    assert cap.out == "" and "Traceback" not in cap.err
    assert _listing(tmp_path) == before  # nothing written (no run dir, no CSV, no staging folder)
    if argv[0] not in ("evaluate",) or "ppo:" not in " ".join(argv):
        assert time.monotonic() - t0 < 5.0  # refused before the work, not after it


@pytest.mark.skipif(sys.platform == "win32", reason="POSIX signals")
def test_sigint_exits_130_with_one_line(tmp_path):
    proc = subprocess.Popen([*CVPST, "reproduce", "--out", str(tmp_path / "rep")], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, preexec_fn=default_sigint)  # fmt: skip
    # Interrupt once the command is at work (its staging folder exists), not after a fixed sleep:
    # on a loaded machine a signal during the imports arrives before the command has a name.
    deadline = time.monotonic() + 120.0
    while not any(tmp_path.glob(".rep.staging-*")):
        assert proc.poll() is None and time.monotonic() < deadline, "reproduce never started its work"
        time.sleep(0.05)
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=30)
    assert proc.returncode == 130
    assert err.decode().strip().splitlines() == ["cvpst reproduce: interrupted"]
    assert not (tmp_path / "rep").exists()


@pytest.mark.skipif(sys.platform == "win32", reason="POSIX pipes")
def test_a_closed_stdout_ends_quietly():
    proc = subprocess.Popen([*CVPST, "design"], stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    proc.stdout.close()  # the reader is gone before the first line is printed (as `| head -0`)
    err = proc.stderr.read()
    proc.wait(timeout=30)
    assert proc.returncode == cli.EXIT_SIGPIPE
    assert err == b""
