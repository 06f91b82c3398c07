"""Parameters of the environments: :class:`EnvParams` and its builder from the registered kwargs.

The pieces are composed, not inherited: :class:`EnvParams` holds the powertrain, a task
(:mod:`~cvpst_gym.envs.tasks`), reward weights (:mod:`~cvpst_gym.envs.reward`) and constraint
settings (:mod:`~cvpst_gym.envs.constraints`), all frozen dataclasses; :func:`make_params` builds
it from the JSON-able keyword arguments of the registered ids (units at this edge: km/h, %, kg).
Once built, the parameters are also flattened into the arrays the compiled step reads
(:attr:`EnvParams.kernel`), so a step never converts a dataclass.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np

from cvpst_gym.envs import kernel as kn
from cvpst_gym.envs import observation as obs_mod
from cvpst_gym.envs.constraints import ConstraintParams
from cvpst_gym.envs.options import OPTION_KEYS, OPTION_RANGES, check_option
from cvpst_gym.envs.reward import PRESETS, RewardWeights, weights_vector
from cvpst_gym.envs.tasks import TASKS, FollowCycle, ReachSpeed
from cvpst_gym.powertrain import Powertrain, pack
from cvpst_gym.rules import NON_NEGATIVE, POSITIVE, Names, Rule, check, instance, integer, number, param
from cvpst_gym.units import KMH_PER_MS
from cvpst_gym.variants import DEFAULT_VARIANT, apply_variant, check_variant

DEFAULT_DT = 0.1
"""Environment step, s (issue 4)."""
DEFAULT_SUBSTEPS = 1
"""RK4 sub-steps per 0.1 s step, chosen by measurement (``tests/test_env_physics.py``): for the same
action sequence (:class:`~cvpst_gym.envs.baselines.EngineSpeedTracker`), the 0–100 km/h time with
one sub-step differs from a 400-sub-step run by 1e-7 (3450 rpm, full throttle: 8.231460 vs
8.231459 s; 2600 rpm, 80 % throttle: 15.763953 vs 15.763954 s). One is enough because
:func:`cvpst_gym.integrate.advance_car_k` locates the events inside a step (ratio stops in closed form,
clutch lock-up by iteration); before it located the lock-up, 4 sub-steps were needed for 0.09 %."""


def _option_rule(key: str, unit: str = "") -> Rule:
    """The rule of a road or load default: its reset option's range (:data:`OPTION_RANGES`), in SI."""
    _, factor, lo, hi = OPTION_RANGES[key]
    return number(lo * factor, hi * factor, lo_incl=True, hi_incl=True, unit=unit)


@functools.lru_cache(maxsize=1)
def default_powertrain() -> Powertrain:
    """The environments' car: CVPST, slipping launch clutch, consistent inertia model (defaults).

    Built and checked once per process (it is frozen; every env build asks for it).
    """
    return Powertrain(transmission="cvpst", launch="clutch")


