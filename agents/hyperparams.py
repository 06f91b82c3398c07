"""Rules for the values of a training config section, checked before a run directory exists.

One rule per key of :data:`agents.algos.KEYS` (PPO's, SAC's, TD3's, ES's) and the run keys: its type and
its range; SAC's ``ent_coef`` and ``target_entropy`` may also be ``auto`` (``ent_coef: auto_<x>``:
learnt from x), ``train_freq`` is ``n`` or ``[n, step|episode]``.
``gamma: .nan`` trained on NaN and ended in a torch error, leaving a run directory behind; here
it is one ``ValueError`` naming the file, the key, the value and the rule.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

__all__ = ["RULES", "check_section"]


@dataclass(frozen=True, slots=True)
class Rule:
    """A number in a range (``lo``/``hi`` None: unbounded; ``*_open``: bound excluded)."""

    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False
    integer: bool = False
    optional: bool = False
    """None is allowed (SB3's "off")."""

    def text(self) -> str:
        """The rule in words, e.g. ``a finite number in (0, 1]``."""
        kind = "an integer" if self.integer else "a finite number"
        if self.lo is not None and self.hi is not None:
            rng = f" in {'(' if self.lo_open else '['}{self.lo:g}, {self.hi:g}{')' if self.hi_open else ']'}"
        elif self.lo is not None:
            rng = f" {'>' if self.lo_open else '>='} {self.lo:g}"
        elif self.hi is not None:
            rng = f" {'<' if self.hi_open else '<='} {self.hi:g}"
        else:
            rng = ""
        return kind + rng + (" or null" if self.optional else "")

    def ok(self, x: Any) -> bool:
        """True if ``x`` satisfies the rule."""
        if x is None:
            return self.optional
        if isinstance(x, bool) or not isinstance(x, int | float) or not math.isfinite(x):
            return False
        if self.integer and not float(x).is_integer():
            return False
        if self.lo is not None and (x <= self.lo if self.lo_open else x < self.lo):
            return False
        return not (self.hi is not None and (x >= self.hi if self.hi_open else x > self.hi))


RULES: dict[str, Rule] = {
    "n_timesteps": Rule(lo=1, integer=True),
    "n_envs": Rule(lo=1, integer=True),
    "n_steps": Rule(lo=1, integer=True),
    "batch_size": Rule(lo=1, integer=True),
    "n_epochs": Rule(lo=1, integer=True),
    "gamma": Rule(lo=0, hi=1, lo_open=True),
    "gae_lambda": Rule(lo=0, hi=1),
    "clip_range": Rule(lo=0, lo_open=True),
    "clip_range_vf": Rule(lo=0, lo_open=True, optional=True),
    "ent_coef": Rule(lo=0),
    "vf_coef": Rule(lo=0),
    "max_grad_norm": Rule(lo=0, lo_open=True),
    "target_kl": Rule(lo=0, lo_open=True, optional=True),
    "sde_sample_freq": Rule(lo=-1, integer=True),
    "learning_rate": Rule(lo=0, lo_open=True),
    "buffer_size": Rule(lo=1, integer=True),
    "learning_starts": Rule(lo=0, integer=True),
    "tau": Rule(lo=0, hi=1, lo_open=True),
    "gradient_steps": Rule(lo=-1, integer=True),
    "target_update_interval": Rule(lo=1, integer=True),
    "policy_delay": Rule(lo=1, integer=True),
    "target_policy_noise": Rule(lo=0),
    "target_noise_clip": Rule(lo=0),
    "noise_std": Rule(lo=0),
    "target_entropy": Rule(),
    "pairs": Rule(lo=1, integer=True),
    "sigma": Rule(lo=0, lo_open=True),
    "sigma_final": Rule(lo=0, lo_open=True, optional=True),
    "weight_decay": Rule(lo=0),
    "episodes": Rule(lo=0, integer=True),
}
"""Numeric keys and their rules (SB3's PPO, SAC and TD3 document the same ranges; ``gradient_steps:
-1``: as many as env steps)."""
_BOOLS = ("normalize_advantage", "use_sde", "use_sde_at_warmup", "nominal_episode")
_AUTO = ("ent_coef", "target_entropy")
"""SAC's keys that may be ``auto`` instead of a number (``ent_coef`` also ``auto_<x>``)."""


def _lin_rate(value: str) -> Any:
    """The start value of rl-zoo3's ``lin_<x>`` learning rate (None if not of that form)."""
    m = re.fullmatch(r"lin_(.+)", value)
    try:
        return float(m.group(1)) if m else None
    except ValueError:
        return None


def _auto(key: str, value: str) -> Any:
    """SAC's ``auto`` (0: a valid number for the rule) or ``ent_coef: auto_<x>``'s x; None if neither."""
    if value == "auto":
        return 0.0
    m = re.fullmatch(r"auto_(.+)", value) if key == "ent_coef" else None
    try:
        x = float(m.group(1)) if m else None
    except ValueError:
        return None
    return x if x is not None and x > 0 else None


def _check_train_freq(value: Any, where: str) -> None:
    """``train_freq``: an integer >= 1, or ``[n, step]``/``[n, episode]`` (SB3's tuple)."""
    n, unit = value if isinstance(value, list) and len(value) == 2 else [value, "step"]
    if not (Rule(lo=1, integer=True).ok(n) and unit in ("step", "episode")):
        rule = "an integer >= 1 or [n, step] / [n, episode]"
        raise ValueError(f"{where}: train_freq must be {rule}, got train_freq={value!r}")


def _check_noise(cfg: Mapping[str, Any], where: str) -> None:
    """rl-zoo3's ``noise_type`` and ``noise_std`` come together; the type is one SB3 has."""
    if ("noise_type" in cfg) != ("noise_std" in cfg):
        given = "noise_type" if "noise_type" in cfg else "noise_std"
        raise ValueError(f"{where}: noise_type and noise_std must be set together, got {given} alone")
    if "noise_type" in cfg and cfg["noise_type"] not in ("normal", "ornstein-uhlenbeck"):
        rule = "normal or ornstein-uhlenbeck"
        raise ValueError(f"{where}: noise_type must be {rule}, got noise_type={cfg['noise_type']!r}")


def check_section(cfg: Mapping[str, Any], where: str, algo: str = "ppo") -> None:
    """Raise ``ValueError`` for the first value of ``cfg`` outside its rule (``where``: file, section).

    ``cfg`` holds only the keys of ``algo`` and the run keys (:func:`agents.train.load_config`
    refuses the others); ``auto`` is SAC's only.
    """
    for key, rule in RULES.items():
        if key not in cfg:
            continue
        value = cfg[key]
        if algo == "sac" and key in _AUTO and isinstance(value, str):
            value = _auto(key, value)
            if value is None:
                text = "'auto', 'auto_<number > 0>' or " if key == "ent_coef" else "'auto' or "
                raise ValueError(f"{where}: {key} must be {text}{rule.text()}, got {key}={cfg[key]!r}")
        if key == "learning_rate" and isinstance(value, str):
            value = _lin_rate(value)
            if value is None:
                rule_text = "a number or 'lin_<number>'"
                raise ValueError(f"{where}: learning_rate must be {rule_text}, got {cfg[key]!r}")
        if not rule.ok(value):
            raise ValueError(f"{where}: {key} must be {rule.text()}, got {key}={cfg[key]!r}")
    for key in _BOOLS:
        if key in cfg and not isinstance(cfg[key], bool):
            raise ValueError(f"{where}: {key} must be true or false, got {key}={cfg[key]!r}")
    if "train_freq" in cfg:
        _check_train_freq(cfg["train_freq"], where)
    _check_noise(cfg, where)
    if "policy_kwargs" in cfg and not isinstance(cfg["policy_kwargs"], dict):
        raise ValueError(f"{where}: policy_kwargs must be a mapping, got {cfg['policy_kwargs']!r}")
