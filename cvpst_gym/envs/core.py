"""Functional, batch-first core of the environments: one implementation of the env dynamics.

:class:`~cvpst_gym.envs.accel_env.CVPSTAccelEnv` (a batch of one) and
:class:`~cvpst_gym.envs.vector_env.CVPSTVectorEnv` (a batch of N) both call
:func:`reset_batch` and :func:`step_batch`, which call the physics only through
:func:`cvpst_gym.integrate.advance` (RK4 with exact ratio-stop and step-up-shift events) and
:func:`cvpst_gym.integrate.derivatives` (→ :func:`cvpst_gym.powertrain.evaluate`). Nothing here
re-implements a force, a ratio or an efficiency.

The pieces are composed, not inherited: :class:`EnvParams` holds the powertrain, a task
(:mod:`~cvpst_gym.envs.tasks`), reward weights (:mod:`~cvpst_gym.envs.reward`) and constraint
settings (:mod:`~cvpst_gym.envs.constraints`), all frozen dataclasses; :func:`make_params` builds
it from the JSON-able keyword arguments of the registered ids (units at this edge: km/h, %, kg).

Actions ``a ∈ [-1, 1]²`` (clipped; non-finite → ``ValueError``) are held for one step of ``dt``:
``d rc/dt = a₀ · rc_rate_max``; the task maps ``a₁`` to the pedals: throttle ``(a₁ + 1)/2`` for the
Accel tasks, throttle ``max(a₁, 0)`` and brake ``max(−a₁, 0)`` for the drive cycle
(:class:`~cvpst_gym.envs.tasks.FollowCycle`), which also sets the target trace, the episode's end
and the extra observation and ``info`` entries.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from cvpst_gym import integrate as itg
from cvpst_gym.envs import metrics as metrics_mod
from cvpst_gym.envs import observation as obs_mod
from cvpst_gym.envs.constraints import ConstraintParams, Degrees, degrees
from cvpst_gym.envs.reward import PRESETS, TERMS, RewardWeights, reward_terms
from cvpst_gym.envs.tasks import MAX_SPEED, TASKS, FollowCycle, ReachSpeed
from cvpst_gym.powertrain import Outputs, Powertrain, Road
from cvpst_gym.units import KMH_PER_MS, RAD_S_PER_RPM

DEFAULT_DT = 0.1
"""Environment step, s (issue 4)."""
DEFAULT_SUBSTEPS = 1
"""RK4 sub-steps per 0.1 s step, chosen by measurement (``tests/test_env_physics.py``): for the same
action sequence (:class:`~cvpst_gym.envs.baselines.EngineSpeedTracker`), the 0–100 km/h time with
one sub-step differs from a 400-sub-step run by 1e-7 (3450 rpm, full throttle: 8.231460 vs
8.231459 s; 2600 rpm, 80 % throttle: 15.763953 vs 15.763954 s). One is enough because
:func:`cvpst_gym.integrate.advance` locates the events inside a step (ratio stops in closed form,
clutch lock-up by iteration); before it located the lock-up, 4 sub-steps were needed for 0.09 %."""

OPTION_KEYS = ("initial_speed_kmh", "target_speed_kmh", "grade_percent", "payload_kg", "wind_kmh")
"""Keys accepted in ``reset(options=...)`` and in ``randomize=`` (in this order of drawing)."""
_OPTION_SI = {  # option key → (state field, factor to SI, low, high) in the option's units
    "initial_speed_kmh": ("start_speed", 1.0 / KMH_PER_MS, 0.0, MAX_SPEED * KMH_PER_MS),
    "target_speed_kmh": ("target_speed", 1.0 / KMH_PER_MS, 0.0, MAX_SPEED * KMH_PER_MS),
    "grade_percent": ("grade", 1.0, -obs_mod.MAX_GRADE, obs_mod.MAX_GRADE),
    "payload_kg": ("payload", 1.0, 0.0, 2000.0),
    "wind_kmh": ("wind", 1.0 / KMH_PER_MS, -150.0, 150.0),
}
CYCLE_OPTION_KEYS = ("cycle", "offset_s", "grade_percent", "payload_kg", "wind_kmh")
"""Keys accepted in ``reset(options=...)`` by the drive-cycle task (``randomize=`` takes the last three)."""
_ROAD_KEYS = ("grade_percent", "payload_kg", "wind_kmh")


def default_powertrain() -> Powertrain:
    """The environments' car: CVPST, slipping launch clutch, consistent inertia model (defaults)."""
    return Powertrain(transmission="cvpst", launch="clutch")


