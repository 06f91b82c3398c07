"""Training smoke test: a few thousand PPO steps, saved, reloaded, predicting identically."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from agents.evaluate import ModelAgent
from agents.train import DEFAULT_CONFIG, check_inputs, load_config, train
from cvpst_gym.cli import checks
from cvpst_gym.config import configs_dir

MODELS = Path(__file__).resolve().parent.parent / "agents" / "models"


def test_smoke_train_save_reload_predict(tmp_path):
    run = train(
        "cvpst_gym/Accel-v0",
        out=tmp_path / "run",
        timesteps=2048,
        n_envs=8,
        eval_freq=1024,
        eval_episodes=2,
        checkpoint_freq=1024,
        progress_bar=False,
        export=tmp_path / "m.zip",
    )
    for f in ("final_model.zip", "best_model.zip", "config.yml", "versions.json"):
        assert (run / f).exists(), f
    assert list((run / "checkpoints").glob("ppo_*_steps.zip"))
    assert list((run / "checkpoints").glob("ppo_vecnormalize_*_steps.pkl"))
    # every save went through a temporary name and was renamed: none is left behind
    assert not [p for p in run.rglob(".*") if p.is_file()], list(run.rglob(".*"))
    with np.load(run / "eval" / "evaluations.npz") as log:
        assert list(log["timesteps"]) == [1024, 2048]
    assert list((run / "tb").rglob("events.out.tfevents.*"))
    meta = json.loads((tmp_path / "m.json").read_text())
    assert meta["residual"] == "redline" and len(meta["obs_normalization"]["obs_mean"]) == 12
    assert meta["algo"] == "ppo" and "algo: ppo\n" in (run / "config.yml").read_text()
    import gymnasium as gym

    env = gym.make("cvpst_gym/Accel-v0")
    obs = np.stack([env.reset(seed=s)[0] for s in range(3)])
    for _ in range(5):
        obs2, *_ = env.step(env.action_space.sample())
    obs = np.vstack([obs, obs2])
    a = ModelAgent(tmp_path / "m.zip", env.unwrapped.params).predict(obs)[0]
    b = ModelAgent(tmp_path / "m.zip", env.unwrapped.params).predict(obs)[0]
    np.testing.assert_array_equal(a, b)
    assert a.shape == (4, 2) and np.all(np.abs(a) <= 1)
    # resume from the checkpoint continues the step count
    ckpt = sorted((run / "checkpoints").glob("ppo_*_steps.zip"))[0]
    run2 = train("cvpst_gym/Accel-v0", out=tmp_path / "run2", timesteps=3072, n_envs=8, resume=ckpt,
                 eval_freq=10_000, progress_bar=False)  # fmt: skip
    import yaml

    assert yaml.safe_load((run2 / "config.yml").read_text())["timesteps_done"] >= 3072


def test_config_sections():
    for env_id in ("cvpst_gym/Accel-v0", "cvpst_gym/EcoAccel-v0"):
        cfg = load_config(DEFAULT_CONFIG, env_id)
        assert cfg["policy"] == "MlpPolicy" and cfg["normalize"] is True
        assert cfg["n_timesteps"] > 0 and isinstance(cfg["env_kwargs"], dict)
    with pytest.raises(ValueError, match="no section"):
        load_config(DEFAULT_CONFIG, "cvpst_gym/Nope-v0")


ARGS = (None, 0, None, None, None, 10_000, 4, 50_000, 1, None)  # check_inputs after env id and config


@pytest.mark.parametrize("name", ["ppo_scratch.yml", "ppo_scratch", "configs/ppo_scratch.yml"])
def test_config_by_shipped_name_from_any_cwd(name, tmp_path, monkeypatch):
    """A shipped config by name (or by its former repository path, as the model records give it)."""
    monkeypatch.chdir(tmp_path)
    assert DEFAULT_CONFIG == configs_dir() / "ppo.yml" and DEFAULT_CONFIG.is_file()
    cfg = check_inputs("cvpst_gym/Accel-v0", name, *ARGS)
    assert cfg["config_file"] == str(configs_dir() / "ppo_scratch.yml")
    assert cfg["residual"] is None  # ppo_scratch.yml's section, not ppo.yml's (residual on redline)


def test_config_file_in_the_cwd_wins_over_the_shipped_name(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "ppo.yml").write_text("cvpst_gym/Accel-v0: {n_steps: 64, n_timesteps: 1024}\n")
    cfg = check_inputs("cvpst_gym/Accel-v0", "ppo.yml", *ARGS)
    assert cfg["config_file"] == str(tmp_path / "ppo.yml") and cfg["n_steps"] == 64  # recorded absolute


def test_hyperparams_override_the_section_as_rl_zoo3s_option(tmp_path, monkeypatch):
    """``--hyperparams KEY:VALUE``: the values replace the section's, and the run records them."""
    monkeypatch.chdir(tmp_path)
    items = ["learning_rate:lin_1e-4", "n_timesteps:5e6", "policy_kwargs:{net_arch: [32, 32]}", "gamma:0.999"]
    cfg = check_inputs("cvpst_gym/Accel-v0", "ppo_scratch.yml", *ARGS, "ppo", items)
    plain = check_inputs("cvpst_gym/Accel-v0", "ppo_scratch.yml", *ARGS)
    assert plain["learning_rate"] != "lin_1e-4" and plain["gamma"] == 0.99
    assert cfg["learning_rate"] == "lin_1e-4" and cfg["gamma"] == 0.999
    assert cfg["n_timesteps"] == 5_000_000 and cfg["policy_kwargs"] == {"net_arch": [32, 32]}
    assert cfg["env_kwargs"] == plain["env_kwargs"]  # keys not given keep the section's values
    assert cfg["hyperparams"] == items and "hyperparams" not in plain


