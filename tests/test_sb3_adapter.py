"""SB3 adapter over the native vector env: same as DummyVecEnv over scalar envs, and PPO trains on it."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from stable_baselines3 import PPO
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv, VecMonitor

import cvpst_gym  # noqa: F401
from cvpst_gym.envs.baselines import EngineSpeedTracker
from cvpst_gym.wrappers import SB3VecEnv

KW = {"time_limit_s": 2.0, "randomize": {"grade_percent": [-5, 5], "payload_kg": [0, 300]}}


def _pair(env_id, n):
    native = SB3VecEnv(gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", **KW))
    dummy = DummyVecEnv([lambda: gym.make(env_id, **KW) for _ in range(n)])
    return native, dummy


@pytest.mark.parametrize("env_id", ["cvpst_gym/Accel-v0", "cvpst_gym/EcoAccel-v0"])
def test_adapter_matches_dummy_vec_env(env_id):
    n = 4
    native, dummy = _pair(env_id, n)
    assert isinstance(native, VecEnv)
    native.seed(9)
    dummy.seed(9)
    np.testing.assert_allclose(native.reset(), dummy.reset(), atol=1e-9, rtol=0)
    rng = np.random.default_rng(0)
    dones = 0
    for _ in range(120):
        act = rng.uniform(-1, 1, (n, 2)).astype(np.float32)
        oa, ra, da, ia = native.step(act)
        ob, rb, db, ib = dummy.step(act)
        np.testing.assert_allclose(oa, ob, atol=1e-9, rtol=0)
        np.testing.assert_allclose(ra, rb, atol=1e-6, rtol=0)
        np.testing.assert_array_equal(da, db)
        for a, b in zip(ia, ib, strict=True):
            assert set(a) == set(b)
            assert a["TimeLimit.truncated"] == b["TimeLimit.truncated"]
            if "terminal_observation" in b:
                np.testing.assert_allclose(a["terminal_observation"], b["terminal_observation"], atol=1e-9)
            for k in ("speed_kmh", "fuel_g", "reward_progress", "engine_speed_rpm"):
                assert abs(a[k] - b[k]) <= 1e-9 * max(1.0, abs(b[k]))
        dones += int(da.sum())
    assert dones >= 2 * n  # terminal observations and resets were exercised


def test_ppo_trains_a_few_hundred_steps_on_the_adapter():
    venv = SB3VecEnv(gym.make_vec("cvpst_gym/Accel-v0", num_envs=8, vectorization_mode="vector_entry_point"))
    model = PPO("MlpPolicy", venv, n_steps=32, batch_size=64, n_epochs=2, seed=0, device="cpu")
    model.learn(total_timesteps=512)
    assert model.num_timesteps >= 512
    action, _ = model.predict(venv.reset(), deterministic=True)
    assert action.shape == (8, 2) and np.all(np.isfinite(action))


def test_baseline_and_evaluate_policy_share_one_path():
    venv = VecMonitor(
        SB3VecEnv(gym.make_vec("cvpst_gym/Accel-v0", num_envs=2, vectorization_mode="vector_entry_point"))
    )
    pol = EngineSpeedTracker(venv.get_attr("params")[0])
    mean, std = evaluate_policy(pol, venv, n_eval_episodes=2)
    env = gym.make("cvpst_gym/Accel-v0")
    obs, _ = env.reset(seed=0)
    ret, done = 0.0, False
    while not done:
        obs, r, term, trunc, _ = env.step(pol.predict(obs)[0])
        ret, done = ret + r, term or trunc
    assert mean == pytest.approx(ret, abs=1e-5) and std < 1e-5  # deterministic start, same return