@dataclass(frozen=True, slots=True)
class EnvParams:
    """Everything that defines an environment; frozen, shared by the scalar and vector envs."""

    powertrain: Powertrain = field(default_factory=default_powertrain)
    """The car (:class:`~cvpst_gym.powertrain.Powertrain`); must be a CVPST."""
    task: ReachSpeed | FollowCycle = field(default_factory=lambda: TASKS["accel"])
    """Start state, target and termination (:mod:`cvpst_gym.envs.tasks`)."""
    reward: RewardWeights = field(default_factory=RewardWeights)
    """Reward weights (:mod:`cvpst_gym.envs.reward`)."""
    constraints: ConstraintParams = field(default_factory=ConstraintParams)
    """Constraint monitor settings (:mod:`cvpst_gym.envs.constraints`)."""
    grade_percent: float = 0.0
    """Default road grade, % (thesis 6.1: level road)."""
    payload: float = 0.0
    """Default payload on top of the vehicle's mass, kg."""
    wind: float = 10.0 / KMH_PER_MS
    """Default headwind, m/s (thesis 6.1: 10 km/h)."""
    randomize: tuple[tuple[str, float, float], ...] = ()
    """Domain randomisation: (option key, low, high) drawn uniformly at each reset, option units."""
    dt: float = DEFAULT_DT
    """Step length, s."""
    n_substeps: int = DEFAULT_SUBSTEPS
    """RK4 sub-steps per step."""
    rc_rate_max: float = 4.0
    """|d rc/dt| at |a₀| = 1, 1/s. Default: the powertrain's ``cvpst.rc_rate_max`` (4 /s, the 2.5 → 0.5
    span in 0.5 s, fast hydraulic pulley actuation of production metal-belt CVTs)."""
    min_dwell: float = 0.5
    """Least time between two step-up shifts, s (hysteresis against hunting)."""

    def __post_init__(self) -> None:
        """Check the choices and ranges."""
        if self.powertrain.transmission != "cvpst":
            raise ValueError(
                "powertrain.transmission must be 'cvpst' for the CVPST envs, "
                f"got {self.powertrain.transmission!r}"
            )
        if not (self.dt > 0 and math.isfinite(self.dt)):
            raise ValueError(f"dt must be a positive finite number of seconds, got dt={self.dt}")
        if not (isinstance(self.n_substeps, int) and self.n_substeps >= 1):
            raise ValueError(f"n_substeps must be an integer >= 1, got n_substeps={self.n_substeps!r}")
        if not (self.rc_rate_max > 0 and math.isfinite(self.rc_rate_max)):
            raise ValueError(f"rc_rate_max must be a positive finite number (1/s), got {self.rc_rate_max}")
        if not (self.min_dwell >= 0 and math.isfinite(self.min_dwell)):
            raise ValueError(f"min_dwell must be a finite number >= 0 s, got {self.min_dwell}")
        base = {"grade_percent": self.grade_percent, "payload_kg": self.payload, "wind_kmh": self.wind * 3.6}
        for key, value in base.items():
            _check_option(key, value)
        for key, lo, hi in self.randomize:
            if key not in _OPTION_SI:
                raise ValueError(f"randomize key must be one of {OPTION_KEYS}, got {key!r}")
            _check_option(key, lo)
            _check_option(key, hi)
            if not lo <= hi:
                raise ValueError(f"randomize[{key!r}] must be [low, high] with low <= high, got [{lo}, {hi}]")
            if isinstance(self.task, FollowCycle) and key not in _ROAD_KEYS:
                raise ValueError(f"randomize key must be one of {_ROAD_KEYS} for a drive cycle, got {key!r}")
        if isinstance(self.task, FollowCycle):
            return
        rng = dict((k, (lo, hi)) for k, lo, hi in self.randomize)
        v0 = rng.get("initial_speed_kmh", (self.task.initial_speed * KMH_PER_MS,) * 2)[1]
        vt = rng.get("target_speed_kmh", (self.task.target_speed * KMH_PER_MS,) * 2)[0]
        if not v0 < vt:
            raise ValueError(
                "randomized initial speeds must stay below target speeds, got initial up to "
                f"{v0} km/h and target from {vt} km/h"
            )

    @property
    def max_episode_steps(self) -> int:
        """Steps in the task's time limit."""
        return int(math.ceil(self.task.time_limit / self.dt - 1e-9))


def _check_option(key: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float | np.floating | np.integer):
        raise ValueError(f"{key} must be a number, got {key}={value!r}")
    value = float(value)
    _, _, lo, hi = _OPTION_SI[key]
    if not (math.isfinite(value) and lo <= value <= hi):
        raise ValueError(f"{key} must be a finite number in [{lo:g}, {hi:g}], got {key}={value}")
    return value


