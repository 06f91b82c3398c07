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

Tasks are strategies: the env core never asks which task it holds. It asks the task for the
start of each car (:meth:`ReachSpeed.draw`), the options it takes, its extra observation and
``info`` entries, and the data the compiled step reads (:attr:`ReachSpeed.kind` selects the pedal
mapping and the target inside :mod:`cvpst_gym.envs.kernel`; :meth:`FollowCycle.tables` the traces).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, ClassVar, Protocol

import numpy as np
import numpy.typing as npt

from cvpst_gym.cycles import DriveCycle
from cvpst_gym.envs.kernel import TASK_CYCLE, TASK_REACH, speed_at_k
from cvpst_gym.envs.observation import CYCLE_INFO_KEYS, Entry, cycle_entries
from cvpst_gym.envs.options import (
    CYCLE_OPTION_KEYS,
    MAX_SPEED,
    OPTION_KEYS,
    OPTION_RANGES,
    ROAD_KEYS,
    check_option,
)  # fmt: skip
from cvpst_gym.units import KMH_PER_MS


class Task(Protocol):
    """What the env core asks of a task."""

    name: str
    time_limit: float
    budgeted: bool
    kind: ClassVar[int]
    option_keys: ClassVar[tuple[str, ...]]
    draws_randomly: bool

    def draw(
        self, rng: np.random.Generator, values: dict[str, Any], options: Mapping[str, Any]
    ) -> dict[str, Any]:
        """One car's start: speed, target, cycle, offset and horizon (SI), from ``values``/``options``."""
        ...

    def validate_options(self, options: Mapping[str, Any] | None) -> dict[str, Any]:
        """The checked ``reset`` options (``ValueError`` naming the key, the value and the rule)."""
        ...

    def check_randomize(self, ranges: dict[str, tuple[float, float]]) -> None:
        """``ValueError`` if the randomisation ranges do not suit the task."""
        ...

    def observation_entries(self) -> tuple[Entry, ...]:
        """Entries the task appends to the base observation."""
        ...

    def info_keys(self) -> tuple[str, ...]:
        """Keys the task adds to ``info``."""
        ...

    def tables(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
        """``(times, speeds, lengths, shift)`` of the stacked traces the kernel reads."""
        ...


_NO_TABLES = (np.zeros(2), np.zeros(2), np.zeros(1), 0.0)


def _validate(options: Mapping[str, Any] | None, keys: tuple[str, ...]) -> dict[str, Any]:
    if options is None:
        return {}
    if not isinstance(options, Mapping):
        raise ValueError(f"options must be a dict, got {type(options).__name__}")
    for key in options:
        if key not in keys:
            raise ValueError(f"reset option must be one of {keys}, got {key!r}")
    return {k: check_option(k, v) for k, v in options.items() if k in OPTION_RANGES}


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

    kind: ClassVar[int] = TASK_REACH
    option_keys: ClassVar[tuple[str, ...]] = OPTION_KEYS
    draws_randomly: ClassVar[bool] = False
    """The start of a car needs no random draw (only the env's ``randomize`` does)."""
    band: ClassVar[float] = math.inf
    max_brake_decel: ClassVar[float] = 0.0
    preview: ClassVar[tuple[float, ...]] = ()

    def draw(
        self, rng: np.random.Generator, values: dict[str, Any], options: Mapping[str, Any]
    ) -> dict[str, Any]:
        """Start at the initial speed with the target of ``values`` (option units: km/h)."""
        v0, vt = values["initial_speed_kmh"], values["target_speed_kmh"]
        if not v0 < vt:
            raise ValueError(
                f"initial_speed_kmh must be below target_speed_kmh, got initial_speed_kmh={v0}, "
                f"target_speed_kmh={vt}"
            )
        return {"speed": v0 / KMH_PER_MS, "target": vt / KMH_PER_MS, "cycle": 0, "offset": 0.0,
                "horizon": self.time_limit}  # fmt: skip

    def validate_options(self, options: Mapping[str, Any] | None) -> dict[str, Any]:
        """Check ``reset`` options: known keys, finite numbers in range."""
        return _validate(options, OPTION_KEYS)

    def check_randomize(self, ranges: dict[str, tuple[float, float]]) -> None:
        """Randomised initial speeds must stay below the randomised targets."""
        v0 = ranges.get("initial_speed_kmh", (self.initial_speed * KMH_PER_MS,) * 2)[1]
        vt = ranges.get("target_speed_kmh", (self.target_speed * KMH_PER_MS,) * 2)[0]
        if not v0 < vt:
            raise ValueError(
                "randomized initial speeds must stay below target speeds, got initial up to "
                f"{v0} km/h and target from {vt} km/h"
            )

    def observation_entries(self) -> tuple[Entry, ...]:
        """No extra entries."""
        return ()

    def info_keys(self) -> tuple[str, ...]:
        """No extra keys."""
        return ()

    def tables(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
        """No traces (placeholders of the right types)."""
        return _NO_TABLES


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
    kind: ClassVar[int] = TASK_CYCLE
    option_keys: ClassVar[tuple[str, ...]] = CYCLE_OPTION_KEYS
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
        # The pad's times rise by less than 0.5 s in all, so the flat array stays sorted (a pad of
        # 1e-3 s steps ran past the next row's start when a cycle was 1,000 samples shorter than
        # the longest: HWFET's row overlapped US06's first 35 ms). A lookup never interpolates
        # into a pad (its time is clamped to the cycle's length), so their values are immaterial.
        n = max(c.time.size for c in self.cycles) + 1
        horizon = max(c.duration for c in self.cycles) + max(self.preview, default=0.0) + 10.0
        shift = horizon + 1.0
        t = np.empty((len(self.cycles), n))
        v = np.empty((len(self.cycles), n))
        for k, c in enumerate(self.cycles):
            m = c.time.size
            t[k, :m] = c.time - c.time[0]
            v[k, :m] = c.speed
            t[k, m:] = horizon + np.arange(1, n - m + 1) * (0.5 / n)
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
    def draws_randomly(self) -> bool:
        """True if a car's start draws a cycle or an offset from its generator."""
        return len(self.choices) > 1 or self.random_offset

    @property
    def time_limit(self) -> float:
        """Longest episode, s: the window, or the longest chosen cycle."""
        if self.window is not None:
            return float(self.window)
        return float(max(self.cycles[i].duration for i in self.choices))

    def duration(self, index: int) -> float:
        """Duration of cycle ``index``, s."""
        return float(self._length[index])

    def tables(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
        """The stacked, row-shifted traces (see the class docstring) as the kernel reads them."""
        return self._time, self._speed, self._length, self._shift

    def speed_at(self, index: npt.ArrayLike, t: npt.ArrayLike) -> np.ndarray:
        """Trace speed (m/s) of cycle ``index[i]`` at cycle time ``t[i]`` (s), held beyond its ends."""
        k, tt = np.broadcast_arrays(np.asarray(index, dtype=np.int64), np.asarray(t, dtype=float))
        out = np.array(
            [speed_at_k(self._time, self._speed, self._length, self._shift, int(a), float(b))
             for a, b in zip(k.reshape(-1), tt.reshape(-1), strict=True)]
        )  # fmt: skip
        return out.reshape(k.shape)

    def validate_options(self, options: Mapping[str, Any] | None) -> dict[str, Any]:
        """Check ``reset`` options: road keys as for every task, ``cycle`` (a name) and ``offset_s``."""
        out = _validate(options, CYCLE_OPTION_KEYS)
        if "cycle" in (options or {}):
            value = options["cycle"]  # type: ignore[index]
            if value not in self.names:
                raise ValueError(f"cycle must be one of {self.names}, got cycle={value!r}")
            out["cycle"] = self.names.index(value)
        if "offset_s" in (options or {}):
            value = options["offset_s"]  # type: ignore[index]
            if isinstance(value, bool) or not isinstance(value, int | float | np.floating | np.integer):
                raise ValueError(f"offset_s must be a number, got offset_s={value!r}")
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"offset_s must be a finite number >= 0 s, got offset_s={value}")
            out["offset_s"] = float(value)
        return out

    def check_randomize(self, ranges: dict[str, tuple[float, float]]) -> None:
        """Only the road keys may be randomised on a drive cycle."""
        for key in ranges:
            if key not in ROAD_KEYS:
                raise ValueError(f"randomize key must be one of {ROAD_KEYS} for a drive cycle, got {key!r}")

    def draw(
        self, rng: np.random.Generator, values: dict[str, Any], options: Mapping[str, Any]
    ) -> dict[str, Any]:
        """The cycle (option, else drawn from the choices), its offset and the horizon; on the trace."""
        if "cycle" in options:
            k = int(options["cycle"])
        elif len(self.choices) > 1:
            k = self.choices[int(rng.integers(len(self.choices)))]
        else:
            k = self.choices[0]
        duration = self.duration(k)
        room = duration - (self.window or 0.0)
        if "offset_s" in options:
            offset = float(options["offset_s"])
            if not offset <= room:
                raise ValueError(
                    f"offset_s must leave room for the episode: at most {room:g} s on {self.names[k]!r}"
                    + (f" with window_s={self.window:g}" if self.window else "")
                    + f", got offset_s={offset}"
                )
        elif self.random_offset:
            offset = float(rng.uniform(0.0, room))
        else:
            offset = 0.0
        horizon = self.window if self.window is not None else duration - offset
        speed = float(speed_at_k(self._time, self._speed, self._length, self._shift, k, offset))
        return {"speed": speed, "target": speed, "cycle": k, "offset": offset, "horizon": horizon}

    def observation_entries(self) -> tuple[Entry, ...]:
        """The target preview, the tracking error and the brake pedal."""
        return cycle_entries(self.preview)

    def info_keys(self) -> tuple[str, ...]:
        """Tracking, pedal, brake, cycle and episode-metric keys (:data:`CYCLE_INFO_KEYS`)."""
        return CYCLE_INFO_KEYS
