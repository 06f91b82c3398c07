"""Adapters between the environments and other libraries."""

from cvpst_gym.wrappers.sb3 import SB3VecEnv

__all__ = ["SB3VecEnv"]
