"""Tasks: the start state, the target and the end of an episode, separate from the dynamics.

A task is a small frozen dataclass; :data:`TASKS` maps the ``task=`` keyword of the environments
to the task's defaults. Both tasks of this module are "reach a target speed" (:class:`ReachSpeed`):

* ``"accel"`` — as fast as possible; the episode ends when the car reaches the target
  (terminated) or at ``time_limit`` (truncated);
* ``"eco_accel"`` — with as little fuel as possible within a time budget: ``time_limit`` is the
  budget, and running out of it without reaching the target costs the miss penalty of
  :mod:`cvpst_gym.envs.reward`.

A third task, ``"cycle"`` (:class:`FollowCycle`), follows a drive cycle's speed trace with throttle
and friction brake; the core asks it for the target (now and previewed), the pedal mapping and the
extra observation entries.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from cvpst_gym.cycles import DriveCycle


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

    def target_at(self, state: Any, ahead: float = 0.0) -> np.ndarray:
        """Target speed (m/s) of each car of an env state (:class:`~cvpst_gym.envs.core.EnvState`)."""
        return self.target(state.drive.time + ahead, state.target_speed)

    def pedal(self, a: np.ndarray, mass: np.ndarray) -> tuple[np.ndarray, None]:
        """Throttle ``(a + 1)/2`` from the pedal action ``a`` ∈ [-1, 1]; no brake."""
        return 0.5 * (a + 1.0), None


MAX_SPEED = 200.0 / 3.6
"""Largest target or initial speed the environments accept, m/s (200 km/h; the car tops out
near 170 km/h)."""

TASKS: dict[str, ReachSpeed] = {
    "accel": ReachSpeed(name="accel", time_limit=30.0, budgeted=False),
    "eco_accel": ReachSpeed(name="eco_accel", time_limit=15.0, budgeted=True),
}
"""Default task per ``task=`` keyword. EcoAccel's 15 s budget is about 1.5 × the best 0–100 km/h
time of the default car (≈ 10 s at full throttle), so fuel can be traded for time."""


@dataclass(frozen=True, slots=True, eq=False)
class FollowCycle:
    """Follow a drive cycle's speed trace with throttle and friction brake (``task="cycle"``).

    The target of each car is its cycle's trace at ``offset + t`` (linear interpolation), where the
    cycle and the offset are drawn at reset. An episode is the whole cycle from the offset, or a
    ``window`` of it; it is truncated at its end (there is nothing to reach). All cycles the env
    knows are stacked into padded arrays (:meth:`speed_at`) so that each car of a batch can follow
    its own cycle from its own offset and the preview stays one vectorised lookup.
    """

    cycles: tuple[DriveCycle, ...]
    """Every cycle the env knows (the configured ones first, then the other shipped ones, so
    ``reset(options={"cycle": name})`` can pick any of them)."""
    choices: tuple[int, ...] = (0,)
    """Indices into ``cycles`` drawn uniformly at reset when no ``cycle`` option is given."""
    window: float | None = None
    """Episode length, s, when training on sub-cycle windows; None = to the end of the cycle."""
    random_offset: bool = False
    """Start each episode at a uniformly drawn time of the cycle (leaving room for the window)."""
    band: float = 2.0 / 3.6
    """Tracking tolerance band ±, m/s (±2 km/h, the speed tolerance of GTR No. 15 and the EPA's
    ±2 mph is wider); feeds the metrics and the normalisation of the tracking penalty."""
    max_brake_decel: float = 0.8 * 9.80665
    """Friction-brake force at full pedal over the car's mass, m/s² (0.8 g: see the env docstring)."""
    preview: tuple[float, ...] = (1.0, 2.0, 5.0, 10.0)
    """Look-ahead times of the target preview in the observation, s."""
    name: str = "cycle"
    budgeted: bool = False
    initial_speed: float = 0.0
    target_speed: float = 0.0
    _time: np.ndarray = field(init=False, repr=False)
    _speed: np.ndarray = field(init=False, repr=False)
    _shift: float = field(init=False, repr=False)
    _length: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        """Check the settings and stack the cycles into one padded, row-shifted lookup table."""
        if not self.cycles:
            raise ValueError("cycles must hold at least one DriveCycle")
        if not self.choices or any(not 0 <= i < len(self.cycles) for i in self.choices):
            raise ValueError(f"choices must index cycles (0..{len(self.cycles) - 1}), got {self.choices}")
        chosen = [self.cycles[i] for i in self.choices]
        if self.window is not None:
            shortest = min(c.duration for c in chosen)
            if not (np.isfinite(self.window) and 0.0 < self.window <= shortest):
                raise ValueError(
                    f"window_s must be in (0, {shortest:g}] s (the shortest chosen cycle), got {self.window}"
                )
        if not (np.isfinite(self.band) and self.band > 0):
            raise ValueError(f"tracking band must be a positive speed, got {self.band} m/s")
        if not (np.isfinite(self.max_brake_decel) and 0.0 <= self.max_brake_decel <= 2.0 * 9.80665):
            raise ValueError(f"max_brake_decel must be in [0, 2 g], got {self.max_brake_decel} m/s2")
        # Row k holds cycle k re-timed to start at 0, padded by holding its last sample; row k's
        # times are shifted by k·shift so that one searchsorted over the flat array serves all rows.
        n = max(c.time.size for c in self.cycles) + 1
        horizon = max(c.duration for c in self.cycles) + max(self.preview, default=0.0) + 10.0
        shift = horizon + 1.0
        t = np.empty((len(self.cycles), n))
        v = np.empty((len(self.cycles), n))
        for k, c in enumerate(self.cycles):
            m = c.time.size
            t[k, :m] = c.time - c.time[0]
            v[k, :m] = c.speed
            t[k, m:] = horizon + np.arange(1, n - m + 1) * 1e-3
            v[k, m:] = c.speed[-1]
            t[k] += k * shift
        object.__setattr__(self, "_time", t.reshape(-1))
        object.__setattr__(self, "_speed", v.reshape(-1))
        object.__setattr__(self, "_shift", shift)
        object.__setattr__(self, "_length", np.array([c.duration for c in self.cycles]))

    @property
    def names(self) -> tuple[str, ...]:
        """Names of the known cycles, in index order."""
        return tuple(c.name for c in self.cycles)

    @property
    def time_limit(self) -> float:
        """Longest episode, s: the window, or the longest chosen cycle."""
        if self.window is not None:
            return float(self.window)
        return float(max(self.cycles[i].duration for i in self.choices))

    def duration(self, index: np.ndarray) -> np.ndarray:
        """Duration of cycles ``index``, s."""
        return self._length[index]

    def target_at(self, state: Any, ahead: float = 0.0) -> np.ndarray:
        """Trace speed (m/s) of each car of an env state, ``ahead`` seconds after its current time."""
        return self.speed_at(state.cycle, state.cycle_offset + state.drive.time + ahead)

    def reached(self, speed: np.ndarray, target_speed: np.ndarray) -> np.ndarray:
        """Nothing to reach: a cycle ends at the end of its trace (truncation)."""
        return np.zeros(np.shape(speed), dtype=bool)

    def pedal(self, a: np.ndarray, mass: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Throttle ``max(a, 0)`` and brake force ``max(−a, 0) · max_brake_decel · mass`` (N)."""
        return np.maximum(a, 0.0), np.maximum(-a, 0.0) * (self.max_brake_decel * mass)

    def brake_fraction(self, brake: np.ndarray, mass: np.ndarray) -> np.ndarray:
        """Brake force as a fraction of the full-pedal force (0 when the brake is disabled)."""
        full = self.max_brake_decel * mass
        return np.where(full > 0, brake / np.where(full > 0, full, 1.0), 0.0)

    def speed_at(self, index: np.ndarray, t: np.ndarray) -> np.ndarray:
        """Trace speed (m/s) of cycle ``index[i]`` at cycle time ``t[i]`` (s), held beyond its ends."""
        index = np.asarray(index)
        tt = np.clip(np.asarray(t, dtype=float), 0.0, self._length[index]) + index * self._shift
        j = np.clip(np.searchsorted(self._time, tt, side="right"), 1, self._time.size - 1)
        t0, t1 = self._time[j - 1], self._time[j]
        w = np.clip((tt - t0) / (t1 - t0), 0.0, 1.0)
        return self._speed[j - 1] + w * (self._speed[j] - self._speed[j - 1])
