"""Keyboard play: the envs map the arrow keys to actions for gymnasium.utils.play."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import cvpst_gym  # noqa: F401  (registers the ids)
from cvpst_gym.envs.keys import ARROWS

UP, DOWN, LEFT, RIGHT = (ARROWS[k] for k in ("up", "down", "left", "right"))


@pytest.mark.parametrize("env_id", ["cvpst_gym/Accel-v0", "cvpst_gym/EcoAccel-v0", "cvpst_gym/Cycle-v0"])
def test_arrow_keys_give_actions_play_accepts(env_id):
    env = gym.make(env_id, render_mode="rgb_array")
    keys = env.get_wrapper_attr("get_keys_to_action")()  # what play() calls through the wrappers
    assert len(keys) == 8 and all(k == tuple(sorted(k)) for k in keys)
    for combo, action in keys.items():
        assert all(isinstance(k, int) for k in combo) and action in env.action_space, combo
    np.testing.assert_array_equal(keys[(UP,)], [0.0, 1.0])
    np.testing.assert_array_equal(keys[(DOWN,)], [0.0, -1.0])
    np.testing.assert_array_equal(keys[(RIGHT,)], [-1.0, 0.0])
    np.testing.assert_array_equal(keys[tuple(sorted((UP, LEFT)))], [1.0, 1.0])
    np.testing.assert_array_equal(keys[tuple(sorted((DOWN, RIGHT)))], [-1.0, -1.0])


def test_up_drives_and_right_lowers_the_ratio():
    env = gym.make("cvpst_gym/Accel-v0")
    keys = env.unwrapped.get_keys_to_action()
    env.reset(seed=0)
    for _ in range(20):
        _, _, _, _, info = env.step(keys[(UP,)])
    assert info["throttle"] == 1.0 and info["speed_kmh"] > 10.0
    rc = info["variator_ratio"]
    _, _, _, _, info = env.step(keys[tuple(sorted((UP, RIGHT)))])
    assert info["variator_ratio"] < rc


def test_key_codes_are_pygames():
    pygame = pytest.importorskip("pygame", reason="pygame (play's dependency) is not installed")
    want = {"up": pygame.K_UP, "down": pygame.K_DOWN, "right": pygame.K_RIGHT, "left": pygame.K_LEFT}
    assert want == ARROWS
