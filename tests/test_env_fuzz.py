"""Property-based fuzzing: random valid configs and action sequences never produce NaN or leave the Box."""

from __future__ import annotations

import time

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import cvpst_gym  # noqa: F401

configs = st.fixed_dictionaries(
    {
        "task": st.sampled_from(["accel", "eco_accel"]),
        "target_speed_kmh": st.floats(20.0, 200.0),
        "grade_percent": st.floats(-20.0, 20.0),
        "payload_kg": st.floats(0.0, 2000.0),
        "wind_kmh": st.floats(-150.0, 150.0),
        "dt": st.sampled_from([0.02, 0.1, 0.25]),
        "n_substeps": st.integers(1, 4),
        "rc_rate_max": st.floats(0.1, 20.0),
        "powertrain": st.fixed_dictionaries(
            {
                "vehicle": st.fixed_dictionaries(
                    {"mass": st.floats(400.0, 3000.0), "frontal_area": st.floats(1.0, 4.0)}
                ),
                "cvpst": st.fixed_dictionaries({"belt_torque_capacity": st.floats(40.0, 400.0)}),
            }
        ),
        "randomize": st.just({"initial_speed_kmh": [0.0, 15.0]}),
    }
)


def _check_batch(venv, obs, rew):
    assert obs.dtype == np.float32 and np.all(np.isfinite(obs))
    assert venv.observation_space.contains(obs)
    assert np.all(np.isfinite(rew))


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(cfg=configs, seed=st.integers(0, 2**31 - 1), mode=st.sampled_from(["uniform", "bang", "extreme"]))
def test_random_configs_and_actions_stay_finite_and_in_bounds(cfg, seed, mode):
    n, steps = 16, 250  # 25 examples × 16 cars × 250 steps = 100 000 env-steps per run
    venv = gym.make_vec("cvpst_gym/Accel-v0", num_envs=n, vectorization_mode="vector_entry_point", **cfg)
    obs, _ = venv.reset(seed=seed)
    _check_batch(venv, obs, np.zeros(n))
    rng = np.random.default_rng(seed)
    for _ in range(steps):
        if mode == "uniform":
            a = rng.uniform(-1, 1, (n, 2))
        elif mode == "bang":
            a = rng.choice([-1.0, 1.0], (n, 2))
        else:
            a = rng.choice([-1e6, -1.0, 0.0, 1.0, 1e6], (n, 2))  # clipped
        obs, rew, term, trunc, info = venv.step(a)
        _check_batch(venv, obs, rew)
        assert np.all(np.isfinite(info["fuel_g"])) and np.all(info["speed_kmh"] >= 0)
        assert np.all(info["engine_speed_rpm"] >= 1000.0 - 1e-6)


@pytest.mark.slow
def test_long_fuzz_one_million_vector_steps():
    """≥ 10⁶ env-steps of the native vector env under random actions and domain randomisation."""
    n, steps = 1024, 1000
    venv = gym.make_vec(
        "cvpst_gym/EcoAccel-v0",
        num_envs=n,
        vectorization_mode="vector_entry_point",
        randomize={"grade_percent": [-20, 20], "payload_kg": [0, 2000], "wind_kmh": [-150, 150],
                   "initial_speed_kmh": [0, 60], "target_speed_kmh": [80, 200]},
        powertrain={"cvpst": {"belt_torque_capacity": 120.0}},
    )  # fmt: skip
    obs, _ = venv.reset(seed=2024)
    rng = np.random.default_rng(2024)
    episodes = 0
    t0 = time.perf_counter()
    for _ in range(steps):
        obs, rew, term, trunc, _ = venv.step(rng.uniform(-1.1, 1.1, (n, 2)))
        _check_batch(venv, obs, rew)
        episodes += int(np.sum(term | trunc))
    elapsed = time.perf_counter() - t0
    print(
        f"\nslow fuzz: {n * steps} env-steps, {episodes} episodes, {elapsed:.1f} s, "
        f"{n * steps / elapsed:.0f} steps/s"
    )
    assert episodes > n
