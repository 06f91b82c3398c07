"""SAC and TD3 through ``cvpst train --algo``: a smoke run each, exported, evaluated, resumed, refused.

Each run is the shipped ``sac.yml``/``td3.yml`` section for Accel-v0 with ``learning_starts`` cut to
100 so that 300 steps make a few hundred updates (the shipped 5000 would make none).
"""

from __future__ import annotations

import json
import math
import re
import zipfile
from pathlib import Path

import numpy as np
import pytest
import yaml

from agents import algos
from agents.hyperparams import check_section
from agents.train import check_inputs, load_config, train
from cvpst_gym import cli
from cvpst_gym.config import configs_dir

ID = "cvpst_gym/Accel-v0"
MODELS = Path(__file__).resolve().parent.parent / "agents" / "models"
ARGS = (None, 0, None, None, None, 10_000, 4, 50_000, 1, None)  # check_inputs after env id and config


def _tiny_config(algo: str, folder: Path) -> Path:
    """The shipped section of ``algo`` for Accel-v0 with ``learning_starts: 100``."""
    section = yaml.safe_load(algos.default_config(algo).read_text())[ID]
    path = folder / f"{algo}_tiny.yml"
    path.write_text(yaml.safe_dump({ID: {**section, "learning_starts": 100}}))
    return path


@pytest.fixture(scope="module", params=["sac", "td3"])
def exported(request, tmp_path_factory):
    """A 300-step run of SAC or TD3 (2 cars), checkpointed at 200 steps, exported as ``m.zip``."""
    algo = request.param
    tmp = tmp_path_factory.mktemp(algo)
    argv = ["train", "--algo", algo, "--env", ID, "--config", str(_tiny_config(algo, tmp)),
            "--timesteps", "300", "--n-envs", "2", "--eval-freq", "100000", "--eval-episodes", "1",
            "--checkpoint-freq", "200", "--out", str(tmp / "run"), "--export", str(tmp / "m.zip"),
            "--no-progress", "--no-tensorboard"]  # fmt: skip
    assert cli.main(argv) == 0
    return algo, tmp


def _saved_algo(model: Path) -> str | None:
    with zipfile.ZipFile(model) as zf:
        return algos.saved_algo(json.loads(zf.read("data")))


def test_the_run_records_its_algorithm_and_saves_models_of_it(exported):
    algo, tmp = exported
    run = tmp / "run"
    cfg = yaml.safe_load((run / "config.yml").read_text())
    assert cfg["algo"] == algo and cfg["learning_starts"] == 100 and cfg["timesteps_done"] >= 300
    assert json.loads((tmp / "m.json").read_text())["algo"] == algo
    assert yaml.safe_load((tmp / "m.yml").read_text())["algo"] == algo
    assert [p.name for p in (run / "checkpoints").glob("*_steps.zip")] == [f"{algo}_200_steps.zip"]
    assert not list(run.rglob("*replay_buffer*"))  # not saved: a resumed run refills its buffer
    for model in (run / "final_model.zip", run / "best_model.zip", tmp / "m.zip"):
        assert _saved_algo(model) == algo, model


def test_evaluate_runs_the_exported_model_with_finite_metrics(exported, capsys):
    algo, tmp = exported
    argv = ["evaluate", "--env", ID, "--agents", f"redline,{algo}:{tmp / 'm.zip'}", "--episodes", "1",
            "--random-episodes", "0", "--no-progress", "--no-plots", "--out", str(tmp / "ev")]  # fmt: skip
    assert cli.main(argv) == 0
    agents = json.loads((tmp / "ev" / "results.json").read_text())["sets"]["nominal"]["agents"]
    assert set(agents) == {"redline", f"{algo} (m.zip)"}
    (episode,) = agents[f"{algo} (m.zip)"]["episodes"]
    (reference,) = agents["redline"]["episodes"]
    assert episode != reference  # the model drove, not the baseline
    for key in ("fuel_g", "engine_efficiency", "violation_steps", "max_engine_speed_rpm"):
        assert math.isfinite(episode[key]), (key, episode[key])
    assert episode["fuel_g"] > 0


def test_a_spec_of_another_algorithm_is_refused_naming_both(exported, capsys):
    algo, tmp = exported
    for other in sorted(set(algos.ALGOS) - {algo}):
        argv = ["evaluate", "--env", ID, "--agents", f"{other}:{tmp / 'm.zip'}", "--no-progress"]
        assert cli.main(argv) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and f"{other}:" in err and f"trained with {algo}" in err, err
        assert f"use {algo}:" in err


