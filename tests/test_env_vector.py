"""Native vector env: spaces, NEXT_STEP autoreset, reset_mask, and parity with N scalar envs."""

from __future__ import annotations

import pickle

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode
from gymnasium.vector.utils import batch_space

import cvpst_gym  # noqa: F401
from cvpst_gym.envs import ENV_IDS
from cvpst_gym.envs.vector_env import CVPSTVectorEnv

KW = {
    "time_limit_s": 2.5,  # short episodes: several autoresets in a few hundred steps
    "randomize": {
        "grade_percent": [-6, 6],
        "payload_kg": [0, 400],
        "wind_kmh": [-30, 30],
        "initial_speed_kmh": [0, 40],
    },
}


def _vec(env_id, n, **kw):
    return gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", **kw)


@pytest.mark.parametrize("env_id", sorted(ENV_IDS))
def test_make_vec_returns_native_batched_env(env_id):
    venv = _vec(env_id, 5)
    assert isinstance(venv, CVPSTVectorEnv)
    assert venv.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    assert venv.observation_space == batch_space(venv.single_observation_space, 5)
    assert venv.action_space == batch_space(venv.single_action_space, 5)
    assert venv.max_episode_steps == gym.spec(env_id).max_episode_steps
    obs, info = venv.reset(seed=0)
    assert obs.shape == (5, 12) and obs.dtype == np.float32
    assert info["speed_kmh"].shape == (5,) and info["_speed_kmh"].all()


@pytest.mark.parametrize("env_id", sorted(ENV_IDS))
def test_vector_equals_scalar_envs_including_autoreset(env_id):
    n, steps = 6, 150
    venv = _vec(env_id, n, **KW)
    envs = [gym.make(env_id, **KW) for _ in range(n)]
    vobs, vinfo = venv.reset(seed=42)
    sobs = [e.reset(seed=42 + i) for i, e in enumerate(envs)]
    np.testing.assert_allclose(vobs, np.array([o for o, _ in sobs]), rtol=0, atol=1e-9)
    rng = np.random.default_rng(0)
    needs_reset = [False] * n
    resets = 0
    for t in range(steps):
        actions = rng.uniform(-1.2, 1.2, (n, 2))
        vobs, vrew, vterm, vtrunc, vinfo = venv.step(actions)
        for i, env in enumerate(envs):
            if needs_reset[i]:  # NEXT_STEP: this step is the reset
                obs, info = env.reset()
                rew, term, trunc = 0.0, False, False
                resets += 1
            else:
                obs, rew, term, trunc, info = env.step(actions[i])
            needs_reset[i] = term or trunc
            np.testing.assert_allclose(vobs[i], obs, rtol=0, atol=1e-9, err_msg=f"step {t} env {i}")
            assert abs(vrew[i] - rew) <= 1e-9 and vterm[i] == term and vtrunc[i] == trunc
            for k in (
                "speed_kmh",
                "engine_speed_rpm",
                "fuel_g",
                "variator_ratio",
                "belt_torque_nm",
                "engine_work_j",
            ):
                assert abs(vinfo[k][i] - info[k]) <= 1e-9 * max(1.0, abs(info[k])), (k, t, i)
    assert resets >= n  # every sub-env went through at least one autoreset


def test_next_step_autoreset_semantics():
    venv = _vec("cvpst_gym/Accel-v0", 3, time_limit_s=0.3)
    venv.reset(seed=0)
    go = np.tile([0.0, 1.0], (3, 1))
    for _ in range(2):
        _, _, term, trunc, _ = venv.step(go)
        assert not (term | trunc).any()
    obs, rew, term, trunc, info = venv.step(go)
    assert trunc.all() and not term.any()
    assert np.allclose(info["time_s"], 0.3)
    obs, rew, term, trunc, info = venv.step(go)  # the reset step: action ignored
    assert np.all(rew == 0.0) and not (term | trunc).any()
    assert np.all(info["time_s"] == 0.0) and np.all(info["speed_kmh"] == 0.0)
    obs2, *_ = venv.step(go)
    assert np.all(obs2[:, 9] < obs[:, 9])  # time left runs again


def test_reset_mask_resets_only_masked_envs():
    venv = _vec("cvpst_gym/Accel-v0", 4)
    venv.reset(seed=1)
    for _ in range(10):
        obs, *_, info = venv.step(np.tile([0.0, 1.0], (4, 1)))
    mask = np.array([True, False, True, False])
    obs2, info2 = venv.reset(options={"reset_mask": mask})
    assert np.all(info2["time_s"][mask] == 0.0) and np.allclose(info2["time_s"][~mask], 1.0)
    np.testing.assert_array_equal(obs2[~mask], obs[~mask])
    with pytest.raises(ValueError, match="reset_mask"):
        venv.reset(options={"reset_mask": np.array([1, 0, 1, 0])})


def test_mixed_gears_in_one_batch():
    """One car shifts up while another is already in top gear (regression for step_up_shift)."""
    venv = _vec("cvpst_gym/Accel-v0", 2)
    venv.reset(seed=0, options=None)
    venv._state.drive.gear[:] = [0, 1]
    venv._state.drive.y[2, :] = [0.5 + 1e-3, 0.5 + 1e-3]
    venv._state.drive.y[0, :] = [15.0, 25.0]
    venv._state.drive.since_shift[:] = 1.0
    obs, *_, info = venv.step(np.array([[-1.0, 1.0], [-1.0, 1.0]]))
    assert list(info["step_up_gear"]) == [1, 1]


def test_vector_env_pickles():
    venv = _vec("cvpst_gym/EcoAccel-v0", 3)
    venv.reset(seed=0)
    venv.step(np.zeros((3, 2)))
    twin = pickle.loads(pickle.dumps(venv))
    a = np.full((3, 2), 0.5)
    np.testing.assert_array_equal(venv.step(a)[0], twin.step(a)[0])


def test_vector_render_and_non_finite_actions():
    venv = _vec("cvpst_gym/Accel-v0", 6, render_mode="rgb_array")
    venv.reset(seed=0)
    frames = venv.render()
    assert len(frames) == 4 and frames[0].shape == (360, 640, 3)
    bad = np.zeros((6, 2))
    bad[3, 1] = np.nan
    with pytest.raises(ValueError, match="finite"):
        venv.step(bad)
