"""Baselines: deterministic numbers in the env, and agreement with the simulator's schedules."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import cvpst_gym  # noqa: F401
from agents.baselines import BASELINES, OptimalOperatingLine, RedlineHold, ThesisBestFuel, make_baseline
from agents.metrics import EpisodeRecorder
from cvpst_gym import schedules
from cvpst_gym.simulator import simulate


def run(env_id: str, make, **reset) -> dict[str, float]:
    env = gym.make(env_id)
    agent = make(env.unwrapped.params)
    obs, info = env.reset(seed=0, **reset)
    rec = EpisodeRecorder()
    rec.add(info)
    while True:
        action, _ = agent.predict(obs)
        obs, _, term, trunc, info = env.step(action)
        rec.add(info)
        if term or trunc:
            return rec.summary()


@pytest.mark.parametrize(
    ("agent", "schedule"),
    [(RedlineHold, schedules.CVPSTTorqueLimited()), (ThesisBestFuel, schedules.CVPSTBestFuel())],
)
def test_time_to_100_agrees_with_simulator(agent, schedule):
    """The env run of a baseline and the simulator's run of the same thesis schedule: within 1 %."""
    env = gym.make("cvpst_gym/Accel-v0")
    pt = env.unwrapped.params.powertrain
    sim = simulate(pt, schedule, target_speed=100 / 3.6, t_max=40.0).time_to_speed(100 / 3.6)
    ours = run("cvpst_gym/Accel-v0", agent)["time_to_target_s"]
    assert abs(ours - sim) / sim < 0.01, (ours, sim)


def test_deterministic_numbers():
    """Pinned results of the baselines on the nominal episodes (change only with the physics)."""
    red = run("cvpst_gym/Accel-v0", RedlineHold)
    bfe = run("cvpst_gym/Accel-v0", ThesisBestFuel)
    ool = run("cvpst_gym/EcoAccel-v0", OptimalOperatingLine)
    # Consistent variant (grip, accessories). The hold's feedback acts only once the engine is held:
    # on the approach it overshot to 3515 rpm at the traction limit (4 violation steps before). The
    # end-of-run dump (the last 0.4 s) is worth 0.10 s: 8.830 s without it.
    assert red["time_to_target_s"] == pytest.approx(8.732, abs=2e-3)
    assert red["fuel_g"] == pytest.approx(35.76, abs=0.02)
    hold = run("cvpst_gym/Accel-v0", lambda p: RedlineHold(p, dump_time_s=0.0))
    assert hold["time_to_target_s"] == pytest.approx(8.830, abs=2e-3)
    assert hold["time_to_target_s"] - red["time_to_target_s"] > 0.05
    assert red["violation_steps"] == 0 and red["stop_steps"] == 0
    assert bfe["violation_steps"] == 0 and red["max_engine_speed_rpm"] < 3500.0
    assert bfe["time_to_target_s"] == pytest.approx(9.414, abs=2e-3)
    assert bfe["fuel_g"] == pytest.approx(35.70, abs=0.02)
    assert ool["time_to_target_s"] == pytest.approx(13.89, abs=0.01)
    assert ool["fuel_g"] == pytest.approx(34.08, abs=0.02)
    assert ool["time_to_target_s"] < 15.0  # inside the EcoAccel budget
    assert ool["fuel_g"] < bfe["fuel_g"]


def test_ool_is_redline_hold_on_accel():
    """Accel asks for the maximum power: the E-line ends at the redline at WOT (no dump)."""
    red = run("cvpst_gym/Accel-v0", lambda p: RedlineHold(p, dump_time_s=0.0))
    ool = run("cvpst_gym/Accel-v0", OptimalOperatingLine)
    assert ool["time_to_target_s"] == pytest.approx(red["time_to_target_s"], rel=2e-3)


def test_predict_batch_and_single_agree():
    env = gym.make("cvpst_gym/EcoAccel-v0")
    obs, _ = env.reset(seed=0)
    for name in BASELINES:
        agent = make_baseline(name, env.unwrapped.params)
        a1, state = agent.predict(obs)
        a2, _ = agent.predict(np.stack([obs, obs]))
        assert a1.shape == (2,) and a2.shape == (2, 2) and state is None
        np.testing.assert_array_equal(a1, a2[0])
        assert env.action_space.contains(a1)


def test_unknown_baseline_and_bad_speed():
    env = gym.make("cvpst_gym/Accel-v0")
    with pytest.raises(ValueError, match="baseline must be one of"):
        make_baseline("nope", env.unwrapped.params)
    with pytest.raises(ValueError, match="engine_speed_rpm"):
        RedlineHold(env.unwrapped.params, engine_speed_rpm=5000.0)