def test_curves_load_the_checkpoints_with_the_recorded_algorithm(exported):
    from agents.curves import run_curve

    algo, tmp = exported
    (row,) = run_curve(tmp / "run", ID)["checkpoints"]
    assert row["steps"] == 200 and math.isfinite(row["fuel_g"])


def test_resume_loads_the_algorithm_and_refuses_another(exported):
    algo, tmp = exported
    ckpt = tmp / "run" / "checkpoints" / f"{algo}_200_steps.zip"
    config = tmp / f"{algo}_tiny.yml"
    other = "td3" if algo == "sac" else "sac"
    wrong = rf"--resume .* was trained with {algo}; --algo must match it, got --algo={other}"
    with pytest.raises(ValueError, match=wrong):
        train(ID, algo=other, out=tmp / "bad", timesteps=6000, n_envs=2, resume=ckpt,
              progress_bar=False, tensorboard=False)  # fmt: skip
    assert not (tmp / "bad").exists()
    run = train(ID, config=config, algo=algo, out=tmp / "resumed", timesteps=400, n_envs=2, resume=ckpt,
                eval_freq=100_000, eval_episodes=1, progress_bar=False, tensorboard=False)  # fmt: skip
    cfg = yaml.safe_load((run / "config.yml").read_text())
    assert cfg["algo"] == algo and cfg["timesteps_done"] >= 400
    assert _saved_algo(run / "final_model.zip") == algo


