"""Symlog input features: chosen observation entries, in physical units, on a symmetric log scale.

The env scales every observation entry affinely from its physical range to [-1, 1]
(:func:`cvpst_gym.envs.params.observation_table`). For the gap to the target speed that range is
[−297.8, 200] km/h, so the last 3 km/h of an Accel run — where the optimum drops the ratio to hand
the engine's kinetic energy to the car — span 0.012 of the input. A policy then needs a weight of
~100 to act on them, and neither PPO nor ES grew one (docs/results.md, "Accel: the end-of-run
dump"). The symmetric log of DreamerV3 (Hafner et al. 2023, "Mastering Diverse Domains through
World Models"), ``symlog(x) = sign(x) ln(1 + |x|)``, of the entry in SI units (the gap in m/s)
keeps the whole range and gives its last metres per second a slope of ~1: symlog of a 3 km/h gap
is 0.61, of 100 km/h 3.36.

:class:`SymlogFeatures` is an SB3 features extractor: the observation with the symlog of the
listed columns appended, ``(n, n_obs + k)``. It is saved and loaded with the policy (SB3 records
the class and its keyword arguments), so ``cvpst evaluate --agents es:PATH`` computes it as
training did. :func:`symlog_features` is the same in NumPy (float64), for ES's population.
:func:`symlog_spec` turns entry names into the extractor's keyword arguments for an env's
observation table. An ES section selects it with ``policy_kwargs: {symlog: [speed_gap]}``
(:mod:`agents.es`); the policy learns from scratch on these inputs, no rule is added.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
import torch as th
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor

from cvpst_gym.envs import observation as obs_mod
from cvpst_gym.envs.params import EnvParams

__all__ = ["SymlogFeatures", "symlog_features", "symlog_spec"]


def symlog_spec(params: EnvParams, names: Sequence[str]) -> dict[str, list[Any]]:
    """The keyword arguments of :class:`SymlogFeatures` for entries ``names`` of ``params``' observation.

    ``{"names", "columns", "half", "centre"}``. One ``ValueError`` naming the entry and the
    observation's entries for a name it does not have, or for a name given twice.
    """
    entries = params.observation_table()
    known = [e.name for e in entries]
    if not isinstance(names, (list, tuple)) or not names:
        raise ValueError(
            f"policy_kwargs.symlog must be a non-empty list of observation entries, got {names!r}"
        )
    for name in names:
        if name not in known:
            raise ValueError(
                f"policy_kwargs.symlog: {name!r} is not an observation entry; the entries are {known}"
            )
    if len(set(names)) != len(names):
        raise ValueError(f"policy_kwargs.symlog must name each entry once, got {list(names)}")
    sc = obs_mod.scaling(entries)
    cols = [known.index(n) for n in names]
    return {
        "names": list(names),
        "columns": cols,
        "half": [float(sc.half[c]) for c in cols],
        "centre": [float(sc.centre[c]) for c in cols],
    }


def symlog_features(
    obs: np.ndarray, columns: Sequence[int], half: Sequence[float], centre: Sequence[float]
) -> np.ndarray:
    """Scaled observations ``(n, n_obs)`` with the symlog of ``columns`` in physical units appended."""
    o = np.asarray(obs, dtype=np.float64)
    x = o[:, list(columns)] * np.asarray(half) + np.asarray(centre)
    return np.concatenate((o, np.sign(x) * np.log1p(np.abs(x))), axis=1)


class SymlogFeatures(BaseFeaturesExtractor):
    """The observation and the symlog of its ``columns`` in physical units (module docstring).

    Args:
        observation_space: The env's (scaled) observation space, a 1-D box.
        columns: Observation columns to append on the symlog scale.
        half: Each column's half range (physical value = scaled · half + centre).
        centre: Each column's centre.
        names: The columns' entry names (recorded with the model, for a resume's check).
    """

    def __init__(
        self,
        observation_space: gym.spaces.Box,
        columns: Sequence[int],
        half: Sequence[float],
        centre: Sequence[float],
        names: Sequence[str] = (),
    ) -> None:
        """The extractor for ``observation_space``."""
        n = int(observation_space.shape[0])
        if not (len(columns) == len(half) == len(centre)) or not all(0 <= c < n for c in columns):
            raise ValueError(
                f"SymlogFeatures: columns, half and centre must be as long as each other, columns in "
                f"[0, {n}), got columns={list(columns)}, half={list(half)}, centre={list(centre)}"
            )
        super().__init__(observation_space, features_dim=n + len(columns))
        self.columns = [int(c) for c in columns]
        self.names = list(names)
        self.half, self.centre = [float(h) for h in half], [float(c) for c in centre]
        self.register_buffer("_cols", th.as_tensor(self.columns, dtype=th.long), persistent=False)
        self.register_buffer("_half", th.as_tensor(list(half), dtype=th.float32), persistent=False)
        self.register_buffer("_centre", th.as_tensor(list(centre), dtype=th.float32), persistent=False)

    def forward(self, observations: th.Tensor) -> th.Tensor:
        """``(n, n_obs)`` → ``(n, n_obs + k)``."""
        x = observations.index_select(1, self._cols) * self._half + self._centre
        return th.cat((observations, th.sign(x) * th.log1p(th.abs(x))), dim=1)