@pytest.mark.parametrize(
    ("items", "match"),
    [
        (["gamma"], "KEY:VALUE"),
        (["gama:0.9"], "'gama' is not a key of a ppo config section"),
        (["buffer_size:1000"], "'buffer_size' is not a key of a ppo config section"),
        (["gamma:1.5"], r"--hyperparams: gamma must be a finite number in \(0, 1\], got gamma=1.5"),
        (["learning_rate:fast"], "--hyperparams: learning_rate must be a number or 'lin_<number>'"),
    ],
)
def test_bad_hyperparams_are_one_error_naming_the_item(items, match, tmp_path):
    with pytest.raises(ValueError, match=match):
        check_inputs("cvpst_gym/Accel-v0", "ppo_scratch.yml", *ARGS, "ppo", items)
    assert not any(tmp_path.iterdir())


def test_default_eval_freq_keeps_a_whole_cycle_evaluation_to_a_tenth_of_the_run():
    """Cycle-v0 evaluates on the whole UDDS (13,690 steps): every 10,000 steps it mostly evaluated."""
    no_freq = (None, 0, None, None, None, None, 4, 50_000, 1, None)
    accel = check_inputs("cvpst_gym/Accel-v0", "ppo_scratch.yml", *no_freq)
    cycle = check_inputs("cvpst_gym/Cycle-v0", "ppo_scratch.yml", *no_freq)
    assert accel["eval_freq"] == 10_000  # 30 s episodes: the floor
    assert cycle["eval_env_kwargs"] == {"cycle": "udds"} and cycle["eval_freq"] == 10 * 13_690
    assert check_inputs("cvpst_gym/Cycle-v0", "ppo_scratch.yml", *ARGS)["eval_freq"] == 10_000  # given


def test_es_default_eval_freq_is_scaled_to_its_cheaper_steps():
    """--algo es: the population's steps cost ~1/50 of an evaluation's; the default interval follows."""
    no_freq = (None, 0, None, None, None, None, 4, 50_000, 1, None)
    accel = check_inputs("cvpst_gym/Accel-v0", None, *no_freq, "es")
    cycle = check_inputs("cvpst_gym/Cycle-v0", None, *no_freq, "es")
    assert accel["eval_freq"] == 50 * 10_000 and cycle["eval_freq"] == 50 * 10 * 13_690
    assert check_inputs("cvpst_gym/Cycle-v0", None, *ARGS, "es")["eval_freq"] == 10_000  # given


def test_shipped_model_records_name_a_config_that_still_resolves(tmp_path, monkeypatch):
    """``config_file: configs/ppo.yml`` (the folder's former place) in agents/models/*.yml."""
    import yaml

    monkeypatch.chdir(tmp_path)
    records = sorted(MODELS.glob("*.yml"))
    assert records
    for record in records:
        name = yaml.safe_load(record.read_text())["config_file"]
        assert checks.config_file("--config", name).parent == configs_dir(), record.name
