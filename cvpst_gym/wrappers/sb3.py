"""Present a Gymnasium ``VectorEnv`` (NEXT_STEP autoreset) as a stable-baselines3 ``VecEnv``.

SB3 cannot take a Gymnasium vector env: it expects the old 4-tuple ``(obs, reward, done, infos)``,
a list of per-env info dicts, the reset observation in place of the final one when an episode
ends (the final one goes to ``info["terminal_observation"]``) and ``info["TimeLimit.truncated"]``.
:class:`SB3VecEnv` does exactly what SB3's ``DummyVecEnv`` does around N scalar envs, but for
the native batch: on a step where some sub-environments end it resets just those through
``reset(options={"reset_mask": done})`` so their NEXT_STEP autoreset never fires. Seeds follow
SB3: ``seed(s)`` then ``reset()`` seeds sub-env i with ``s + i``, as ``DummyVecEnv`` does.

Example::

    venv = gym.make_vec("cvpst_gym/Accel-v0", num_envs=8, vectorization_mode="vector_entry_point")
    model = PPO("MlpPolicy", SB3VecEnv(venv)).learn(10_000)
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvIndices, VecEnvObs, VecEnvStepReturn


def _py(x: Any) -> Any:
    """A NumPy scalar as the Python scalar a scalar env's info would hold."""
    if isinstance(x, np.bool_):
        return bool(x)
    if isinstance(x, np.integer):
        return int(x)
    if isinstance(x, np.floating):
        return float(x)
    return x


class SB3VecEnv(VecEnv):
    """SB3 ``VecEnv`` over a Gymnasium ``VectorEnv`` with ``AutoresetMode.NEXT_STEP``.

    Args:
        venv: The vector env, e.g. ``gym.make_vec(..., vectorization_mode="vector_entry_point")``.
    """

    def __init__(self, venv: gym.vector.VectorEnv) -> None:
        """Wrap ``venv``."""
        mode = venv.metadata.get("autoreset_mode", AutoresetMode.NEXT_STEP)
        if mode != AutoresetMode.NEXT_STEP:
            raise ValueError(f"venv must use AutoresetMode.NEXT_STEP, got autoreset_mode={mode!r}")
        self.venv = venv
        self.render_mode = getattr(venv, "render_mode", None)
        super().__init__(venv.num_envs, venv.single_observation_space, venv.single_action_space)
        self._actions: np.ndarray | None = None
        self._keys: list[str] | None = None

    def reset(self) -> VecEnvObs:
        """Reset every sub-env (seeds from :meth:`seed`, options from :meth:`set_options`, once)."""
        seeds = list(self._seeds)
        first = self._options[0]
        if any(o != first for o in self._options):
            raise ValueError("SB3VecEnv passes one options dict to all sub-envs; got different ones")
        obs, info = self.venv.reset(
            seed=seeds if any(s is not None for s in seeds) else None, options=first or None
        )
        self.reset_infos = self._split(info)
        self._reset_seeds()
        self._reset_options()
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        """Store the actions for :meth:`step_wait`."""
        self._actions = np.asarray(actions)

    def step_wait(self) -> VecEnvStepReturn:
        """Step, and reset the sub-envs that ended (their final obs in ``terminal_observation``)."""
        obs, reward, terminated, truncated, info = self.venv.step(self._actions)
        dones = terminated | truncated
        infos = self._split(info)
        for i in range(self.num_envs):
            infos[i]["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
        if np.any(dones):
            obs = np.array(obs)
            reset_obs, reset_info = self.venv.reset(options={"reset_mask": dones})
            reset_infos = self._split(reset_info)
            for i in np.flatnonzero(dones):
                infos[i]["terminal_observation"] = obs[i].copy()
                obs[i] = reset_obs[i]
                self.reset_infos[i] = reset_infos[i]
        return obs, np.asarray(reward, dtype=np.float32), dones, infos

    def _split(self, info: dict[str, Any]) -> list[dict[str, Any]]:
        """Gymnasium's dict of arrays (with ``_key`` masks) → SB3's list of per-env dicts."""
        if self._keys is None:
            self._keys = [k for k in info if not k.startswith("_")]
        cols = [(k, np.asarray(info[k]).tolist()) for k in self._keys if k in info]
        return [{k: _py(v[i]) for k, v in cols} for i in range(self.num_envs)]

    def close(self) -> None:
        """Close the vector env."""
        self.venv.close()

    def get_images(self) -> Sequence[np.ndarray | None]:
        """Frames of the sub-envs the vector env renders (None for the rest)."""
        frames = list(self.venv.render() or ())
        return frames + [None] * (self.num_envs - len(frames))

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        """The vector env's attribute, once per index (all sub-envs share it)."""
        value = getattr(self.venv, attr_name)
        return [value for _ in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        """Set an attribute on the vector env (shared by all sub-envs)."""
        setattr(self.venv, attr_name, value)

    def env_method(
        self, method_name: str, *method_args: Any, indices: VecEnvIndices = None, **method_kwargs: Any
    ) -> list[Any]:
        """Call a method of the vector env once and return its result per index."""
        result = getattr(self.venv, method_name)(*method_args, **method_kwargs)
        return [result for _ in self._get_indices(indices)]

    def env_is_wrapped(self, wrapper_class: type[gym.Wrapper], indices: VecEnvIndices = None) -> list[bool]:
        """A native vector env has no per-env wrappers."""
        return [False for _ in self._get_indices(indices)]
