"""rl-zoo3 trains the agent ``cvpst train`` trains: the zoo-format config's residual wrapper and callback.

rl-zoo3 reads a section of ``cvpst_gym/configs/ppo.yml``, builds each env with ``gym.make`` wrapped
in the section's ``env_wrapper`` (:class:`agents.residual.ResidualWrapper`), normalises with
``VecNormalize`` and trains PPO with the ``callback`` (:class:`agents.callbacks.PhysicsMetricsCallback`)
added. The first test drives that code path with stable-baselines3 alone; the second runs rl-zoo3's
own train script when it is installed (the ``[zoo]`` extra).
"""

from __future__ import annotations

import csv
import importlib
import re
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import yaml

import cvpst_gym  # noqa: F401  (registers the ids)
from agents.algos import PPO_KEYS
from agents.baselines import make_baseline
from agents.residual import ResidualWrapper
from agents.train import DEFAULT_CONFIG, load_config

ENV_ID = "cvpst_gym/Accel-v0"


def _by_name(dotted: str):
    """What rl-zoo3 does with a wrapper or callback name: import the module, take the attribute."""
    module, _, name = dotted.rpartition(".")
    return getattr(importlib.import_module(module), name)


def _zoo_section(config: Path, env_id: str) -> dict:
    with config.open() as fh:
        return dict(yaml.safe_load(fh)[env_id])  # rl-zoo3 reads the section as it stands


def _residual_of(section: dict) -> tuple[str, dict]:
    ((name, kwargs),) = section["env_wrapper"][0].items()
    return name, kwargs


def _check_first_action(model, vec_normalize, wrapper_name: str, kwargs: dict, env_kwargs: dict) -> None:
    """The trained agent's first action is the baseline's plus a correction of at most ``scale``."""
    env = _by_name(wrapper_name)(gym.make(ENV_ID, **env_kwargs), **kwargs)
    assert isinstance(env, ResidualWrapper)
    obs, _ = env.reset(seed=123)
    correction, _ = model.predict(vec_normalize.normalize_obs(obs[None]), deterministic=True)
    next_obs, *_ = env.step(correction[0])
    base, _ = make_baseline(kwargs["base"], env.unwrapped.params).predict(obs)
    scale = np.asarray(kwargs["scale"])
    np.testing.assert_array_equal(env.base_action, base)
    want = np.clip(base + scale * np.clip(correction[0], -1, 1), -1, 1).astype(np.float32)
    np.testing.assert_array_equal(env.env_action, want)
    assert np.all(np.abs(env.env_action - base) <= scale + 1e-6)
    assert np.any(env.env_action != base)  # PPO's correction reaches the env
    plain = gym.make(ENV_ID, **env_kwargs)  # the env received exactly that action
    plain.reset(seed=123)
    np.testing.assert_array_equal(plain.step(want)[0], next_obs)


def test_zoo_section_is_what_cvpst_train_trains():
    """The zoo's view of ppo.yml (env_wrapper, callback, env_kwargs) and cvpst train's section agree."""
    for env_id in ("cvpst_gym/Accel-v0", "cvpst_gym/EcoAccel-v0", "cvpst_gym/Cycle-v0"):
        section, cfg = _zoo_section(DEFAULT_CONFIG, env_id), load_config(DEFAULT_CONFIG, env_id)
        name, kwargs = _residual_of(section)
        assert _by_name(name) is ResidualWrapper
        assert (cfg["residual"], cfg["residual_scale"]) == (kwargs["base"], list(kwargs["scale"]))
        assert _by_name(section["callback"]).__name__ == "PhysicsMetricsCallback"
        assert section["env_kwargs"] == cfg["env_kwargs"] and section["normalize"] is True
        assert {k: section[k] for k in PPO_KEYS if k in section} == {k: cfg[k] for k in PPO_KEYS if k in cfg}


@pytest.mark.parametrize("algo", ["sac", "td3"])
def test_zoo_section_of_sac_and_td3_is_what_cvpst_train_trains(algo):
    """sac.yml and td3.yml: rl-zoo3's view of each section (merge keys resolved) is cvpst train's."""
    from agents.algos import allowed_keys, default_config

    config = default_config(algo)
    for env_id in ("cvpst_gym/Accel-v0", "cvpst_gym/EcoAccel-v0", "cvpst_gym/Cycle-v0"):
        section, cfg = _zoo_section(config, env_id), load_config(config, env_id, algo)
        keys = allowed_keys(algo)
        assert {k: section[k] for k in keys if k in section} == {k: cfg[k] for k in keys if k in cfg}
        assert "env_wrapper" not in section and cfg["residual"] is None  # from scratch
        assert _by_name(section["callback"]).__name__ == "PhysicsMetricsCallback"
        assert section["env_kwargs"] == cfg["env_kwargs"] and section["normalize"] is True
        assert cfg["gradient_steps"] == cfg["n_envs"] and cfg["train_freq"] == 1  # one update per transition


def test_zoo_config_trains_the_residual_agent(tmp_path):
    """rl-zoo3's code path on ppo.yml's Accel section, with SB3 alone: a few hundred steps."""
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.logger import configure
    from stable_baselines3.common.vec_env import VecNormalize

    section = _zoo_section(DEFAULT_CONFIG, ENV_ID)
    name, kwargs = _residual_of(section)
    env = make_vec_env(
        lambda **kw: gym.make(ENV_ID, **kw), n_envs=2, seed=0, env_kwargs=section["env_kwargs"],
        wrapper_class=_by_name(name), wrapper_kwargs=kwargs,
    )  # fmt: skip
    env = VecNormalize(env, gamma=section["gamma"])
    ppo = {k: section[k] for k in PPO_KEYS if k in section} | {"n_steps": 128, "batch_size": 64}
    model = PPO(section["policy"], env, seed=0, device="cpu", **ppo)
    model.set_logger(configure(str(tmp_path), ["csv"]))
    model.learn(512, callback=[_by_name(section["callback"])()])
    rows = list(csv.DictReader((tmp_path / "progress.csv").open()))
    assert any(r.get("cvpst/time_to_target_s") not in (None, "") for r in rows)  # the physics callback logged
    _check_first_action(model, env, name, kwargs, section["env_kwargs"])


