"""Rules for the values of a training config section, checked before a run directory exists.

One rule per key of :data:`agents.train.PPO_KEYS` and the run keys: its type and its range.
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
}
"""Numeric keys and their rules (SB3's PPO documents the same ranges)."""
_BOOLS = ("normalize_advantage", "use_sde")


def _lin_rate(value: str) -> Any:
    """The start value of rl-zoo3's ``lin_<x>`` learning rate (None if not of that form)."""
    m = re.fullmatch(r"lin_(.+)", value)
    try:
        return float(m.group(1)) if m else None
    except ValueError:
        return None


def check_section(cfg: Mapping[str, Any], where: str) -> None:
    """Raise ``ValueError`` for the first value of ``cfg`` outside its rule (``where``: file, section)."""
    for key, rule in RULES.items():
        if key not in cfg:
            continue
        value = cfg[key]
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
    if "policy_kwargs" in cfg and not isinstance(cfg["policy_kwargs"], dict):
        raise ValueError(f"{where}: policy_kwargs must be a mapping, got {cfg['policy_kwargs']!r}")
