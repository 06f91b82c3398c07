"""State of a batch of cars and the two things that happen to it: reset and step.

:class:`~cvpst_gym.envs.accel_env.CVPSTAccelEnv` (a batch of one) and
:class:`~cvpst_gym.envs.vector_env.CVPSTVectorEnv` (a batch of N) both call :func:`reset_batch`
and :func:`step_batch`. A step is one compiled call (:func:`cvpst_gym.envs.kernel.step_k`) that
advances, measures, checks the constraints, pays the reward and writes the observation and the
info of every car in place, into arrays allocated here; nothing here re-implements a force, a
ratio or an efficiency.

Actions ``a ∈ [-1, 1]²`` (clipped; non-finite → ``ValueError``) are held for one step of ``dt``:
``d rc/dt = a₀ · rc_rate_max``; the task maps ``a₁`` to the pedals: throttle ``(a₁ + 1)/2`` for the
Accel tasks, throttle ``max(a₁, 0)`` and brake ``max(−a₁, 0)`` for the drive cycle. A state,
observation or reward that stops being finite raises ``ValueError`` naming the quantity and the
car; nothing is masked.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from cvpst_gym import integrate as itg
from cvpst_gym.envs import kernel as kn
from cvpst_gym.envs.options import OPTION_RANGES
from cvpst_gym.envs.params import EnvParams
from cvpst_gym.powertrain import Powertrain
from cvpst_gym.units import KMH_PER_MS

PARALLEL_MIN_CARS = 64
"""Batches at least this large are stepped on Numba's thread pool (``NUMBA_NUM_THREADS`` or
``numba.set_num_threads`` set its size; results do not depend on it). Measured on 2 cores
(``docs/benchmarks.md``, "Threads"): at 64 cars the pool's two threads take 1.9–2.2 µs per car-step
against 2.5 in one loop; at 16 and 32 cars (one or two chunks of :data:`~cvpst_gym.envs.kernel.CHUNK`)
one loop is as fast or faster, and it does not depend on the other core being free."""


@dataclass(slots=True)
class EnvState:
    """State of a batch of ``n`` cars: ``S`` ``(N_S, n)`` float64 and ``G`` ``(N_G, n)`` int64.

    Rows are those of :mod:`cvpst_gym.envs.kernel` (``S_*``, ``G_*``); the properties below are
    views of them, so writing to one writes the state.
    """

    S: np.ndarray
    G: np.ndarray

    @classmethod
    def zeros(cls, n: int) -> EnvState:
        """A batch of ``n`` cars with every row zero."""
        return cls(np.zeros((kn.N_S, n)), np.zeros((kn.N_G, n), dtype=np.int64))

    @property
    def n(self) -> int:
        """Number of cars."""
        return int(self.G.shape[1])

    @property
    def drive(self) -> itg.DriveState:
        """The integrated state, gear, time, time since the last shift and clutch state (views)."""
        s, g = self.S, self.G
        return itg.DriveState(
            s[: itg.N_STATE], g[kn.G_GEAR], s[kn.S_TIME], s[kn.S_SINCE_SHIFT], g[kn.G_LOCKED]
        )

    target_speed = property(lambda self: self.S[kn.S_TARGET], doc="Target speed, m/s.")
    start_speed = property(lambda self: self.S[kn.S_START], doc="Speed at reset, m/s.")
    grade = property(lambda self: self.S[kn.S_GRADE], doc="Road grade, %.")
    wind = property(lambda self: self.S[kn.S_WIND], doc="Headwind, m/s.")
    mass = property(lambda self: self.S[kn.S_MASS], doc="Vehicle mass with payload, kg.")
    throttle = property(lambda self: self.S[kn.S_THROTTLE], doc="Throttle of the last step.")
    brake = property(lambda self: self.S[kn.S_BRAKE], doc="Friction brake force of the last step, N.")
    belt_over = property(lambda self: self.S[kn.S_BELT_OVER], doc="Time of belt slip without a break, s.")
    kinetic_energy0 = property(lambda self: self.S[kn.S_KE0], doc="Kinetic energy at reset, J.")
    horizon = property(lambda self: self.S[kn.S_HORIZON], doc="Episode length, s.")
    cycle = property(lambda self: self.G[kn.G_CYCLE], doc="Drive cycle index (0 for the other tasks).")
    cycle_offset = property(lambda self: self.S[kn.S_OFFSET], doc="Cycle time at reset, s.")
    sq_error = property(lambda self: self.S[kn.S_SQ_ERROR], doc="Σ (V − Vt)² Δt, m²/s.")
    outside_band = property(lambda self: self.S[kn.S_OUTSIDE], doc="Time beyond the tracking band, s.")
    shifts = property(lambda self: self.S[kn.S_SHIFTS], doc="Step-up shifts in the episode.")
    engine_work_pos = property(lambda self: self.S[kn.S_ENGINE_WORK_POS], doc="Positive engine work, J.")

    def copy(self) -> EnvState:
        """A deep copy."""
        return EnvState(self.S.copy(), self.G.copy())

    def put(self, idx: np.ndarray, sub: EnvState) -> None:
        """Replace the cars at indices ``idx`` by the cars of ``sub`` (in order), in place."""
        self.S[:, idx] = sub.S
        self.G[:, idx] = sub.G


def initial_ratio(pt: Powertrain, speed: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Variator ratio and step-up gear at reset, per car (:func:`cvpst_gym.envs.kernel.initial_ratio_k`).

    From standstill: rc_max in first gear. When rolling: the ratio that puts the engine midway
    between idle and redline (first gear if it can).
    """
    p = pt.packed
    pairs = [kn.initial_ratio_k(p, float(v)) for v in np.asarray(speed, dtype=float).reshape(-1)]
    rc = np.array([r for r, _ in pairs]).reshape(np.shape(speed))
    gear = np.array([g for _, g in pairs], dtype=np.int64).reshape(np.shape(speed))
    return rc, gear