def make_params(
    task: str = "accel",
    powertrain: str | Mapping[str, Any] | None = None,
    target_speed_kmh: float | None = None,
    initial_speed_kmh: float | None = None,
    time_limit_s: float | None = None,
    grade_percent: float = 0.0,
    payload_kg: float = 0.0,
    wind_kmh: float = 10.0,
    reward: Mapping[str, float] | None = None,
    constraints: Mapping[str, float] | None = None,
    randomize: Mapping[str, Sequence[float]] | None = None,
    dt: float = DEFAULT_DT,
    n_substeps: int = DEFAULT_SUBSTEPS,
    rc_rate_max: float | None = None,
    min_dwell: float = 0.5,
    cycle: str | Sequence[str] | None = None,
    window_s: float | None = None,
    random_offset: bool = False,
    max_brake_decel_g: float = 0.8,
    tracking_band_kmh: float = 2.0,
) -> EnvParams:
    """Build :class:`EnvParams` from the environments' JSON-able keyword arguments.

    Args:
        task: ``"accel"`` or ``"eco_accel"`` (:data:`~cvpst_gym.envs.tasks.TASKS`).
        powertrain: None (the default car), a composed YAML file or a mapping with sections
            ``vehicle``/``engine``/``cvpst`` overriding the defaults, read by
            :func:`cvpst_gym.config.load_powertrain` (validated there).
        target_speed_kmh: Target speed, km/h (task default 100).
        initial_speed_kmh: Speed at reset, km/h (task default 0).
        time_limit_s: Time limit (Accel) or budget (EcoAccel), s (30 and 15).
        grade_percent: Road grade, %.
        payload_kg: Payload added to the vehicle mass, kg.
        wind_kmh: Headwind, km/h (negative: tailwind).
        reward: Overrides of the task's reward weights (:class:`RewardWeights` fields).
        constraints: Overrides of :class:`ConstraintParams` fields.
        randomize: Option key → ``[low, high]`` drawn at every reset (keys of :data:`OPTION_KEYS`).
        dt: Step, s.
        n_substeps: RK4 sub-steps per step.
        rc_rate_max: Ratio rate at full action, 1/s (default: the powertrain's ``cvpst.rc_rate_max``).
        min_dwell: Least time between step-up shifts, s.
        cycle: Drive cycle(s) for ``task="cycle"``: a shipped name (``"udds"``, ``"hwfet"``, ``"us06"``,
            ``"wltc_3b"``), a CSV path (time s, speed m/s), or a list of them drawn from at each
            reset; None = all four shipped cycles.
        window_s: Episode length for sub-cycle windows, s (None: to the end of the cycle).
        random_offset: Start each episode at a random time of the cycle.
        max_brake_decel_g: Friction-brake force at full pedal, in g times the car's mass.
        tracking_band_kmh: Tracking tolerance band ±, km/h (metrics and penalty scale).
    """
    if task not in (*TASKS, "cycle"):
        raise ValueError(f"task must be one of {sorted((*TASKS, 'cycle'))}, got task={task!r}")
    cycle_kw = {"cycle": cycle, "window_s": window_s, "random_offset": random_offset}
    if task != "cycle":
        given = [k for k, v in cycle_kw.items() if v not in (None, False)]
        if given:
            raise ValueError(f"{given[0]} is a drive-cycle keyword: it needs task='cycle', got task={task!r}")
    else:
        for key, value in (
            ("target_speed_kmh", target_speed_kmh),
            ("initial_speed_kmh", initial_speed_kmh),
            ("time_limit_s", time_limit_s),
        ):
            if value is not None:
                raise ValueError(
                    f"{key} does not apply to task='cycle' (the trace sets the speeds and the episode "
                    f"length; use window_s), got {key}={value!r}"
                )
    if powertrain is None:
        pt = default_powertrain()
    else:
        from cvpst_gym.config import load_powertrain

        pt = load_powertrain(powertrain if isinstance(powertrain, str) else dict(powertrain))
    task_params: ReachSpeed | FollowCycle
    if task == "cycle":
        task_params = make_cycle_task(cycle, window_s, random_offset, max_brake_decel_g, tracking_band_kmh)
    else:
        task_params = _reach_task(task, target_speed_kmh, initial_speed_kmh, time_limit_s)
    weights = _replace(PRESETS[task], reward, "reward")
    cons = _replace(ConstraintParams(), constraints, "constraints")
    ranges = []
    for key, bounds in (randomize or {}).items():
        if not (isinstance(bounds, Sequence) and len(bounds) == 2):
            raise ValueError(f"randomize[{key!r}] must be [low, high], got {bounds!r}")
        ranges.append((key, float(bounds[0]), float(bounds[1])))
    ranges.sort(key=lambda r: OPTION_KEYS.index(r[0]) if r[0] in OPTION_KEYS else -1)
    return EnvParams(
        powertrain=pt,
        task=task_params,
        reward=weights,
        constraints=cons,
        grade_percent=_check_option("grade_percent", grade_percent),
        payload=_check_option("payload_kg", payload_kg),
        wind=_check_option("wind_kmh", wind_kmh) / KMH_PER_MS,
        randomize=tuple(ranges),
        dt=dt,
        n_substeps=n_substeps,
        rc_rate_max=pt.cvpst.rc_rate_max if rc_rate_max is None else rc_rate_max,
        min_dwell=min_dwell,
    )


