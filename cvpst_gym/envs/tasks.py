"""Tasks: the start state, the target and the end of an episode, separate from the dynamics.

A task is a small frozen dataclass; :data:`TASKS` maps the ``task=`` keyword of the environments
to the task's defaults. Both tasks of this module are "reach a target speed" (:class:`ReachSpeed`):

* ``"accel"`` — as fast as possible; the episode ends when the car reaches the target
  (terminated) or at ``time_limit`` (truncated);
* ``"eco_accel"`` — with as little fuel as possible within a time budget: ``time_limit`` is the
  budget, and running out of it without reaching the target costs the miss penalty of
  :mod:`cvpst_gym.envs.reward`.

A task follows :class:`Task`; a drive-cycle task (a target that moves with time) only has to
supply its own :meth:`Task.target_speed` and termination.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np


class Task(Protocol):
    """What the core asks of a task."""

    name: str
    time_limit: float
    budgeted: bool
    initial_speed: float
    target_speed: float

    def target(self, time: np.ndarray, target_speed: np.ndarray) -> np.ndarray:
        """Target speed (m/s) of each car at ``time`` (s)."""
        ...

    def reached(self, speed: np.ndarray, target_speed: np.ndarray) -> np.ndarray:
        """Which cars have completed the task."""
        ...


@dataclass(frozen=True, slots=True)
class ReachSpeed:
    """Accelerate from ``initial_speed`` to ``target_speed`` within ``time_limit``."""

    name: str = "accel"
    """Task name (``"accel"`` or ``"eco_accel"``)."""
    initial_speed: float = 0.0
    """Speed at reset, m/s (thesis 6.2: standing start)."""
    target_speed: float = 100.0 / 3.6
    """Target speed, m/s (thesis table 6-4: 0–100 km/h is the headline figure)."""
    time_limit: float = 30.0
    """Episode length limit, s (Accel: a generous cap; EcoAccel: the time budget)."""
    budgeted: bool = False
    """True if missing the target by ``time_limit`` is penalised (EcoAccel)."""

    def __post_init__(self) -> None:
        """Check the ranges."""
        if not (0.0 <= self.initial_speed < self.target_speed):
            raise ValueError(
                "target_speed must exceed initial_speed >= 0, got "
                f"initial_speed={self.initial_speed}, target_speed={self.target_speed}"
            )
        if not (np.isfinite(self.target_speed) and self.target_speed <= MAX_SPEED):
            raise ValueError(f"target_speed must be <= {MAX_SPEED:.4g} m/s, got {self.target_speed}")
        if not (self.time_limit > 0.0 and np.isfinite(self.time_limit)):
            raise ValueError(f"time_limit must be a positive finite number of s, got {self.time_limit}")

    def target(self, time: np.ndarray, target_speed: np.ndarray) -> np.ndarray:
        """The target does not move."""
        return target_speed

    def reached(self, speed: np.ndarray, target_speed: np.ndarray) -> np.ndarray:
        """Cars at or above their target speed."""
        return speed >= target_speed


MAX_SPEED = 200.0 / 3.6
"""Largest target or initial speed the environments accept, m/s (200 km/h; the car tops out
near 170 km/h)."""

TASKS: dict[str, ReachSpeed] = {
    "accel": ReachSpeed(name="accel", time_limit=30.0, budgeted=False),
    "eco_accel": ReachSpeed(name="eco_accel", time_limit=15.0, budgeted=True),
}
"""Default task per ``task=`` keyword. EcoAccel's 15 s budget is about 1.5 × the best 0–100 km/h
time of the default car (≈ 10 s at full throttle), so fuel can be traded for time."""