def _values(params: EnvParams, rng: np.random.Generator, options: Mapping[str, float]) -> dict[str, Any]:
    """One car's start conditions (option units): defaults, then randomisation, then options."""
    task = params.task
    values = {
        "initial_speed_kmh": task.initial_speed * KMH_PER_MS,
        "target_speed_kmh": task.target_speed * KMH_PER_MS,
        "grade_percent": params.grade_percent,
        "payload_kg": params.payload,
        "wind_kmh": params.wind * KMH_PER_MS,
    }
    for key, lo, hi in params.randomize:
        values[key] = float(rng.uniform(lo, hi))
    values.update(options)
    return values


def raise_non_finite(bad: np.ndarray) -> None:
    """Raise the ``ValueError`` that names the first car of ``bad`` (≥ 0) and its non-finite quantity."""
    cars = np.flatnonzero(bad >= 0)
    if cars.size:
        i = int(cars[0])
        code = int(bad[i])
        names = (*itg.STATE_NAMES, "observation", "reward")
        raise ValueError(
            f"every quantity must stay finite, got a non-finite {names[code]} for car {i} "
            f"({cars.size} car(s) affected)"
        )


def reset_batch(
    params: EnvParams, rngs: Sequence[np.random.Generator], options: Mapping[str, Any] | None = None
) -> tuple[EnvState, np.ndarray, np.ndarray]:
    """Start one car per generator in ``rngs`` (each car draws only from its own generator).

    Returns:
        The state, the observations ``(n, n_obs)`` float32 and the info rows ``(n_info, n)``.
    """
    task = params.task
    opts = task.validate_options(options)
    pt = params.powertrain
    road_opts = {k: v for k, v in opts.items() if k in OPTION_RANGES}
    n = len(rngs)
    state = EnvState.zeros(n)
    S, G = state.S, state.G
    total_mass = pt.vehicle.total_mass
    # Without randomisation every car starts alike and no generator is drawn from: one start for all.
    same = not params.randomize and not task.draws_randomly
    for car, rng in enumerate(rngs[:1] if same else rngs):
        i: int | slice = slice(None) if same else car
        values = _values(params, rng, road_opts)
        start = task.draw(rng, values, opts)  # the task draws after the road, from the same generator
        S[itg.SPEED, i] = start["speed"]
        S[kn.S_TARGET, i] = start["target"]
        S[kn.S_HORIZON, i] = start["horizon"]
        S[kn.S_OFFSET, i] = start["offset"]
        G[kn.G_CYCLE, i] = start["cycle"]
        S[kn.S_GRADE, i] = values["grade_percent"]
        S[kn.S_WIND, i] = values["wind_kmh"] / KMH_PER_MS
        S[kn.S_MASS, i] = total_mass + values["payload_kg"]
    S[kn.S_START] = S[itg.SPEED]
    k = params.kernel
    kn.place_k(k.powertrain, S, G, np.arange(n))
    obs = np.empty((n, k.n_obs), dtype=np.float32)
    info = np.empty((len(k.info_keys), n))
    bad = np.empty(n, dtype=np.int64)
    kn.start_k(k.powertrain, k.env, S, G, np.arange(n), k.times, k.speeds, k.lengths, obs, info, bad)
    raise_non_finite(bad)
    return state, obs, info


