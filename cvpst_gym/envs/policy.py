"""One base for policies that act on the env's observation, with stable-baselines3's ``predict``.

SB3 evaluates anything with ``predict(observation, state=None, episode_start=None,
deterministic=False) -> (actions, state)`` (its ``PolicyPredictor``), on one observation or a
batch. :class:`ObservationPolicy` writes that method once: the batching (a single observation is a
batch of one, and comes back as one action), the float64 copy of the observation, the clip to the
action space and the float32 cast. A subclass writes only its batch law,
:meth:`ObservationPolicy.batch_predict`, on a 2-D observation ``(n, n_obs)``, and reads the physical
values with :meth:`ObservationPolicy.physical` (:func:`cvpst_gym.envs.observation.unscale` with the
env's published observation table). The baselines of ``agents`` and a loaded PPO model derive from
it, as does :class:`cvpst_gym.envs.baselines.EngineSpeedTracker`.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from cvpst_gym.envs import observation as obs_mod
from cvpst_gym.envs.params import EnvParams


class ObservationPolicy:
    """SB3's ``predict`` over a batch law on the env's scaled observation (module docstring).

    Args:
        params: The env's parameters (``env.unwrapped.params``): the car, the task and the
            observation table the policy unscales with.
    """

    name = "policy"
    """The policy's name in tables and on ``cvpst evaluate --agents``."""

    def __init__(self, params: EnvParams) -> None:
        """Keep ``params`` and the scaling of its observation table."""
        self.params = params
        self.observation_entries = params.observation_table()
        self.scaling = obs_mod.scaling(self.observation_entries)

    def physical(self, observation: np.ndarray) -> np.ndarray:
        """The observation(s) in physical SI units, ``(n, n_obs)`` float64 (speeds m/s, engine rad/s)."""
        return obs_mod.unscale(self.scaling, np.atleast_2d(observation))

    def batch_predict(
        self, observation: np.ndarray, state: Any, episode_start: np.ndarray | None, deterministic: bool
    ) -> tuple[np.ndarray, Any]:
        """The policy's law: actions ``(n, n_act)`` for observations ``(n, n_obs)`` (float64, scaled).

        ``state`` and ``episode_start`` are :meth:`predict`'s (a stateless law returns ``state``
        unchanged). The actions may leave [-1, 1]: :meth:`predict` clips them.
        """
        raise NotImplementedError

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = False,
    ) -> tuple[np.ndarray, Any]:
        """Actions for one observation ``(n_obs,)`` or a batch ``(n, n_obs)`` (SB3's signature).

        Returns ``(actions, state)``: float32 actions in [-1, 1], ``(n_act,)`` for one observation,
        ``(n, n_act)`` for a batch; the state as :meth:`batch_predict` returns it.
        """
        obs = np.ascontiguousarray(np.atleast_2d(np.asarray(observation, dtype=np.float64)))
        actions, state = self.batch_predict(obs, state, episode_start, deterministic)
        a = np.clip(actions, -1.0, 1.0).astype(np.float32)
        return (a[0] if np.ndim(observation) == 1 else a), state
