"""One policy interface: observation.unscale, and the ObservationPolicy base every controller uses."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import cvpst_gym  # noqa: F401  (registers the ids)
from agents.baselines import AGENTS
from agents.load import ModelAgent
from cvpst_gym.envs import observation as obs_mod
from cvpst_gym.envs.baselines import EngineSpeedTracker
from cvpst_gym.envs.policy import ObservationPolicy
from cvpst_gym.units import RAD_S_PER_RPM

IDS = ("cvpst_gym/Accel-v0", "cvpst_gym/EcoAccel-v0", "cvpst_gym/Cycle-v0")


def _observations(env_id: str, n: int = 40) -> tuple[object, np.ndarray, list[dict]]:
    env = gym.make(env_id)
    obs, info = env.reset(seed=3)
    rng = np.random.default_rng(0)
    out, infos = [obs], [info]
    for _ in range(n):
        a = np.array([rng.uniform(-0.3, 0.3), rng.uniform(0.2, 1.0)], dtype=np.float32)
        obs, _, term, trunc, info = env.step(a)
        out.append(obs)
        infos.append(info)
        if term or trunc:
            break
    return env.unwrapped.params, np.stack(out), infos


@pytest.mark.parametrize("env_id", IDS)
def test_unscale_gives_the_physical_values_of_info(env_id):
    params, obs, infos = _observations(env_id)
    table = params.observation_table()
    x = obs_mod.unscale(table, obs)
    assert x.shape == obs.shape and x.dtype == np.float64
    names = [e.name for e in table]
    want = {
        "speed": [i["speed_kmh"] / 3.6 for i in infos],
        "engine_speed": [i["engine_speed_rpm"] * RAD_S_PER_RPM for i in infos],
        "variator_ratio": [i["variator_ratio"] for i in infos],
        "step_up_gear": [i["step_up_gear"] for i in infos],
        "total_ratio": [i["total_ratio"] for i in infos],
    }
    for name, values in want.items():
        span = table[names.index(name)].high - table[names.index(name)].low
        np.testing.assert_allclose(x[:, names.index(name)], values, rtol=0, atol=2e-7 * span, err_msg=name)
    # one observation unscales as the row of a batch
    np.testing.assert_array_equal(obs_mod.unscale(table, obs[5]), x[5])


@pytest.mark.parametrize("env_id", IDS)
def test_unscale_and_scale_round_trip(env_id):
    params, obs, _ = _observations(env_id, 10)
    s = obs_mod.scaling(params.observation_table())
    rng = np.random.default_rng(1)
    o = np.vstack([obs, rng.uniform(-1, 1, (200, obs.shape[1])).astype(np.float32)])
    back = obs_mod.scale(s, obs_mod.unscale(s, o))
    assert back.dtype == np.float32
    np.testing.assert_array_equal(back, o)  # the env's float32 observation, bit for bit
    lo = np.array([e.low for e in params.observation_table()])
    hi = np.array([e.high for e in params.observation_table()])
    x = lo + (hi - lo) * rng.uniform(0, 1, (200, lo.size))
    assert np.all(np.abs(obs_mod.unscale(s, obs_mod.scale(s, x)) - x) <= 1e-7 * (hi - lo))  # float32 rounding
    outside = obs_mod.scale(s, hi + (hi - lo))  # clipped at the bound, as the env's step
    assert np.all(outside == 1.0)
    np.testing.assert_allclose(obs_mod.unscale(s, outside), hi)


def test_the_controllers_write_only_their_batch_law():
    """One ``predict`` for all: the baselines and the tracker inherit it; ModelAgent only sets its default."""
    for cls in (*AGENTS.values(), EngineSpeedTracker, ModelAgent):
        assert issubclass(cls, ObservationPolicy), cls
        assert cls.batch_predict is not ObservationPolicy.batch_predict, cls
        if cls is not ModelAgent:
            assert "predict" not in vars(cls), cls


class _Double(ObservationPolicy):
    """A test law: twice the first two observation entries, with a call counter as its state."""

    def batch_predict(self, observation, state, episode_start, deterministic):
        assert observation.ndim == 2 and observation.dtype == np.float64
        return 2.0 * observation[:, :2], (state or 0) + 1


def test_predict_batches_clips_and_passes_the_state():
    env = gym.make("cvpst_gym/Accel-v0")
    pol = _Double(env.unwrapped.params)
    obs = np.array([[0.1, -0.2, *[0.0] * 10], [0.9, -0.7, *[0.0] * 10]], dtype=np.float32)
    a, state = pol.predict(obs)
    assert a.dtype == np.float32 and a.shape == (2, 2) and state == 1
    np.testing.assert_allclose(a, [[0.2, -0.4], [1.0, -1.0]], rtol=1e-6)  # clipped to the action space
    a1, state = pol.predict(obs[0], state)
    assert a1.shape == (2,) and state == 2
    np.testing.assert_array_equal(a1, a[0])
    x = pol.physical(obs[0])
    assert x.shape == (1, 12)
    np.testing.assert_array_equal(x[0], obs_mod.unscale(env.unwrapped.params.observation_table(), obs[0]))