def make_cycle_task(
    cycle: str | Sequence[str] | None = None,
    window_s: float | None = None,
    random_offset: bool = False,
    max_brake_decel_g: float = 0.8,
    tracking_band_kmh: float = 2.0,
) -> FollowCycle:
    """The drive-cycle task from :func:`make_params`' keywords (cycles loaded and validated here)."""
    from cvpst_gym.cycles import CYCLES, load_cycle

    if cycle is None:
        names: list[str] = list(CYCLES)
    elif isinstance(cycle, str):
        names = [cycle]
    elif isinstance(cycle, Sequence) and cycle and all(isinstance(c, str) for c in cycle):
        names = list(dict.fromkeys(cycle))
    else:
        raise ValueError(f"cycle must be a cycle name, a CSV path or a non-empty list of them, got {cycle!r}")
    loaded = [load_cycle(c) for c in names]
    extra = [load_cycle(c) for c in CYCLES if c not in names]
    for key, value in (("max_brake_decel_g", max_brake_decel_g), ("tracking_band_kmh", tracking_band_kmh)):
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ValueError(f"{key} must be a number, got {key}={value!r}")
    if window_s is not None and (isinstance(window_s, bool) or not isinstance(window_s, int | float)):
        raise ValueError(f"window_s must be a number of seconds or None, got window_s={window_s!r}")
    if not isinstance(random_offset, bool):
        raise ValueError(f"random_offset must be True or False, got random_offset={random_offset!r}")
    return FollowCycle(
        cycles=tuple(loaded + extra),
        choices=tuple(range(len(loaded))),
        window=None if window_s is None else float(window_s),
        random_offset=random_offset,
        band=float(tracking_band_kmh) / KMH_PER_MS,
        max_brake_decel=float(max_brake_decel_g) * 9.80665,
    )


def _reach_task(
    task: str, target_speed_kmh: float | None, initial_speed_kmh: float | None, time_limit_s: float | None
) -> ReachSpeed:
    base = TASKS[task]
    changes: dict[str, Any] = {}
    if target_speed_kmh is not None:
        changes["target_speed"] = _check_option("target_speed_kmh", target_speed_kmh) / KMH_PER_MS
    if initial_speed_kmh is not None:
        changes["initial_speed"] = _check_option("initial_speed_kmh", initial_speed_kmh) / KMH_PER_MS
    if time_limit_s is not None:
        changes["time_limit"] = time_limit_s
    return dataclasses.replace(base, **changes)


def _replace(obj: Any, overrides: Mapping[str, Any] | None, what: str) -> Any:
    if not overrides:
        return obj
    names = {f.name for f in dataclasses.fields(obj)}
    for key in overrides:
        if key not in names:
            raise ValueError(f"{what} key must be one of {sorted(names)}, got {key!r}")
    return dataclasses.replace(obj, **dict(overrides))


@dataclass(slots=True)
class EnvState:
    """State of a batch of ``n`` cars (float64 arrays of shape ``(n,)`` unless noted)."""

    drive: itg.DriveState
    """Integrated state (speed, distance, rc, fuel, energy ledger), gear, time, time since shift."""
    target_speed: np.ndarray
    """Target speed, m/s."""
    start_speed: np.ndarray
    """Speed at reset, m/s."""
    grade: np.ndarray
    """Road grade, %."""
    wind: np.ndarray
    """Headwind, m/s."""
    mass: np.ndarray
    """Vehicle mass with payload, kg."""
    throttle: np.ndarray
    """Throttle of the last step."""
    belt_over: np.ndarray
    """Time the belt torque has been over capacity without a break, s."""
    kinetic_energy0: np.ndarray
    """Kinetic energy at reset, J (for the energy balance in ``info``)."""
    horizon: np.ndarray
    """Episode length, s: the task's time limit, or the rest of the cycle (window) from the offset."""
    cycle: np.ndarray
    """Drive cycle index into ``FollowCycle.cycles`` (int; 0 for the other tasks)."""
    cycle_offset: np.ndarray
    """Cycle time at reset, s (the episode's time 0)."""
    brake: np.ndarray
    """Friction brake force of the last step, N."""
    sq_error: np.ndarray
    """Sum of (V − Vt)² · Δt over the steps, m²/s (tracking RMS)."""
    outside_band: np.ndarray
    """Time with |V − Vt| beyond the tracking band, s (sampled at the end of each step)."""
    shifts: np.ndarray
    """Step-up gearbox shifts in the episode."""
    engine_work_pos: np.ndarray
    """Engine work summed over the steps where it was positive, J (engine efficiency)."""

    @property
    def n(self) -> int:
        """Number of cars."""
        return int(self.target_speed.shape[0])

    def copy(self) -> EnvState:
        """A deep copy."""
        return EnvState(self.drive.copy(), *(getattr(self, f).copy() for f in _PER_CAR))

    def put(self, idx: np.ndarray, sub: EnvState) -> EnvState:
        """A new state with the cars at indices ``idx`` replaced by the cars of ``sub`` (in order)."""
        new = self.copy()
        for f in dataclasses.fields(itg.DriveState):
            getattr(new.drive, f.name)[..., idx] = getattr(sub.drive, f.name)
        for f in _PER_CAR:
            getattr(new, f)[idx] = getattr(sub, f)
        return new