def check_actions(actions: Any, n: int) -> np.ndarray:
    """Actions as a float64 ``(n, 2)`` array (the step clips them, and refuses non-finite ones)."""
    a = np.asarray(actions, dtype=np.float64)
    if a.size != 2 * n:
        raise ValueError(f"actions must have shape ({n}, 2), got shape {a.shape}")
    return a.reshape(n, 2)


def _raise_non_finite_actions(a: np.ndarray) -> None:
    raise ValueError(f"actions must be finite, got {a[~np.isfinite(a).all(axis=1)][:3].tolist()}")


@dataclass(slots=True)
class StepBuffers:
    """Arrays a step writes besides the observation, kept by a caller that reads them at once.

    The scalar env converts the reward, the end flags and the info rows to Python values right
    after each step, so it passes the same buffers every time (:func:`step_buffers`); callers that
    hand the arrays on (the vector env) let :func:`step_batch` allocate new ones.
    """

    reward: np.ndarray
    ends: np.ndarray
    info: np.ndarray
    bad: np.ndarray


def step_buffers(params: EnvParams, n: int) -> StepBuffers:
    """Buffers for steps of ``n`` cars of ``params`` (contents undefined until a step)."""
    k = params.kernel
    info = np.empty((len(k.info_keys), n))
    return StepBuffers(np.empty(n), np.empty((2, n), dtype=bool), info, np.empty(n, dtype=np.int64))


def step_batch(
    params: EnvParams, state: EnvState, actions: Any, out: StepBuffers | None = None
) -> tuple[EnvState, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Advance every car by one step under its action (held for ``dt``), in place.

    Returns:
        ``(state, observation, reward, terminated, truncated, info)``: the same state object, then
        observations ``(n, n_obs)`` float32 (always a new array), rewards, end flags, and the info
        rows ``(n_info, n)`` (physical quantities in the units their keys say, reward terms,
        constraint degrees; :func:`cvpst_gym.envs.observation.info_views` names them). These last
        are new arrays, or views of ``out``'s buffers when it is given (overwritten by the next
        step that uses them).
    """
    n = state.n
    a = check_actions(actions, n)
    k = params.kernel
    obs = np.empty((n, k.n_obs), dtype=np.float32)
    if out is None:
        out = step_buffers(params, n)
    reward, ends, info, bad = out.reward, out.ends, out.info, out.bad
    step = kn.step_parallel_k if n >= PARALLEL_MIN_CARS else kn.step_k
    n_bad = step(
        k.powertrain, k.env, state.S, state.G, a, k.times, k.speeds, k.lengths, obs, reward, ends, info, bad
    )
    if n_bad < 0:
        _raise_non_finite_actions(a)  # nothing was stepped
    if n_bad > 0:
        raise_non_finite(bad)
    return state, obs, reward, ends[0], ends[1], info
