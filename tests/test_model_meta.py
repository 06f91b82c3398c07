"""Models carry their metadata: sidecar or run directory, or refused; spaces checked."""

from __future__ import annotations

import json
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

from agents.model_meta import check_compatible, read_model_meta
from agents.train import train
from cvpst_gym import cli

MODELS = Path(__file__).resolve().parent.parent / "agents" / "models"
ID = "cvpst_gym/Accel-v0"


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    import tempfile

    out = tmp_path_factory.mktemp("meta") / "run"
    scratch = tmp_path_factory.mktemp("tmpdir")
    with pytest.MonkeyPatch.context() as mp:
        # SB3's default log folder as outside the suite (conftest points SB3_LOGDIR elsewhere).
        mp.delenv("SB3_LOGDIR", raising=False)
        mp.setattr(tempfile, "tempdir", str(scratch))
        run = train(ID, out=out, timesteps=1024, n_envs=8, eval_freq=1024, eval_episodes=2,
                    checkpoint_freq=1024, progress_bar=False, tensorboard=False)  # fmt: skip
    # Without tensorboard SB3's own logger set-up made an empty SB3-<time> folder per run.
    assert not list(scratch.glob("SB3-*"))
    return run


def test_the_shipped_sidecar_gives_env_id_residual_and_normaliser():
    meta = read_model_meta(MODELS / "residual_ppo_accel.zip")
    assert meta.env_id == ID and meta.residual == "redline"
    assert meta.source.endswith("residual_ppo_accel.json") and len(meta.obs_normalization["obs_mean"]) == 12


def test_the_run_directory_gives_the_metadata_without_a_sidecar(run_dir):
    for spec in (run_dir, run_dir / "best_model.zip"):
        meta = read_model_meta(spec)
        assert meta.env_id == ID and meta.residual == "redline" and meta.source.endswith("config.yml")
        assert meta.path == run_dir / "best_model.zip" and len(meta.obs_normalization["obs_mean"]) == 12
    ckpt = sorted((run_dir / "checkpoints").glob("ppo_*_steps.zip"))[0]  # config.yml one level up
    assert read_model_meta(ckpt).obs_normalization is not None


def test_evaluate_a_run_directory_model_equals_its_exported_model(run_dir, tmp_path, capsys):
    from agents.train import export_model

    export_model(run_dir, tmp_path / "m.zip")
    results = []
    for spec in (run_dir, tmp_path / "m.zip"):
        argv = ["evaluate", "--env", ID, "--agents", f"ppo:{spec}", "--episodes", "1",
                "--random-episodes", "0", "--no-progress", "--out", str(tmp_path / "ev")]  # fmt: skip
        assert cli.main(argv) == 0
        res = json.loads((tmp_path / "ev" / "results.json").read_text())
        (agent,) = res["sets"]["nominal"]["agents"].values()
        results.append(agent["episodes"])
    assert results[0] == results[1]


def test_an_exported_model_names_its_shipped_config_not_this_machines_path(run_dir, tmp_path, monkeypatch):
    import os
    import shutil

    import yaml

    from agents.train import export_model
    from cvpst_gym.config import configs_dir

    copy = tmp_path / "run"
    shutil.copytree(run_dir, copy)
    cfg = yaml.safe_load((copy / "config.yml").read_text())
    root = configs_dir().parents[1]  # a run started from the project root records a relative path
    monkeypatch.chdir(root)
    relative = os.path.relpath(configs_dir() / "ppo.yml", root)
    cases = ((str(configs_dir() / "ppo.yml"), "ppo.yml"), (relative, "ppo.yml"), ("/elsewhere/ppo.yml", None),
             ("ppo.yml", None))  # fmt: skip  # the last: no such file in the project root
    for recorded, exported in cases:
        (copy / "config.yml").write_text(yaml.safe_dump({**cfg, "config_file": recorded}, sort_keys=False))
        export_model(copy, tmp_path / "m.zip")
        record = yaml.safe_load((tmp_path / "m.yml").read_text())
        assert record["config_file"] == (exported or recorded)
        assert {k: v for k, v in record.items() if k != "config_file"} == {
            k: v for k, v in cfg.items() if k != "config_file"
        }


def test_a_run_without_its_normaliser_is_refused_naming_the_file(run_dir, tmp_path, capsys):
    import shutil

    copy = tmp_path / "run"
    shutil.copytree(run_dir, copy)
    (copy / "best_vecnormalize.pkl").unlink()
    assert cli.main(["evaluate", "--env", ID, "--agents", f"ppo:{copy}", "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "best_vecnormalize.pkl are missing" in err and err.count("\n") == 1


def test_spaces_are_checked_against_the_model():
    env = gym.make(ID)
    meta = read_model_meta(MODELS / "residual_ppo_accel.zip")

    class Model:
        observation_space = gym.spaces.Box(-1, 1, (11,), np.float32)
        action_space = env.action_space

    with pytest.raises(ValueError, match="observation space"):
        check_compatible(meta, Model(), ID, env.observation_space, env.action_space)
    Model.observation_space = env.observation_space
    Model.action_space = gym.spaces.Box(-1, 1, (3,), np.float32)
    with pytest.raises(ValueError, match="action space"):
        check_compatible(meta, Model(), ID, env.observation_space, env.action_space)
    Model.action_space = env.action_space
    check_compatible(meta, Model(), ID, env.observation_space, env.action_space)
