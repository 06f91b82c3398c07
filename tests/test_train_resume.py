"""Training never loses work: Ctrl-C saves the model, resume appends and keeps the best."""

from __future__ import annotations

import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import yaml

from agents.train import train
from tests.child import default_sigint

ID = "cvpst_gym/Accel-v0"
CVPST = [sys.executable, "-c", "import sys; from cvpst_gym.cli import main; sys.exit(main())"]


SMALL = ["--no-progress", "--n-envs", "8", "--eval-freq", "1024", "--eval-episodes", "2",
         "--checkpoint-freq", "100000"]  # fmt: skip


def _tb_steps(run):
    from tensorboard.backend.event_processing.event_file_loader import EventFileLoader

    out = []
    for f in sorted((run / "tb").rglob("events.out.tfevents.*"), key=lambda p: p.name):
        steps = [e.step for e in EventFileLoader(str(f)).Load() if e.HasField("summary")]
        if steps:
            out.append((f.parent.name, min(steps), max(steps)))
    return out


@pytest.mark.skipif(sys.platform == "win32", reason="SIGINT to a child is POSIX")
def test_sigint_saves_the_model_and_resume_appends_keeps_the_best_and_continues_tensorboard(tmp_path):
    run = tmp_path / "run"
    argv = [*CVPST, "train", "--env", ID, "--timesteps", "1000000", "--out", str(run), *SMALL]
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, preexec_fn=default_sigint)
    # A wait, not a timing: on a cold Numba cache the child compiles first (~1 min on 2 busy cores).
    deadline = time.monotonic() + 600
    while not (run / "eval" / "evaluations.npz").exists() and proc.poll() is None:
        assert time.monotonic() < deadline, "no evaluation within 600 s"
        time.sleep(0.05)
    time.sleep(0.5)
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=60)
    lines = err.decode().strip().splitlines()
    assert proc.returncode == 130, err.decode()
    assert len(lines) == 1 and lines[0].startswith("cvpst train: interrupted: saved "), err.decode()
    cfg = yaml.safe_load((run / "config.yml").read_text())
    done = cfg["timesteps_done"]
    assert 1024 <= done < 1_000_000 and f"at {done} steps" in lines[0]
    for f in ("interrupted_model.zip", "interrupted_vecnormalize.pkl", "best_model.zip"):
        assert (run / f).is_file(), f

    # An earlier best that nothing can beat: the resumed run must keep best_model.zip.
    with np.load(run / "eval" / "evaluations.npz") as old:
        evals = {k: old[k] for k in old.files}
    evals["results"] = np.full_like(evals["results"], 1e9)
    np.savez(run / "eval" / "evaluations.npz", **evals)
    best = (run / "best_model.zip").read_bytes()
    steps_before = _tb_steps(run)

    train(ID, out=run, timesteps=done + 2048, n_envs=8, resume=run / "interrupted_model.zip",
          eval_freq=1024, eval_episodes=2, checkpoint_freq=100_000, progress_bar=False)  # fmt: skip
    with np.load(run / "eval" / "evaluations.npz") as new:
        assert len(new["timesteps"]) > len(evals["timesteps"])  # appended, not restarted
        np.testing.assert_array_equal(new["timesteps"][: len(evals["timesteps"])], evals["timesteps"])
        assert new["timesteps"][len(evals["timesteps"])] > evals["timesteps"][-1]
        assert np.all(new["results"][len(evals["results"]) :] < 1e9)
    assert (run / "best_model.zip").read_bytes() == best
    steps_after = _tb_steps(run)
    assert len(steps_after) > len(steps_before)  # the resumed run logged more
    assert {name for name, *_ in steps_after} == {"ppo_1"}  # the same tensorboard run, continued
    new_min = min(lo for (name, lo, hi) in steps_after if (name, lo, hi) not in steps_before)
    assert new_min > max(hi for _, _, hi in steps_before)  # step ranges do not overlap


def test_a_resumed_run_replaces_the_best_model_when_an_evaluation_beats_it(tmp_path):
    run = tmp_path / "run"
    train(ID, out=run, timesteps=1024, n_envs=8, eval_freq=1024, eval_episodes=2, checkpoint_freq=1024,
          progress_bar=False, tensorboard=False)  # fmt: skip
    with np.load(run / "eval" / "evaluations.npz") as old:
        evals = {k: old[k] for k in old.files}
    evals["results"] = np.full_like(evals["results"], -1e9)  # any evaluation beats this
    np.savez(run / "eval" / "evaluations.npz", **evals)
    best = (run / "best_model.zip").read_bytes()
    train(ID, out=run, timesteps=2048, n_envs=8, resume=run / "final_model.zip", eval_freq=1024,
          eval_episodes=2, checkpoint_freq=100_000, progress_bar=False, tensorboard=False)  # fmt: skip
    assert (run / "best_model.zip").read_bytes() != best
