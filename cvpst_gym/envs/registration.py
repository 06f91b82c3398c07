"""Registration of the environment ids (string entry points; kwargs JSON-able)."""

from __future__ import annotations

import gymnasium as gym

from cvpst_gym.envs.core import DEFAULT_DT
from cvpst_gym.envs.tasks import TASKS

ENTRY_POINT = "cvpst_gym.envs.accel_env:CVPSTAccelEnv"
VECTOR_ENTRY_POINT = "cvpst_gym.envs.vector_env:CVPSTVectorEnv"

ENV_IDS: dict[str, dict] = {
    "cvpst_gym/Accel-v0": {"task": "accel"},
    "cvpst_gym/EcoAccel-v0": {"task": "eco_accel"},
}
"""Registered ids and their spec kwargs (one class, different keywords)."""


def register_envs() -> None:
    """Register every id of :data:`ENV_IDS` (idempotent)."""
    for env_id, kwargs in ENV_IDS.items():
        if env_id in gym.registry:
            continue
        steps = round(TASKS[kwargs["task"]].time_limit / DEFAULT_DT)
        gym.register(
            id=env_id,
            entry_point=ENTRY_POINT,
            vector_entry_point=VECTOR_ENTRY_POINT,
            max_episode_steps=steps,
            kwargs=dict(kwargs),
        )
