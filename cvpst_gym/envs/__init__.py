"""Gymnasium environments of the CVPST car.

The ids: ``cvpst_gym/Accel-v0``, ``cvpst_gym/EcoAccel-v0`` and ``cvpst_gym/Cycle-v0``.

Importing :mod:`cvpst_gym` registers the ids (scalar entry point and native ``vector_entry_point``).
"""

from cvpst_gym.envs.registration import CYCLE_ENV_IDS, ENV_IDS, register_envs

__all__ = ["CYCLE_ENV_IDS", "ENV_IDS", "register_envs"]

register_envs()
