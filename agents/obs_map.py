"""The observation of one env configuration in the scaling of another (a trained policy's).

The env's observation is each physical quantity mapped affinely from its range to [-1, 1]
(:func:`cvpst_gym.envs.params.observation_table`). The ranges depend on the configuration in one
place: the *time left* entry spans the task's longest episode. A Cycle-v0 policy trained on 150 s
windows has seen time left ∈ [0, 150] s on that scale; evaluated on a whole 1369 s UDDS, the same
entry would arrive on a 1369 s scale. :class:`ObservationMap` unscales with the env's table and
rescales (and clips) with the training table, so the policy always sees its training scaling —
a whole cycle then reads as "at least a window left" until its last window.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from stable_baselines3.common.vec_env import VecEnv, VecEnvWrapper
from stable_baselines3.common.vec_env.base_vec_env import VecEnvObs, VecEnvStepReturn

from cvpst_gym.envs.params import EnvParams, observation_table


class ObservationMap:
    """Observations of the env ``source`` expressed in the scaling of the env ``target``."""

    def __init__(self, source: EnvParams, target: EnvParams) -> None:
        """Map from ``source``'s observation table to ``target``'s (same entries, other ranges)."""
        src, dst = observation_table(source), observation_table(target)
        if [e.name for e in src] != [e.name for e in dst]:
            raise ValueError(
                "the observation entries differ between the env and the policy's training env: "
                f"{[e.name for e in src]} vs {[e.name for e in dst]}"
            )
        lo_s, hi_s = (np.array([getattr(e, k) for e in src]) for k in ("low", "high"))
        lo_d, hi_d = (np.array([getattr(e, k) for e in dst]) for k in ("low", "high"))
        # o_dst = (x − c_d) / h_d with x = o_src h_s + c_s
        self.gain = (hi_s - lo_s) / (hi_d - lo_d)
        self.offset = ((lo_s + hi_s) - (lo_d + hi_d)) / (hi_d - lo_d)
        self.identity = bool(np.allclose(self.gain, 1.0) and np.allclose(self.offset, 0.0))

    def __call__(self, observation: np.ndarray) -> np.ndarray:
        """The observation(s) on the target scaling, clipped to [-1, 1], float32."""
        if self.identity:
            return np.asarray(observation, dtype=np.float32)
        o = np.asarray(observation, dtype=np.float64) * self.gain + self.offset
        return np.clip(o, -1.0, 1.0).astype(np.float32)


def training_params(env_id: str, env_kwargs: dict[str, Any] | None) -> EnvParams:
    """The parameters of ``env_id`` (its registered kwargs) with a training run's ``env_kwargs``."""
    import gymnasium as gym

    import cvpst_gym  # noqa: F401  (registers the ids)
    from cvpst_gym.envs.params import make_params

    return make_params(**{**gym.spec(env_id).kwargs, **(env_kwargs or {})})


class MappedObservationVecEnv(VecEnvWrapper):
    """A VecEnv whose observations go through an :class:`ObservationMap` (terminal ones too)."""

    def __init__(self, venv: VecEnv, mapping: ObservationMap) -> None:
        """Wrap ``venv``."""
        super().__init__(venv)
        self.mapping = mapping

    def reset(self) -> VecEnvObs:
        """Reset and map."""
        return self.mapping(self.venv.reset())

    def step_wait(self) -> VecEnvStepReturn:
        """Step and map."""
        obs, reward, done, infos = self.venv.step_wait()
        for info in infos:
            if "terminal_observation" in info:
                info["terminal_observation"] = self.mapping(info["terminal_observation"])
        return self.mapping(obs), reward, done, infos