@dataclass(frozen=True, slots=True)
class EnvParams:
    """Everything that defines an environment; frozen, shared by the scalar and vector envs."""

    powertrain: Powertrain = param(factory=default_powertrain, rule=instance(Powertrain))
    """The car (:class:`~cvpst_gym.powertrain.Powertrain`); must be a CVPST."""
    task: ReachSpeed | FollowCycle = param(
        factory=lambda: TASKS["accel"], rule=instance(ReachSpeed, FollowCycle)
    )
    """Start state, target and termination (:mod:`cvpst_gym.envs.tasks`)."""
    reward: RewardWeights = param(factory=RewardWeights, rule=instance(RewardWeights))
    """Reward weights (:mod:`cvpst_gym.envs.reward`)."""
    constraints: ConstraintParams = param(factory=ConstraintParams, rule=instance(ConstraintParams))
    """Constraint monitor settings (:mod:`cvpst_gym.envs.constraints`)."""
    grade_percent: float = param(0.0, _option_rule("grade_percent"))
    """Default road grade, % (thesis 6.1: level road)."""
    payload: float = param(0.0, _option_rule("payload_kg"))
    """Default payload on top of the vehicle's mass, kg."""
    wind: float = param(10.0 / KMH_PER_MS, _option_rule("wind_kmh", unit="speed"))
    """Default headwind, m/s (thesis 6.1: 10 km/h)."""
    randomize: tuple[tuple[str, float, float], ...] = param((), instance(tuple))
    """Domain randomisation: (option key, low, high) drawn uniformly at each reset, option units."""
    dt: float = param(DEFAULT_DT, POSITIVE)
    """Step length, s."""
    n_substeps: int = param(DEFAULT_SUBSTEPS, integer(1))
    """RK4 sub-steps per step."""
    rc_rate_max: float = param(4.0, POSITIVE)
    """|d rc/dt| at |a₀| = 1, 1/s. Default: the powertrain's ``cvpst.rc_rate_max`` (4 /s, the 2.5 → 0.5
    span in 0.5 s, fast hydraulic pulley actuation of production metal-belt CVTs)."""
    min_dwell: float = param(0.5, NON_NEGATIVE)
    """Least time between two step-up shifts, s: every shift the ratio command asks for (up at
    ``rc_min``, down at ``rc_max``) and the return to first at standstill waits for it (hysteresis
    against hunting; production automatics hold a gear for about 0.5–1 s after a shift). The one
    exception is the overspeed protection's upshift (:attr:`engine_speed_limit_margin`)."""
    engine_speed_limit_margin: float = param(0.10, NON_NEGATIVE)
    """The engine's mechanical speed limit above the redline, as a fraction of it: the ratio
    actuator never lets the ratio drive the engine above ``max_speed · (1 + margin)`` (3850 rpm for
    the 3500 rpm redline). 10 % is the usual gap between a production engine's redline and the speed
    its valvetrain tolerates (assumed). A real transmission controller does the same: a CVT's ratio
    controller never commands a ratio that over-revs the engine, and an automatic upshifts at the
    limit whatever the driver asks (:func:`cvpst_gym.integrate.ratio_mode_k`: the engine is held at
    the limit, the ratio following the vehicle speed). Only the road can over-rev it, at the
    smallest total ratio (298 km/h with the default car)."""
    kernel: KernelInputs = field(init=False, repr=False, compare=False)
    """The parameters as the compiled step reads them (built once, in ``__post_init__``)."""
    _table: tuple[obs_mod.Entry, ...] = field(init=False, repr=False, compare=False)
    """:meth:`observation_table`, computed once (the params are frozen)."""

    def __post_init__(self) -> None:
        """Check every field against the rule it declares, then a CVPST and the randomisation ranges."""
        check(self, "", _cross_env)
        table = (
            obs_mod.table(
                self.powertrain,
                self.task.time_limit,
                self.engine_speed_limit,
                self.task.max_brake_decel,
                self.rc_rate_max,
            )  # fmt: skip
            + self.task.observation_entries()
        )
        object.__setattr__(self, "_table", table)
        object.__setattr__(self, "kernel", _kernel_inputs(self))

    @property
    def engine_speed_limit(self) -> float:
        """The engine speed the ratio actuator never drives the engine past, rad/s."""
        return self.powertrain.engine.max_speed * (1.0 + self.engine_speed_limit_margin)

    @property
    def max_episode_steps(self) -> int:
        """Steps in the task's time limit."""
        return int(math.ceil(self.task.time_limit / self.dt - 1e-9))

    def observation_table(self) -> tuple[obs_mod.Entry, ...]:
        """The observation entries: the base table, then the task's (built once, at construction)."""
        return self._table

    def info_keys(self) -> tuple[str, ...]:
        """The keys of ``info``: the base keys, then the task's."""
        return obs_mod.INFO_KEYS + self.task.info_keys()


def _cross_env(p: EnvParams, n: Names) -> None:
    if p.powertrain.transmission != "cvpst":
        raise n.error(
            f"powertrain.transmission must be 'cvpst' for the CVPST envs, got {p.powertrain.transmission!r}"
        )
    for key, lo, hi in p.randomize:
        if key not in OPTION_RANGES:
            raise n.error(f"randomize key must be one of {OPTION_KEYS}, got {key!r}")
        check_option(key, lo)
        check_option(key, hi)
        if not lo <= hi:
            raise n.error(f"randomize[{key!r}] must be [low, high] with low <= high, got [{lo}, {hi}]")
    p.task.check_randomize({k: (lo, hi) for k, lo, hi in p.randomize})


def observation_table(params: EnvParams) -> tuple[obs_mod.Entry, ...]:
    """The observation entries of the env described by ``params`` (base table plus the task's)."""
    return params.observation_table()


def observation_bounds(params: EnvParams) -> tuple[np.ndarray, np.ndarray]:
    """Bounds of the single observation Box: [-1, 1] in every entry, float32."""
    ones = np.ones(params.kernel.n_obs, dtype=np.float32)
    return -ones, ones


class KernelInputs(NamedTuple):
    """What :mod:`cvpst_gym.envs.kernel` reads besides the state: parameters and the task's traces."""

    powertrain: np.ndarray
    """The car's flat parameter vector (:func:`cvpst_gym.powertrain.pack`)."""
    env: np.ndarray
    times: np.ndarray
    speeds: np.ndarray
    lengths: np.ndarray
    n_obs: int
    info_keys: tuple[str, ...]


def _kernel_inputs(p: EnvParams) -> KernelInputs:
    """Flatten ``p`` into the env vector (layout ``E_*`` of :mod:`cvpst_gym.envs.kernel`)."""
    task = p.task
    table = p.observation_table()
    scaling = obs_mod.scaling(table)
    head = np.zeros(kn.E_DATA)
    head[kn.E_DT] = p.dt
    head[kn.E_SUBSTEPS] = p.n_substeps
    head[kn.E_DWELL] = p.min_dwell
    head[kn.E_RATE_MAX] = p.rc_rate_max
    head[kn.E_OVERSPEED_MARGIN] = p.constraints.overspeed_margin
    head[kn.E_BELT_ONSET] = p.constraints.belt_onset
    head[kn.E_SLIP_TIME] = p.constraints.belt_slip_time
    head[kn.E_SPEED_LIMIT] = p.engine_speed_limit
    head[kn.E_W : kn.E_W + kn.N_TERMS] = weights_vector(p.reward)
    head[kn.E_TASK] = task.kind
    head[kn.E_BUDGETED] = float(task.budgeted)
    head[kn.E_BAND] = task.band
    head[kn.E_BRAKE_DECEL] = task.max_brake_decel
    times, speeds, lengths, shift = task.tables()
    head[kn.E_SHIFT] = shift
    head[kn.E_N_PREVIEW] = len(task.preview)
    head[kn.E_N_OBS] = len(table)
    env = np.concatenate((head, task.preview, scaling.centre, scaling.inv_half)).astype(float)
    return KernelInputs(pack(p.powertrain), env, times, speeds, lengths, len(table), p.info_keys())


