"""Residual policies: PPO's action is a bounded correction added to a baseline controller's action.

``a = clip(a_base(o) + scale ⊙ a_ppo, −1, 1)`` with ``a_base`` a baseline of
:data:`agents.baselines.AGENTS` computed from the raw (unnormalised) observation. PPO starts from
the baseline (SB3 initialises the action head near zero) and learns where to depart from it; the
env, its reward and its action interface are unchanged. A baseline with controller state (the
drive-cycle tracker's PI integral) keeps it here, one row per env, restarted where
``episode_start`` is True. :class:`ResidualVecEnv` does this inside training (between the SB3
adapter and ``VecNormalize``); :class:`~agents.load.PPOAgent` does the same at evaluation.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from stable_baselines3.common.vec_env import VecEnv, VecEnvWrapper
from stable_baselines3.common.vec_env.base_vec_env import VecEnvObs, VecEnvStepReturn

from agents.baselines import make_baseline
from cvpst_gym.envs.params import EnvParams


class Residual:
    """The residual composition ``clip(base(o) + scale · a, −1, 1)``."""

    def __init__(self, base: str, params: EnvParams, scale: Sequence[float] = (0.5, 0.5)) -> None:
        """Residual on baseline ``base`` (a key of :data:`agents.baselines.BASELINES`)."""
        self.base_name = base
        self.base = make_baseline(base, params)
        self.scale = np.asarray(scale, dtype=np.float64)
        if self.scale.shape != (2,) or not np.all(self.scale > 0):
            raise ValueError(f"residual scale must be two numbers > 0, got scale={list(scale)}")

        self._state: object = None

    def compose(
        self, raw_obs: np.ndarray, action: np.ndarray, episode_start: np.ndarray | None = None
    ) -> np.ndarray:
        """The env action for raw observations ``(n, n_obs)`` and PPO actions ``(n, 2)``.

        ``episode_start`` (one bool per row) restarts the baseline's state in those rows.
        """
        base, self._state = self.base.predict(np.atleast_2d(raw_obs), self._state, episode_start)
        a = np.clip(np.atleast_2d(action), -1.0, 1.0)
        return np.clip(base + self.scale * a, -1.0, 1.0).astype(np.float32)


class ResidualVecEnv(VecEnvWrapper):
    """A VecEnv whose actions are residuals on a baseline (module docstring)."""

    def __init__(self, venv: VecEnv, residual: Residual) -> None:
        """Wrap ``venv`` (raw observations) with ``residual``."""
        super().__init__(venv)
        self.residual = residual
        self._obs: np.ndarray | None = None
        self._start = np.ones(venv.num_envs, dtype=bool)

    def reset(self) -> VecEnvObs:
        """Reset and remember the raw observation."""
        obs = self.venv.reset()
        self._obs = np.asarray(obs)
        self._start = np.ones(self.num_envs, dtype=bool)
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        """Compose the residual with the baseline's action on the last raw observation."""
        assert self._obs is not None, "reset() before step()"
        self.venv.step_async(self.residual.compose(self._obs, actions, self._start))

    def step_wait(self) -> VecEnvStepReturn:
        """Step and remember the raw observation (the reset one where an episode ended)."""
        obs, reward, done, infos = self.venv.step_wait()
        self._obs = np.asarray(obs)
        self._start = np.asarray(done, dtype=bool).copy()
        return obs, reward, done, infos
