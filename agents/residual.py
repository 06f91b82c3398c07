"""Residual policies: the trained policy's action is a bounded correction added to a baseline's action.

``a = clip(a_base(o) + scale ⊙ a_policy, −1, 1)`` with ``a_base`` a baseline of
:data:`agents.baselines.AGENTS` computed from the raw (unnormalised) observation. PPO starts from
the baseline (SB3 initialises the action head near zero) and learns where to depart from it; the
env, its reward and its action interface are unchanged, so SAC and TD3 train on it alike (their
first, random ``learning_starts`` actions are uniform corrections around the baseline). A
baseline with controller state (the drive-cycle tracker's PI integral) keeps it here, one row per
env, restarted where ``episode_start`` is True. :class:`ResidualVecEnv` does this inside
``cvpst train`` (between the SB3 adapter and ``VecNormalize``); :class:`ResidualWrapper` does it on
one Gymnasium env, which is how rl-zoo3 (and plain SB3's ``make_vec_env(wrapper_class=...)``)
trains the same agent: the configs' ``env_wrapper: [agents.residual.ResidualWrapper: {base:
redline, scale: [0.5, 0.5]}]`` selects it, and ``cvpst train`` reads the same key
(:func:`agents.train.load_config`). :class:`~agents.load.ModelAgent` composes the same way at
evaluation.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, SupportsFloat

import gymnasium as gym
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
        self.last_base: np.ndarray | None = None
        """The baseline's actions ``(n, 2)`` of the last :meth:`compose`."""

    def compose(
        self, raw_obs: np.ndarray, action: np.ndarray, episode_start: np.ndarray | None = None
    ) -> np.ndarray:
        """The env action for raw observations ``(n, n_obs)`` and policy actions ``(n, 2)``.

        ``episode_start`` (one bool per row) restarts the baseline's state in those rows.
        """
        base, self._state = self.base.predict(np.atleast_2d(raw_obs), self._state, episode_start)
        self.last_base = base
        a = np.clip(np.atleast_2d(action), -1.0, 1.0)
        return np.clip(base + self.scale * a, -1.0, 1.0).astype(np.float32)


class ResidualVecEnv(VecEnvWrapper):
    """A VecEnv whose actions are residuals on a baseline (module docstring).

    Any ``compose(raw_obs, action, episode_start)`` serves: ``cvpst train`` also wraps the
    engine-speed action (:class:`agents.setpoint.EngineSpeedAction`) in it.
    """

    def __init__(self, venv: VecEnv, residual: Residual | Any) -> None:
        """Wrap ``venv`` (raw observations) with ``residual`` (or another composition of its actions)."""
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


class ComposedActionWrapper(gym.Wrapper[np.ndarray, np.ndarray, np.ndarray, np.ndarray]):
    """One env whose action is composed from the policy's by ``composer.compose(raw_obs, a, episode_start)``.

    The single-env form of :class:`ResidualVecEnv`: the observation, reward and action space are
    the env's; the env receives the composition on the raw observation of the previous step (of the
    reset on the first step, which is flagged as an episode start). :attr:`env_action` is the last
    step's. :class:`ResidualWrapper` and :class:`agents.setpoint.EngineSpeedWrapper` are its forms.
    """

    def __init__(self, env: gym.Env, composer: Any) -> None:
        """Wrap ``env`` with ``composer``."""
        super().__init__(env)
        self.composer = composer
        self._obs: np.ndarray | None = None
        self._start = True
        self.env_action: np.ndarray | None = None

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Reset the env; the next step is an episode start for the composer."""
        obs, info = self.env.reset(seed=seed, options=options)
        self._obs, self._start = np.asarray(obs), True
        return obs, info

    def step(self, action: np.ndarray) -> tuple[np.ndarray, SupportsFloat, bool, bool, dict[str, Any]]:
        """Step the env with the composition of ``action``."""
        if self._obs is None:
            raise RuntimeError(f"{type(self).__name__}: reset() before step()")
        start = np.array([self._start])
        self.env_action = self.composer.compose(self._obs[None], np.asarray(action)[None], start)[0]
        obs, reward, terminated, truncated, info = self.env.step(self.env_action)
        self._obs, self._start = np.asarray(obs), False
        return obs, reward, terminated, truncated, info


class ResidualWrapper(ComposedActionWrapper):
    """One env whose actions are residuals on a baseline (module docstring): rl-zoo3's ``env_wrapper``.

    The observation, reward and action space are the env's; the action the policy gives is the
    correction, the env receives ``clip(base(o) + scale · clip(a, −1, 1), −1, 1)`` with ``o`` the
    raw observation of the previous step (of the reset on the first step, which restarts the
    baseline's state). :attr:`base_action` and :attr:`env_action` are the last step's.

    Args:
        env: A cvpst env (its ``unwrapped.params`` build the baseline).
        base: The baseline's name (a key of :data:`agents.baselines.AGENTS`).
        scale: Scale of the policy's action per action entry (two numbers > 0).
    """

    def __init__(self, env: gym.Env, base: str, scale: Sequence[float] = (0.5, 0.5)) -> None:
        """Wrap ``env`` with the residual on ``base``."""
        self.residual = Residual(base, env.unwrapped.params, scale)  # type: ignore[attr-defined]
        super().__init__(env, self.residual)

    @property
    def base_action(self) -> np.ndarray | None:
        """The baseline's action of the last step (None before the first)."""
        last = self.residual.last_base
        return None if last is None else np.asarray(last)[0]