EPA_TEST_PAYLOAD_KG = 136.0
"""EPA test weight = curb weight + 300 lb (136 kg) (40 CFR 86.129-94, "loaded vehicle weight"): the
cycle tasks' default payload."""


def make_params(
    task: str = "accel",
    powertrain: str | Mapping[str, Any] | None = None,
    target_speed_kmh: float | None = None,
    initial_speed_kmh: float | None = None,
    time_limit_s: float | None = None,
    grade_percent: float = 0.0,
    payload_kg: float | None = None,
    wind_kmh: float | None = None,
    reward: Mapping[str, float] | None = None,
    constraints: Mapping[str, float] | None = None,
    randomize: Mapping[str, Sequence[float]] | None = None,
    dt: float = DEFAULT_DT,
    n_substeps: int = DEFAULT_SUBSTEPS,
    rc_rate_max: float | None = None,
    min_dwell: float = 0.5,
    engine_speed_limit_margin: float = 0.10,
    cycle: str | Sequence[str] | None = None,
    window_s: float | None = None,
    random_offset: bool = False,
    max_brake_decel_g: float = 0.8,
    tracking_band_kmh: float = 2.0,
    variant: str = DEFAULT_VARIANT,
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
        payload_kg: Payload added to the vehicle mass, kg. None = the task's test condition: 0 for
            the Accel tasks (the thesis's 800 kg), :data:`EPA_TEST_PAYLOAD_KG` (136 kg) for cycles.
        wind_kmh: Headwind, km/h (negative: tailwind). None = the task's test condition: the
            thesis's 10 km/h for the Accel tasks, 0 for cycles (EPA tests run on a dynamometer).
        reward: Overrides of the task's reward weights (:class:`RewardWeights` fields).
        constraints: Overrides of :class:`ConstraintParams` fields.
        randomize: Option key → ``[low, high]`` drawn at every reset (keys of :data:`OPTION_KEYS`).
        dt: Step, s.
        n_substeps: RK4 sub-steps per step.
        rc_rate_max: Ratio rate at full action, 1/s (default: the powertrain's ``cvpst.rc_rate_max``).
        min_dwell: Least time between step-up shifts, s (:attr:`EnvParams.min_dwell`).
        engine_speed_limit_margin: The engine's mechanical speed limit above the redline, as a
            fraction of it (:attr:`EnvParams.engine_speed_limit_margin`).
        cycle: Drive cycle(s) for ``task="cycle"``: a shipped name (``"udds"``, ``"hwfet"``, ``"us06"``,
            ``"wltc_3b"``), a CSV path (time s, speed m/s), or a list of them drawn from at each
            reset; None = all four shipped cycles.
        window_s: Episode length for sub-cycle windows, s (None: to the end of the cycle).
        random_offset: Start each episode at a random time of the cycle.
        max_brake_decel_g: Friction-brake force at full pedal, in g times the car's mass.
        tracking_band_kmh: Tracking tolerance band ±, km/h (metrics and penalty scale).
        variant: Model variant, ``"consistent"`` (default) or ``"thesis"`` (:mod:`cvpst_gym.variants`).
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
    check_variant(variant)
    if powertrain is None:
        pt = default_powertrain()
    else:
        from cvpst_gym.config import load_powertrain

        pt = load_powertrain(powertrain if isinstance(powertrain, str) else dict(powertrain))
    pt = apply_variant(pt, variant)
    if payload_kg is None:
        payload_kg = EPA_TEST_PAYLOAD_KG if task == "cycle" else 0.0
    if wind_kmh is None:
        wind_kmh = 0.0 if task == "cycle" else 10.0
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
        grade_percent=check_option("grade_percent", grade_percent),
        payload=check_option("payload_kg", payload_kg),
        wind=check_option("wind_kmh", wind_kmh) / KMH_PER_MS,
        randomize=tuple(ranges),
        dt=dt,
        n_substeps=n_substeps,
        rc_rate_max=pt.cvpst.rc_rate_max if rc_rate_max is None else rc_rate_max,
        min_dwell=min_dwell,
        engine_speed_limit_margin=engine_speed_limit_margin,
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
        changes["target_speed"] = check_option("target_speed_kmh", target_speed_kmh) / KMH_PER_MS
    if initial_speed_kmh is not None:
        changes["initial_speed"] = check_option("initial_speed_kmh", initial_speed_kmh) / KMH_PER_MS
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