_PER_CAR = (
    "target_speed",
    "start_speed",
    "grade",
    "wind",
    "mass",
    "throttle",
    "belt_over",
    "kinetic_energy0",
    "horizon",
    "cycle",
    "cycle_offset",
    "brake",
    "sq_error",
    "outside_band",
    "shifts",
    "engine_work_pos",
)


def initial_ratio(pt: Powertrain, speed: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Variator ratio and step-up gear at reset.

    From standstill: rc_max in first gear. When rolling: the ratio that puts the engine midway
    between idle and redline (first gear if it can).
    """
    c = pt.cvpst
    e = pt.engine
    w_mid = 0.5 * (e.idle_speed + e.max_speed)
    rf = pt.vehicle.final_drive_ratio
    first = np.zeros(speed.shape, dtype=np.int64)
    rtf_max = pt.transmission_ratio(c.rc_max, first) * rf  # the largest total ratio there is
    rtf_min_first = pt.transmission_ratio(c.rc_min, first) * rf
    # Below ~6 km/h even rc_max cannot bring the engine to w_mid: take the largest ratio (the
    # inverse of eq. 4-4 has no solution there and would give a negative rc).
    want = np.minimum(w_mid * pt.vehicle.wheel_radius / np.maximum(speed, 1e-9), rtf_max)
    gear = np.where(want >= rtf_min_first, 0, pt.n_gears - 1).astype(np.int64)
    rc = np.clip(pt.variator_ratio_for_total(want, gear), c.rc_min, c.rc_max)
    return np.where(speed > 0, rc, c.rc_max), np.where(speed > 0, gear, 0)


def _draw(params: EnvParams, rng: np.random.Generator, options: Mapping[str, float]) -> dict[str, float]:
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


def validate_options(options: Mapping[str, Any] | None, task: Any = None) -> dict[str, Any]:
    """Check ``reset`` options: known keys, finite numbers in range (``ValueError`` otherwise).

    For a drive cycle (``task`` a :class:`FollowCycle`) the keys are :data:`CYCLE_OPTION_KEYS`:
    ``cycle`` (the name of one of the task's cycles) and ``offset_s`` (cycle time to start at, s).
    """
    if options is None:
        return {}
    if not isinstance(options, Mapping):
        raise ValueError(f"options must be a dict, got {type(options).__name__}")
    cycle = isinstance(task, FollowCycle)
    keys = CYCLE_OPTION_KEYS if cycle else OPTION_KEYS
    out: dict[str, Any] = {}
    for key, value in options.items():
        if key not in keys:
            raise ValueError(f"reset option must be one of {keys}, got {key!r}")
        if key == "cycle":
            if value not in task.names:
                raise ValueError(f"cycle must be one of {task.names}, got cycle={value!r}")
            out[key] = task.names.index(value)
        elif key == "offset_s":
            if isinstance(value, bool) or not isinstance(value, int | float | np.floating | np.integer):
                raise ValueError(f"offset_s must be a number, got offset_s={value!r}")
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"offset_s must be a finite number >= 0 s, got offset_s={value}")
            out[key] = float(value)
        else:
            out[key] = _check_option(key, value)
    return out


def _draw_cycle(params: EnvParams, rng: np.random.Generator, opts: Mapping[str, Any]) -> dict[str, float]:
    """One car's cycle, offset and horizon: the option, else drawn from the task's choices."""
    task = params.task
    assert isinstance(task, FollowCycle)
    if "cycle" in opts:
        k = int(opts["cycle"])
    elif len(task.choices) > 1:
        k = task.choices[int(rng.integers(len(task.choices)))]
    else:
        k = task.choices[0]
    duration = float(task.duration(np.array(k)))
    room = duration - (task.window or 0.0)
    if "offset_s" in opts:
        offset = float(opts["offset_s"])
        if not offset <= room:
            raise ValueError(
                f"offset_s must leave room for the episode: at most {room:g} s on {task.names[k]!r}"
                + (f" with window_s={task.window:g}" if task.window else "")
                + f", got offset_s={offset}"
            )
    elif task.random_offset:
        offset = float(rng.uniform(0.0, room))
    else:
        offset = 0.0
    horizon = task.window if task.window is not None else duration - offset
    return {"cycle": k, "offset": offset, "horizon": horizon}


def reset_batch(
    params: EnvParams, rngs: Sequence[np.random.Generator], options: Mapping[str, Any] | None = None
) -> tuple[EnvState, np.ndarray, dict[str, np.ndarray]]:
    """Start one car per generator in ``rngs`` (each car draws only from its own generator).

    Returns:
        The state, the observations ``(n, N_OBS)`` float32 and the info arrays.
    """
    task = params.task
    opts = validate_options(options, task)
    pt = params.powertrain
    cycle_task = isinstance(task, FollowCycle)
    road_opts = {k: v for k, v in opts.items() if k in _OPTION_SI}
    rows = [_draw(params, rng, road_opts) for rng in rngs]
    if cycle_task:  # the cycle is drawn after the road, from the same generator
        for r, rng in zip(rows, rngs, strict=True):
            r.update(_draw_cycle(params, rng, opts))
    else:
        for r in rows:
            r.update(cycle=0, offset=0.0, horizon=task.time_limit)
            if not r["initial_speed_kmh"] < r["target_speed_kmh"]:
                raise ValueError(
                    "initial_speed_kmh must be below target_speed_kmh, got "
                    f"initial_speed_kmh={r['initial_speed_kmh']}, target_speed_kmh={r['target_speed_kmh']}"
                )
    col = {k: np.array([r[k] for r in rows], dtype=float) for k in (*OPTION_KEYS, "offset", "horizon")}
    cyc = np.array([r["cycle"] for r in rows], dtype=np.int64)
    n = len(rows)
    speed = col["initial_speed_kmh"] / KMH_PER_MS
    if cycle_task:
        speed = task.speed_at(cyc, col["offset"])
        col["target_speed_kmh"] = speed * KMH_PER_MS
    rc, gear = initial_ratio(pt, speed)
    drive = itg.DriveState.initial(pt, n, speed=speed, rc=rc, gear=gear)
    state = EnvState(
        drive=drive,
        target_speed=col["target_speed_kmh"] / KMH_PER_MS,
        start_speed=speed,
        grade=col["grade_percent"],
        wind=col["wind_kmh"] / KMH_PER_MS,
        mass=pt.vehicle.total_mass + col["payload_kg"],
        throttle=np.zeros(n),
        belt_over=np.zeros(n),
        kinetic_energy0=np.zeros(n),
        horizon=col["horizon"],
        cycle=cyc,
        cycle_offset=col["offset"],
        brake=np.zeros(n),
        sq_error=np.zeros(n),
        outside_band=np.zeros(n),
        shifts=np.zeros(n),
        engine_work_pos=np.zeros(n),
    )
    zero = np.zeros(n)
    out, accel = _measure(pt, state, zero, zero, None)
    state.kinetic_energy0 = kinetic_energy(pt, state, out)
    deg = degrees(pt, params.constraints, out, state.drive.gear, zero)
    terms = {k: zero for k in TERMS}
    info = _info(params, state, out, accel, deg, terms, np.zeros(n, dtype=bool))
    return state, _observe(params, state, out, accel), info


def check_actions(actions: Any, n: int) -> np.ndarray:
    """Actions as a float64 ``(n, 2)`` array clipped to [-1, 1]; ``ValueError`` if not finite."""
    a = np.asarray(actions, dtype=np.float64)
    if a.size != 2 * n:
        raise ValueError(f"actions must have shape ({n}, 2), got shape {a.shape}")
    a = a.reshape(n, 2)
    if not np.all(np.isfinite(a)):
        raise ValueError(f"actions must be finite, got {a[~np.isfinite(a).all(axis=1)][:3].tolist()}")
    return np.clip(a, -1.0, 1.0)


def step_batch(
    params: EnvParams, state: EnvState, actions: Any
) -> tuple[EnvState, np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, np.ndarray]]:
    """Advance every car by one step under its action (held for ``dt``).

    Returns:
        ``(state, observation, reward, terminated, truncated, info)``; the input state is not
        modified. ``info`` maps names to ``(n,)`` arrays (physical quantities in the units their
        names say, reward terms, constraint degrees).
    """
    pt = params.powertrain
    task = params.task
    a = check_actions(actions, state.n)
    rc_rate = a[:, 0] * params.rc_rate_max
    s = state.copy()
    throttle, brake = task.pedal(a[:, 1], s.mass)
    speed0 = s.drive.y[itg.SPEED].copy()
    fuel0 = s.drive.y[itg.FUEL].copy()
    work0 = s.drive.y[itg.ENGINE_WORK].copy()
    gear0 = s.drive.gear.copy()
    road = Road(grade_percent=s.grade, wind=s.wind, mass=s.mass)
    itg.advance(pt, s.drive, rc_rate, throttle, params.dt, params.n_substeps, road, params.min_dwell, brake)
    s.throttle = throttle
    s.brake = np.zeros(s.n) if brake is None else brake
    out, accel = _measure(pt, s, rc_rate, throttle, brake)
    deg = degrees(pt, params.constraints, out, s.drive.gear, a[:, 0])
    s.belt_over = np.where(deg.belt_slip, s.belt_over + params.dt, 0.0)
    speed1 = s.drive.y[itg.SPEED]
    target = task.target_at(s)
    reached = task.reached(speed1, target)
    slip_end = (s.belt_over >= params.constraints.belt_slip_time - 1e-9) & deg.belt_slip & ~reached
    terminated = reached | slip_end
    truncated = (s.drive.time >= s.horizon - 1e-9) & ~terminated
    missed = truncated & task.budgeted
    fuel_g = (s.drive.y[itg.FUEL] - fuel0) * 1000.0
    error = speed1 - target
    s.sq_error = s.sq_error + error * error * params.dt
    band = getattr(task, "band", np.inf)
    s.outside_band = s.outside_band + np.where(np.abs(error) > band, params.dt, 0.0)
    s.shifts = s.shifts + (s.drive.gear != gear0)
    s.engine_work_pos = s.engine_work_pos + np.maximum(s.drive.y[itg.ENGINE_WORK] - work0, 0.0)
    tracking = error / band if isinstance(task, FollowCycle) else None
    terms = reward_terms(
        params.reward, params.dt, speed0, speed1, target, s.start_speed, fuel_g, deg, slip_end, missed,
        tracking,
    )  # fmt: skip
    reward = sum(terms[k] for k in TERMS)
    reward = np.nan_to_num(reward, nan=0.0, posinf=0.0, neginf=0.0)
    info = _info(params, s, out, accel, deg, terms, reached)
    return s, _observe(params, s, out, accel), reward, terminated, truncated, info


def _measure(
    pt: Powertrain, s: EnvState, rc_rate: np.ndarray, throttle: np.ndarray, brake: np.ndarray | None
) -> tuple[Outputs, np.ndarray]:
    """Powertrain outputs (each an ``(n,)`` array) and acceleration at the state, held controls."""
    c = pt.cvpst
    rc = s.drive.y[itg.VARIATOR_RATIO]
    at_stop = ((rc <= c.rc_min + 1e-12) & (rc_rate < 0)) | ((rc >= c.rc_max - 1e-12) & (rc_rate > 0))
    rate = np.where(at_stop, 0.0, rc_rate)
    road = Road(grade_percent=s.grade, wind=s.wind, mass=s.mass)
    extra = {"clutch_locked": s.drive.clutch_locked} if hasattr(s.drive, "clutch_locked") else {}
    controls = itg.Controls(rate, throttle, brake_force=brake)
    dy, out = itg.derivatives(pt, s.drive.y, s.drive.gear, controls, road, **extra)
    n = s.n
    out = Outputs(*(np.broadcast_to(np.asarray(x), (n,)) for x in out))
    return out, dy[itg.SPEED]


def kinetic_energy(pt: Powertrain, s: EnvState, out: Outputs) -> np.ndarray:
    """``½ M V² + ½ I_w (V/r)² + ½ It ω_in² + ½ Ie ωe²``, J (physics/vehicle.py docstring)."""
    v = pt.vehicle
    speed = np.maximum(s.drive.y[itg.SPEED], 0.0)
    w_wheel = speed / v.wheel_radius
    return 0.5 * (
        s.mass * speed**2
        + v.wheel_side_inertia * w_wheel**2
        + v.transmission_inertia * out.input_speed**2
        + pt.engine.inertia * out.engine_speed**2
    )


def _observe(params: EnvParams, s: EnvState, out: Outputs, accel: np.ndarray) -> np.ndarray:
    pt = params.powertrain
    task = params.task
    speed = s.drive.y[itg.SPEED]
    target = task.target_at(s)
    columns = [
            speed,
            accel,
            out.engine_speed,
            s.drive.y[itg.VARIATOR_RATIO],
            s.drive.gear.astype(float),
            out.total_ratio,
            s.throttle,
            target,
            target - speed,
            s.horizon - s.drive.time,
            out.belt_torque / pt.cvpst.belt_torque_capacity,
            s.grade,
    ]  # fmt: skip
    if isinstance(task, FollowCycle):
        columns += [task.target_at(s, ahead) for ahead in task.preview]
        columns += [speed - target, task.brake_fraction(s.brake, s.mass)]
    return obs_mod.scale(_scaling(params), np.stack(columns, axis=1))


def observation_table(params: EnvParams) -> tuple[obs_mod.Entry, ...]:
    """The observation entries of the env described by ``params`` (base table plus the task's)."""
    base = obs_mod.table(params.powertrain, params.task.time_limit)
    if isinstance(params.task, FollowCycle):
        return base + obs_mod.cycle_entries(params.task.preview)
    return base


def _scaling(params: EnvParams) -> obs_mod.Scaling:
    return obs_mod.scaling(observation_table(params))


def observation_bounds(params: EnvParams) -> tuple[np.ndarray, np.ndarray]:
    """Bounds of the single observation Box: [-1, 1] in every entry, float32."""
    ones = np.ones(len(observation_table(params)), dtype=np.float32)
    return -ones, ones


INFO_KEYS = (
    "speed_kmh", "acceleration", "distance_m", "time_s", "engine_speed_rpm", "engine_torque_nm",
    "engine_power_kw", "throttle", "variator_ratio", "cvpst_ratio", "step_up_gear", "total_ratio",
    "efficiency", "belt_torque_nm", "belt_power_share", "fuel_rate_gs", "fuel_g", "clutch_slipping",
    "constraint_overspeed", "constraint_belt", "constraint_stop", "belt_slip", "target_speed_kmh",
    "target_reached", "engine_work_j", "road_work_j", "transmission_loss_j", "clutch_loss_j",
    "kinetic_energy_j", "kinetic_energy0_j",
    *(f"reward_{k}" for k in TERMS),
)  # fmt: skip
"""Keys of ``info`` (each a float per car; booleans as 0/1 in the vector env's arrays)."""

CYCLE_INFO_KEYS = (
    "tracking_error_kmh", "pedal", "brake_force_n", "brake_power_kw", "brake_work_j", "cycle_index",
    "cycle_time_s", *metrics_mod.METRIC_KEYS,
)  # fmt: skip
"""Keys the drive-cycle task adds to ``info``: the step's tracking error (V − Vt), pedal (−1 … 1),
brake force and power, the brake's work, the cycle and its time, and the episode metrics so far
(:func:`cvpst_gym.envs.metrics.cycle_metrics`; at the last step of an episode they are the
episode's)."""


def _info(
    params: EnvParams,
    s: EnvState,
    out: Outputs,
    accel: np.ndarray,
    deg: Degrees,
    terms: Mapping[str, np.ndarray],
    reached: np.ndarray,
) -> dict[str, np.ndarray]:
    pt = params.powertrain
    y = s.drive.y
    gear_ratio = pt.gear_ratio(s.drive.gear)
    info = {
        "speed_kmh": y[itg.SPEED] * KMH_PER_MS,
        "acceleration": accel,
        "distance_m": y[itg.DISTANCE],
        "time_s": s.drive.time,
        "engine_speed_rpm": out.engine_speed / RAD_S_PER_RPM,
        "engine_torque_nm": out.engine_torque,
        "engine_power_kw": out.engine_power / 1000.0,
        "throttle": s.throttle,
        "variator_ratio": y[itg.VARIATOR_RATIO],
        "cvpst_ratio": out.total_ratio / (pt.vehicle.final_drive_ratio * gear_ratio),
        "step_up_gear": s.drive.gear,
        "total_ratio": out.total_ratio,
        "efficiency": out.efficiency,
        "belt_torque_nm": out.belt_torque,
        "belt_power_share": out.belt_power_share,
        "fuel_rate_gs": out.fuel_rate * 1000.0,
        "fuel_g": y[itg.FUEL] * 1000.0,
        "clutch_slipping": out.slipping,
        "constraint_overspeed": deg.overspeed,
        "constraint_belt": deg.belt,
        "constraint_stop": deg.stop,
        "belt_slip": deg.belt_slip,
        "target_speed_kmh": params.task.target_at(s) * KMH_PER_MS,
        "target_reached": reached,
        "engine_work_j": y[itg.ENGINE_WORK],
        "road_work_j": y[itg.ROAD_WORK],
        "transmission_loss_j": y[itg.TRANSMISSION_LOSS],
        "clutch_loss_j": y[itg.CLUTCH_LOSS],
        "kinetic_energy_j": kinetic_energy(pt, s, out),
        "kinetic_energy0_j": s.kinetic_energy0,
    }
    for k in TERMS:
        info[f"reward_{k}"] = terms[k]
    task = params.task
    if isinstance(task, FollowCycle):
        brake_frac = task.brake_fraction(s.brake, s.mass)
        info.update(
            tracking_error_kmh=(y[itg.SPEED] - task.target_at(s)) * KMH_PER_MS,
            pedal=np.where(s.brake > 0, -brake_frac, s.throttle),
            brake_force_n=s.brake,
            brake_power_kw=out.brake_power / 1000.0,
            brake_work_j=y[itg.BRAKE_WORK],
            cycle_index=s.cycle,
            cycle_time_s=s.cycle_offset + s.drive.time,
        )
        info.update(
            metrics_mod.cycle_metrics(
                fuel_kg=y[itg.FUEL], distance_m=y[itg.DISTANCE], time_s=s.drive.time, sq_error=s.sq_error,
                outside_band_s=s.outside_band, engine_work_j=s.engine_work_pos, shifts=s.shifts,
                lower_heating_value=pt.engine.lower_heating_value,
            )
        )  # fmt: skip
    return info