@pytest.mark.parametrize("algo", algos.ALGOS)
def test_each_algorithm_defaults_to_its_shipped_config(algo, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    cfg = check_inputs(ID, None, *ARGS, algo=algo)
    assert cfg["config_file"] == str(configs_dir() / f"{algo}.yml")
    own = {"ppo": "n_epochs", "sac": "ent_coef", "td3": "policy_delay", "es": "sigma"}[algo]
    assert own in cfg and cfg["residual"] == ("redline" if algo == "ppo" else None)


def test_the_cli_defaults_keep_ppo():
    import argparse

    from agents.train import add_arguments

    p = argparse.ArgumentParser()
    add_arguments(p)
    args = p.parse_args(["--env", ID])
    assert (args.algo, args.config) == ("ppo", None)
    assert check_inputs(ID, args.config, *ARGS)["config_file"] == str(configs_dir() / "ppo.yml")
    with pytest.raises(SystemExit):
        p.parse_args(["--env", ID, "--algo", "a2c"])


def test_an_unknown_sac_key_is_one_error_naming_it(tmp_path):
    path = tmp_path / "sac.yml"
    path.write_text(f"{ID}: {{learning_starts: 100, n_epochs: 10}}\n")
    with pytest.raises(ValueError, match=r"unknown keys in section '.*' for algo sac: \['n_epochs'\]"):
        load_config(path, ID, "sac")
    path.write_text(f"{ID}: {{policy_delay: 2}}\n")  # TD3's, not SAC's
    with pytest.raises(ValueError, match=r"for algo sac: \['policy_delay'\]"):
        load_config(path, ID, "sac")
    assert load_config(path, ID, "td3")["policy_delay"] == 2
    path.write_text(f"{ID}: {{noise_type: normal, noise_std: 0.1}}\n")  # off-policy only
    with pytest.raises(ValueError, match=r"for algo ppo: \['noise_std', 'noise_type'\]"):
        load_config(path, ID)


@pytest.mark.parametrize(
    ("algo", "section", "message"),
    [
        ("sac", {"ent_coef": "autox"}, "ent_coef must be 'auto', 'auto_<number > 0>' or a finite number >="),
        ("sac", {"ent_coef": "auto_0"}, "ent_coef must be"),
        ("sac", {"target_entropy": "lots"}, "target_entropy must be 'auto' or a finite number"),
        ("ppo", {"ent_coef": "auto"}, "ent_coef must be a finite number >= 0"),  # SAC's only
        ("sac", {"train_freq": [1, "hour"]}, "train_freq must be an integer >= 1 or [n, step]"),
        ("td3", {"train_freq": 0}, "train_freq must be"),
        ("sac", {"tau": 0.0}, "tau must be a finite number in (0, 1]"),
        ("sac", {"buffer_size": 0.5}, "buffer_size must be an integer >= 1"),
        ("td3", {"learning_starts": -1}, "learning_starts must be an integer >= 0"),
        ("td3", {"noise_type": "normal"}, "noise_type and noise_std must be set together"),
        ("td3", {"noise_type": "pink", "noise_std": 0.1}, "noise_type must be normal or ornstein-uhlenbeck"),
        ("td3", {"noise_type": "normal", "noise_std": -0.1}, "noise_std must be a finite number >= 0"),
        ("sac", {"use_sde_at_warmup": "yes"}, "use_sde_at_warmup must be true or false"),
    ],
)  # fmt: skip
def test_off_policy_values_are_checked(algo, section, message):
    with pytest.raises(ValueError, match=re.escape(message)):
        check_section(section, "f.yml: section", algo)


def test_valid_off_policy_values_become_sb3_keywords():
    cfg = {"ent_coef": "auto_0.1", "target_entropy": -2.0, "train_freq": [1, "episode"],
           "learning_rate": "lin_7.3e-4", "noise_type": "normal", "noise_std": 0.2}  # fmt: skip
    check_section(cfg, "f.yml: section", "sac")
    kwargs = algos.model_kwargs("sac", cfg, n_actions=2)
    assert kwargs["train_freq"] == (1, "episode") and kwargs["ent_coef"] == "auto_0.1"
    assert kwargs["learning_rate"](0.5) == pytest.approx(3.65e-4)
    noise = kwargs["action_noise"]
    assert type(noise).__name__ == "NormalActionNoise"
    np.testing.assert_array_equal(noise._sigma, [0.2, 0.2])
    ou = algos.model_kwargs("td3", {"noise_type": "ornstein-uhlenbeck", "noise_std": 0.1}, 2)
    assert type(ou["action_noise"]).__name__ == "OrnsteinUhlenbeckActionNoise"


def test_the_shipped_ppo_models_load_as_ppo_with_or_without_a_recorded_algo(tmp_path):
    from agents.model_meta import read_model_meta

    ppo = sorted([*MODELS.glob("ppo_*.zip"), *MODELS.glob("residual_ppo_*.zip")])
    assert len(ppo) >= 6, [m.name for m in ppo]
    for model in ppo:
        assert json.loads(model.with_suffix(".json").read_text())["algo"] == "ppo", model.name
        assert read_model_meta(model).algo == "ppo" and read_model_meta(model, "ppo").algo == "ppo"
        assert _saved_algo(model) == "ppo"
    sac = MODELS / "sac_accel.zip"  # its algorithm is recorded, and is what SB3 saved
    assert json.loads(sac.with_suffix(".json").read_text())["algo"] == "sac"
    assert read_model_meta(sac, "sac").algo == "sac" and _saved_algo(sac) == "sac"
    # A model exported before models recorded their algorithm (its sidecar has no "algo") is PPO's
    legacy = tmp_path / "residual_ppo_accel.zip"
    shipped = MODELS / "residual_ppo_accel.zip"
    for suffix in (".zip", ".yml"):
        legacy.with_suffix(suffix).write_bytes(shipped.with_suffix(suffix).read_bytes())
    meta = json.loads(shipped.with_suffix(".json").read_text())
    meta.pop("algo", None)
    legacy.with_suffix(".json").write_text(json.dumps(meta))
    assert read_model_meta(legacy).algo == "ppo" and read_model_meta(legacy, "ppo").algo == "ppo"
    wrong = (
        r"^sac:.*residual_ppo_accel\.zip must be a sac model, but it was trained with ppo "
        r"\(by .*residual_ppo_accel\.json; "
    )
    with pytest.raises(ValueError, match=wrong + r"a record without algo is ppo's\): use ppo:"):
        read_model_meta(legacy, "sac")
    with pytest.raises(ValueError, match=wrong):  # the shipped one, whether it records its algo or not
        read_model_meta(shipped, "sac")


def test_sac_trains_as_a_residual_and_evaluates_composed_with_its_baseline(tmp_path):
    """The residual is an env wrapper: SAC learns the correction, ModelAgent adds the baseline back."""
    import gymnasium as gym

    from agents.baselines import make_baseline
    from agents.load import ModelAgent

    section = yaml.safe_load(_tiny_config("sac", tmp_path).read_text())[ID]
    section["env_wrapper"] = [{"agents.residual.ResidualWrapper": {"base": "redline", "scale": [0.2, 0.2]}}]
    config = tmp_path / "residual.yml"
    config.write_text(yaml.safe_dump({ID: section}))
    run = train(ID, config=config, algo="sac", out=tmp_path / "run", timesteps=200, n_envs=2,
                eval_freq=100_000, eval_episodes=1, progress_bar=False, tensorboard=False)  # fmt: skip
    env = gym.make(ID)
    obs = np.stack([env.reset(seed=s)[0] for s in range(4)])
    agent = ModelAgent(run, env.unwrapped.params)
    assert agent.meta.algo == "sac" and agent.meta.residual == "redline"
    action, _ = agent.predict(obs)
    base, _ = make_baseline("redline", env.unwrapped.params).predict(obs)
    assert np.all(np.abs(action - base) <= 0.2 + 1e-6) and np.any(action != base)
