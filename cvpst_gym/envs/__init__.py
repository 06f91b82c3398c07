"""Gymnasium environments of the CVPST car: ``cvpst_gym/Accel-v0`` and ``cvpst_gym/EcoAccel-v0``.

Importing :mod:`cvpst_gym` registers both ids (scalar entry point and native ``vector_entry_point``).
"""

from cvpst_gym.envs.registration import ENV_IDS, register_envs

__all__ = ["ENV_IDS", "register_envs"]

register_envs()
