"""agents.act: a policy's deterministic action is SB3's ``predict``'s, bit for bit."""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import cvpst_gym  # noqa: F401

pytest.importorskip("stable_baselines3")

from stable_baselines3 import PPO, SAC, TD3  # noqa: E402

from agents.act import DeterministicActor  # noqa: E402
from agents.es import ES  # noqa: E402

MODELS = Path(__file__).resolve().parents[1] / "agents" / "models"


def _observations(n_obs: int) -> list[np.ndarray]:
    rng = np.random.default_rng(3)
    inside = rng.uniform(-1, 1, (64, n_obs)).astype(np.float32)
    beyond = rng.uniform(-3, 3, (64, n_obs)).astype(np.float32)  # past the box: clipped or not, as SB3
    return [inside[:1], inside, beyond, np.ones((2, n_obs), np.float32), inside.astype(np.float64)]


def _fresh(kind: str):
    env = gym.make("cvpst_gym/Accel-v0")
    small = {"net_arch": [16, 16]}
    if kind == "sac":
        return SAC("MlpPolicy", env, policy_kwargs=small, seed=1, device="cpu").policy
    if kind == "td3":
        return TD3("MlpPolicy", env, policy_kwargs=small, seed=1, device="cpu").policy
    if kind == "ppo-gsde":
        return PPO("MlpPolicy", env, use_sde=True, policy_kwargs=small, seed=1, device="cpu").policy
    if kind == "ppo-gsde-squashed":
        kw = {**small, "squash_output": True}
        return PPO("MlpPolicy", env, use_sde=True, policy_kwargs=kw, seed=1, device="cpu").policy
    raise AssertionError(kind)


@pytest.mark.parametrize(
    "source", ["ppo_accel.zip", "ppo_cycle.zip", "sac_accel.zip", "es_ecoaccel.zip", "es_accel.zip", "sac",
               "td3", "ppo-gsde", "ppo-gsde-squashed"],
)  # fmt: skip
def test_deterministic_actor_equals_predict(source):
    """Shipped PPO, SAC and ES models and fresh SAC/TD3/gSDE policies: the same actions as predict()."""
    if source.startswith("es_"):  # es_accel.zip has a features extractor (agents.features)
        policy = ES.load(MODELS / source)
    elif source.endswith(".zip"):
        cls = SAC if source.startswith("sac") else PPO
        policy = cls.load(str(MODELS / source), device="cpu").policy
    else:
        policy = _fresh(source)
    actor = DeterministicActor(policy)
    for obs in _observations(int(policy.observation_space.shape[0])):
        expected, _ = policy.predict(obs, deterministic=True)
        got = actor(obs)
        assert got.shape == expected.shape and got.dtype == expected.dtype
        assert np.array_equal(got, expected), source


@pytest.mark.parametrize(
    ("model", "env_id", "kw"),
    [("ppo_cycle.zip", "cvpst_gym/Cycle-v0", {"cycle": "udds", "window_s": 150.0, "random_offset": True}),
     ("ppo_accel.zip", "cvpst_gym/Accel-v0", {})],
)  # fmt: skip
def test_model_agent_fast_path_is_predict(model, env_id, kw):
    """cvpst evaluate's model agent acts as model.predict would (through its action map, if any).

    On env steps of moving cars (random window offsets) and on random observations of the space.
    """
    from agents.load import ModelAgent

    venv = gym.make_vec(env_id, num_envs=3, vectorization_mode="vector_entry_point", **kw)
    agent = ModelAgent(MODELS / model, venv.unwrapped.params)
    assert (agent.action_map is not None) == (model == "ppo_cycle.zip")  # ppo_cycle.zip: engine-speed action

    def expected(obs):
        x = agent.normalize(agent._map(obs.astype(np.float32)))
        a, _ = agent.model.predict(x, deterministic=True)
        a = np.clip(a, -1, 1)
        return a if agent.action_map is None else agent.action_map.compose(obs, a)

    obs, _ = venv.reset(seed=0)
    moving = 0
    for _ in range(30):
        a, _ = agent.predict(obs)
        assert np.array_equal(expected(obs), a)
        obs, _, _, _, info = venv.step(a)
        moving += int(np.sum(info["speed_kmh"] > 5.0))
    assert moving > 30  # not only cars at rest, where the map's ratio action is 0 whatever a₀ is
    space = venv.single_observation_space
    batch = np.random.default_rng(1).uniform(space.low, space.high, (200, space.shape[0])).astype(np.float32)
    a, _ = agent.predict(batch)
    assert np.array_equal(expected(batch), a)


def test_a_batch_of_the_wrong_shape_is_refused_not_reshaped():
    """predict raises on a (12, 8) batch for a 12-entry observation; the actor must not make 8 rows of it."""
    actor = DeterministicActor(ES.load(MODELS / "es_ecoaccel.zip"))
    with pytest.raises(ValueError, match=r"observation must have shape \(n, 12\), got \(12, 8\)"):
        actor(np.zeros((12, 8), np.float32))
