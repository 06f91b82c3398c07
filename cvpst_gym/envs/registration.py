"""Registration of the environment ids (string entry points; kwargs JSON-able)."""

from __future__ import annotations

import gymnasium as gym

from cvpst_gym.envs.params import DEFAULT_DT
from cvpst_gym.envs.tasks import TASKS

ENTRY_POINT = "cvpst_gym.envs.accel_env:CVPSTAccelEnv"
VECTOR_ENTRY_POINT = "cvpst_gym.envs.vector_env:CVPSTVectorEnv"

ENV_IDS: dict[str, dict] = {
    "cvpst_gym/Accel-v0": {"task": "accel"},
    "cvpst_gym/EcoAccel-v0": {"task": "eco_accel"},
}
"""Registered ids and their spec kwargs (one class, different keywords)."""

CYCLE_ENTRY_POINT = "cvpst_gym.envs.cycle_env:CVPSTCycleEnv"
CYCLE_ENV_IDS: dict[str, dict] = {
    "cvpst_gym/Cycle-v0": {"task": "cycle"},
}
"""Drive-cycle ids (same core and vector env, the cycle task); kept apart from :data:`ENV_IDS`,
whose ids all take the Accel keywords (target speed, time limit)."""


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
    for env_id, kwargs in CYCLE_ENV_IDS.items():
        if env_id in gym.registry:
            continue
        gym.register(
            id=env_id,
            entry_point=CYCLE_ENTRY_POINT,
            vector_entry_point=VECTOR_ENTRY_POINT,
            max_episode_steps=cycle_episode_steps(),
            kwargs=dict(kwargs),
        )


def cycle_episode_steps() -> int:
    """Steps of the longest shipped cycle (WLTC class 3b, 1800 s → 18000 steps of 0.1 s)."""
    from cvpst_gym.cycles import CYCLES, load_cycle

    return round(max(load_cycle(name).duration for name in CYCLES) / DEFAULT_DT)
