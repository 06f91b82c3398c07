"""The SB3 algorithms ``cvpst train`` trains and ``cvpst evaluate`` loads: PPO, SAC and TD3 by name.

Each algorithm has the keyword arguments a config section may set (:data:`KEYS`), its shipped
config (:func:`default_config`) and its class (:func:`algo_class`, imported only when asked). The
off-policy algorithms (:data:`OFF_POLICY`) also read rl-zoo3's ``noise_type``/``noise_std``
(:data:`NOISE_KEYS`), which :func:`model_kwargs` turns into SB3's action noise. A model's
algorithm is recorded in its run's ``config.yml`` and in its exported sidecar as ``algo``; a record
without it is PPO's (the models shipped before SAC and TD3).
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import numpy as np

from cvpst_gym.config import configs_dir

__all__ = [
    "ALGOS", "KEYS", "NOISE_KEYS", "OFF_POLICY", "PPO_KEYS", "SAC_KEYS", "TD3_KEYS", "algo_class",
    "check_algo", "default_config", "learning_rate", "model_kwargs", "saved_algo",
]  # fmt: skip

PPO_KEYS = (
    "n_steps", "batch_size", "n_epochs", "gamma", "gae_lambda", "clip_range", "clip_range_vf",
    "normalize_advantage", "ent_coef", "vf_coef", "max_grad_norm", "use_sde", "sde_sample_freq",
    "target_kl", "learning_rate", "policy_kwargs",
)  # fmt: skip
"""PPO keyword arguments a config section may set."""
_OFF_POLICY_KEYS = (
    "learning_rate", "buffer_size", "learning_starts", "batch_size", "tau", "gamma", "train_freq",
    "gradient_steps", "policy_kwargs",
)  # fmt: skip
SAC_KEYS = (
    *_OFF_POLICY_KEYS, "ent_coef", "target_update_interval", "target_entropy", "use_sde",
    "sde_sample_freq", "use_sde_at_warmup",
)  # fmt: skip
"""SAC keyword arguments a config section may set (SB3 2.3's signature; ``optimize_memory_usage``
is left out: SB3 refuses it with the replay buffer's handling of time-limit truncations)."""
TD3_KEYS = (*_OFF_POLICY_KEYS, "policy_delay", "target_policy_noise", "target_noise_clip")
"""TD3 keyword arguments a config section may set."""
ES_KEYS = (
    "pairs", "sigma", "sigma_final", "learning_rate", "weight_decay", "episodes", "nominal_episode",
    "policy_kwargs",
)  # fmt: skip
"""Evolution strategies' keys (:mod:`agents.es`, not SB3: a section of ``es.yml``)."""
KEYS: dict[str, tuple[str, ...]] = {"ppo": PPO_KEYS, "sac": SAC_KEYS, "td3": TD3_KEYS, "es": ES_KEYS}
"""The keyword arguments of each algorithm, by name."""
ALGOS = tuple(KEYS)
"""The algorithm names: ``--algo`` and the ``ppo:``/``sac:``/``td3:``/``es:`` agents of ``cvpst evaluate``."""
OFF_POLICY = ("sac", "td3")
"""Algorithms with a replay buffer (and rl-zoo3's action noise keys)."""
NOISE_KEYS = ("noise_type", "noise_std")
"""rl-zoo3's action noise of an off-policy section: ``noise_type: normal`` (or
``ornstein-uhlenbeck``) with ``noise_std``, the same standard deviation on every action entry."""
NOISE_TYPES = ("normal", "ornstein-uhlenbeck")
"""The values of ``noise_type``."""


def check_algo(option: str, name: str) -> str:
    """``name`` if it is an algorithm of :data:`ALGOS`, else ``ValueError`` naming ``option``."""
    if name not in ALGOS:
        raise ValueError(f"{option} must be one of {', '.join(ALGOS)}, got {option}={name!r}")
    return name


def default_config(algo: str) -> Path:
    """The shipped config of ``algo``: ``ppo.yml``, ``sac.yml``, ``td3.yml`` or ``es.yml`` (package data)."""
    return configs_dir() / f"{check_algo('algo', algo)}.yml"


def algo_class(algo: str) -> Any:
    """The SB3 class of ``algo``, or for ``es`` its policies' loader (torch is imported here, not before)."""
    if check_algo("algo", algo) == "es":
        from agents.es import ES

        return ES
    import stable_baselines3

    return getattr(stable_baselines3, check_algo("algo", algo).upper())


def allowed_keys(algo: str) -> tuple[str, ...]:
    """The keys a section for ``algo`` may set beside the run keys: its keywords and, off-policy, noise."""
    return KEYS[algo] + (NOISE_KEYS if algo in OFF_POLICY else ())


def learning_rate(value: Any) -> Any:
    """A float, or rl-zoo3's ``"lin_<x>"`` (linear decay from x to 0) as a schedule."""
    if isinstance(value, str):
        m = re.fullmatch(r"lin_([0-9.eE+-]+)", value)
        if not m:
            raise ValueError(f"learning_rate must be a number or 'lin_<number>', got {value!r}")
        x = float(m.group(1))
        return lambda progress: progress * x
    return float(value)


def action_noise(noise_type: str, noise_std: float, n_actions: int) -> Any:
    """SB3's action noise for rl-zoo3's ``noise_type``/``noise_std`` (SB3 vectorises it per env)."""
    from stable_baselines3.common.noise import NormalActionNoise, OrnsteinUhlenbeckActionNoise

    mean, sigma = np.zeros(n_actions), np.full(n_actions, float(noise_std))
    if noise_type == "normal":
        return NormalActionNoise(mean=mean, sigma=sigma)
    return OrnsteinUhlenbeckActionNoise(mean=mean, sigma=sigma)


def model_kwargs(algo: str, cfg: dict[str, Any], n_actions: int) -> dict[str, Any]:
    """``algo``'s constructor keywords from a checked section (:func:`agents.train.load_config`).

    ``learning_rate: lin_<x>`` becomes a schedule, ``train_freq: [n, episode]`` SB3's tuple and
    ``noise_type``/``noise_std`` the ``action_noise``.
    """
    kwargs = {k: cfg[k] for k in KEYS[algo] if k in cfg}
    if "learning_rate" in kwargs:
        kwargs["learning_rate"] = learning_rate(kwargs["learning_rate"])
    if isinstance(kwargs.get("train_freq"), list):
        kwargs["train_freq"] = tuple(kwargs["train_freq"])
    if "noise_type" in cfg:
        kwargs["action_noise"] = action_noise(cfg["noise_type"], cfg["noise_std"], n_actions)
    return kwargs


_POLICY_MODULES = {
    "stable_baselines3.common.policies": "ppo",
    "stable_baselines3.sac.policies": "sac",
    "stable_baselines3.td3.policies": "td3",
}


def saved_algo(data: dict[str, Any]) -> str | None:
    """The algorithm of a model zip's ``data`` (its policy class's module), None if not one of ours."""
    policy = data.get("policy_class")
    module = policy.get("__module__") if isinstance(policy, dict) else None
    return _POLICY_MODULES.get(str(module))