def test_rl_zoo3_train_script_trains_the_residual_agent(tmp_path):
    """``python -m rl_zoo3.train ... --conf-file cvpst_gym/configs/ppo.yml`` (README), a smoke run."""
    pytest.importorskip("rl_zoo3", reason="rl-zoo3 is not installed (pip install 'cvpst-gym[zoo]')")
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    cmd = [sys.executable, "-m", "rl_zoo3.train", "--algo", "ppo", "--env", ENV_ID,
           "--gym-packages", "cvpst_gym", "--conf-file", str(DEFAULT_CONFIG), "-n", "512",
           "--eval-freq", "-1", "-f", str(tmp_path / "logs"), "--seed", "0", "--device", "cpu",
           "--hyperparams", "n_envs:2", "n_steps:128", "batch_size:64"]  # fmt: skip
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=tmp_path)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    logged = proc.stdout.split("| cvpst/", 1)[-1]  # SB3's table: the group, then its keys
    assert "cvpst/" in proc.stdout and re.search(r"\|\s+fuel_g\s+\|", logged)  # the config's callback logged
    (run,) = (tmp_path / "logs" / "ppo").glob("cvpst_gym-Accel-v0_*")
    saved = yaml.load((run / "cvpst_gym-Accel-v0" / "config.yml").read_text(), Loader=yaml.UnsafeLoader)
    section = dict(saved)  # rl-zoo3 saves the hyperparameters it used, wrapper and callback included
    name, kwargs = _residual_of(section)
    model = PPO.load(str(run / "cvpst_gym-Accel-v0.zip"), device="cpu")
    stats = VecNormalize.load(
        str(run / "cvpst_gym-Accel-v0" / "vecnormalize.pkl"), DummyVecEnv([lambda: gym.make(ENV_ID)])
    )
    _check_first_action(model, stats, name, kwargs, section["env_kwargs"])


@pytest.mark.parametrize("algo", ["sac", "td3"])
def test_rl_zoo3_train_script_trains_sac_and_td3_from_their_configs(algo, tmp_path):
    """``python -m rl_zoo3.train --algo sac --conf-file cvpst_gym/configs/sac.yml`` (README), a smoke run."""
    pytest.importorskip("rl_zoo3", reason="rl-zoo3 is not installed (pip install 'cvpst-gym[zoo]')")
    from agents.algos import algo_class, default_config

    cmd = [sys.executable, "-m", "rl_zoo3.train", "--algo", algo, "--env", ENV_ID,
           "--gym-packages", "cvpst_gym", "--conf-file", str(default_config(algo)), "-n", "1500",
           "--eval-freq", "-1", "-f", str(tmp_path / "logs"), "--seed", "0", "--device", "cpu",
           "--hyperparams", "n_envs:2", "learning_starts:100"]  # fmt: skip
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=tmp_path)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    assert re.search(r"\|\s+fuel_g\s+\|", proc.stdout.split("| cvpst/", 1)[-1])  # the config's callback
    if algo == "td3":
        assert "Applying normal noise with std 0.1" in proc.stdout  # the zoo read noise_type/noise_std
    (run,) = (tmp_path / "logs" / algo).glob("cvpst_gym-Accel-v0_*")
    model = algo_class(algo).load(str(run / "cvpst_gym-Accel-v0.zip"), device="cpu")
    assert model.learning_starts == 100 and model.gradient_steps == 4


@pytest.mark.parametrize(
    ("section", "match"),
    [
        ("env_wrapper: gymnasium.wrappers.ClipAction", "env_wrapper must be one of agents.residual"),
        ("env_wrapper: [{agents.residual.ResidualWrapper: {scale: [0.5, 0.5]}}]", "takes base"),
        ("env_wrapper: [{agents.residual.ResidualWrapper: {base: redline, gain: 2}}]", "takes base"),
        ("env_wrapper: [3]", "env_wrapper must be a name"),
        ("callback: stable_baselines3.common.callbacks.StopTrainingOnMaxEpisodes", "callback must be"),
    ],
)
def test_cvpst_train_refuses_zoo_keys_it_cannot_apply(tmp_path, section, match):
    path = tmp_path / "c.yml"
    path.write_text(f"{ENV_ID}:\n  n_timesteps: 1024\n  {section}\n")
    with pytest.raises(ValueError, match=match):
        load_config(path, ENV_ID)


def test_the_residual_is_set_in_one_place(tmp_path):
    path = tmp_path / "c.yml"
    wrapper = "[{agents.residual.ResidualWrapper: {base: ool}}]"
    path.write_text(f"{ENV_ID}: {{env_wrapper: {wrapper}}}\nagents: {{{ENV_ID}: {{residual: redline}}}}\n")
    with pytest.raises(ValueError, match="must be set once"):
        load_config(path, ENV_ID)
    former = f"agents: {{{ENV_ID}: {{residual: redline}}}}\n"  # the residual's former place
    path.write_text(f"{ENV_ID}: {{n_steps: 64}}\n" + former)
    assert load_config(path, ENV_ID)["residual"] == "redline"
    path.write_text(f"{ENV_ID}: {{env_wrapper: {wrapper}}}\n")
    cfg = load_config(path, ENV_ID)
    assert (cfg["residual"], cfg["residual_scale"]) == ("ool", [0.5, 0.5])
