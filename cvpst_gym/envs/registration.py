"""Registration of the environment ids (string entry points; kwargs JSON-able)."""

from __future__ import annotations

import gymnasium as gym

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
    """Register every id of :data:`ENV_IDS` and :data:`CYCLE_ENV_IDS` (idempotent).

    No ``max_episode_steps`` is registered: the episode's length follows the env's own keywords
    (``time_limit_s``, ``dt``, the cycle and ``window_s``), and the env truncates itself there. A
    registered step limit would be a second, fixed limit that cuts a longer budget or cycle short
    (an EcoAccel budget of 30 s ended at 15 s, a 3000 s user cycle at 1800 s).
    """
    for ids, entry_point in ((ENV_IDS, ENTRY_POINT), (CYCLE_ENV_IDS, CYCLE_ENTRY_POINT)):
        for env_id, kwargs in ids.items():
            if env_id in gym.registry:
                continue
            gym.register(
                id=env_id,
                entry_point=entry_point,
                vector_entry_point=VECTOR_ENTRY_POINT,
                max_episode_steps=None,
                kwargs=dict(kwargs),
            )
