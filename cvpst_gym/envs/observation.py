"""The observation vector: which physical quantities, their ranges and the scaling to [-1, 1].

Each entry ``x`` with physical range ``[lo, hi]`` is mapped affinely, ``o = 2 (x − lo)/(hi − lo) − 1``,
then clipped to [-1, 1] and cast to float32 (by the compiled step, :mod:`cvpst_gym.envs.kernel`); a
non-finite value is never masked: the step raises ``ValueError`` naming it. The ranges cover every
value the car can reach, so the clip never bites on a physical quantity: engine speed up to the
overspeed protection's limit (:attr:`cvpst_gym.envs.params.EnvParams.engine_speed_limit`), vehicle
speed up to the speed at which that limit is reached in the smallest total ratio
(:func:`top_speed`; beyond it only a road pushing the car past its top speed over-revs the
engine), acceleration within the force bounds of :func:`acceleration_span`, belt load within the
engine's torque range. With the default car and the Accel task:

=====  ==============================  =====  ======  =======
index  quantity                        unit   min     max
=====  ==============================  =====  ======  =======
0      vehicle speed V                 km/h   0       297.8
1      acceleration a                  m/s²   −20.7   22.9
2      engine speed ωe                 rpm    0       3850
3      variator ratio rc               —      0.5     2.5
4      step-up gear (0 = first)        —      0       1
5      total ratio rtf                 —      0       15.6
6      last throttle                   —      0       1
7      target speed Vt                 km/h   0       200
8      gap to target Vt − V            km/h   −297.8  200
9      time left                       s      0       30
10     belt torque / capacity          —      −0.5    1.5
11     road grade                      %      −20     20
=====  ==============================  =====  ======  =======

Rows 0–5, 8 and 10 follow the parameters (the speed limit, the variator stops, the number of
step-up gears, the largest total ratio ``rt(rc_max) · rst1 · rf``, the brake, the belt capacity),
row 9 the task's time limit. Internally everything is SI; the units above are those of the ranges
as written.

The drive-cycle task (``task="cycle"``) appends :func:`cycle_entries`: the target previewed 1, 2, 5
and 10 s ahead, the tracking error on a finer scale (a zoom of row 8, clipped at ±20 km/h: row 8
carries the full value), and the last brake pedal (rows 12–17). Row 7 is then the target now, row
8 the gap to it and row 9 the time left in the episode.
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import lru_cache
from typing import NamedTuple

import numpy as np

from cvpst_gym.envs import metrics as metrics_mod
from cvpst_gym.envs.options import MAX_GRADE, MAX_SPEED
from cvpst_gym.envs.reward import TERMS
from cvpst_gym.physics import cvpst as cv
from cvpst_gym.physics import engine as eng
from cvpst_gym.physics import vehicle as veh
from cvpst_gym.powertrain import Powertrain

MAX_WIND = 150.0 / 3.6
"""Largest head- or tailwind the options accept, m/s (:data:`cvpst_gym.envs.options.OPTION_RANGES`)."""


class Entry(NamedTuple):
    """One observation entry: name, SI unit and physical range."""

    name: str
    unit: str
    low: float
    high: float


def top_speed(pt: Powertrain, engine_speed_limit: float) -> float:
    """Speed at which the engine reaches ``engine_speed_limit`` (rad/s) in the smallest total ratio, m/s.

    The overspeed protection keeps the engine at or below the limit up to this speed; beyond it
    (which only a road pushing the car past its top speed can reach) the wheels over-rev it.
    """
    c = pt.cvpst
    rtf_min = float(pt.transmission_ratio(c.rc_min, pt.n_gears - 1)) * pt.vehicle.final_drive_ratio
    return engine_speed_limit * pt.vehicle.wheel_radius / rtf_min


def _torque_span(pt: Powertrain, engine_speed_limit: float) -> tuple[float, float]:
    """Least (closed throttle at the limit, accessories at idle) and largest (WOT) engine torque, N·m."""
    p = pt.packed
    w = np.linspace(0.0, engine_speed_limit, 401)
    wot = max(float(eng.wot_torque_k(p, float(x))) for x in w)
    drag = float(eng.friction_torque_k(p, engine_speed_limit))
    drag += pt.engine.accessory_power / max(min(pt.engine.idle_speed, pt.clutch_speed), 1.0)
    return -drag, wot


def acceleration_span(
    pt: Powertrain, engine_speed_limit: float, max_brake_decel: float, rc_rate_max: float
) -> tuple[float, float]:
    """Bounds of the car's acceleration over every state, command and road the env accepts, m/s².

    Each is a sum of bounds on the forces (the mass the car's own, payload only slows it): the
    engine's torque through the largest total ratio (WOT, or closed throttle and accessories), the
    road (a 20 % grade, a 150 km/h tail- or headwind, the drag at :func:`top_speed`), the full
    brake, and the input inertia's reaction to the fastest ratio change,
    ``I_in · max(d rtf/d rc) · ṙc_max · ω_limit / r`` (its power ``I_in ω dω/dt`` over the speed).
    """
    v, c = pt.vehicle, pt.cvpst
    pv = pt.packed
    r = v.wheel_radius
    m = v.mass
    rf = v.final_drive_ratio
    rtf_max = float(pt.transmission_ratio(c.rc_max, 0)) * rf
    rc = np.linspace(c.rc_min, c.rc_max, 201)
    gears = [float(pt.gear_ratio(g)) for g in range(pt.n_gears)]
    slope = max(float(cv.cvpst_ratio_derivative(x, c.rg, c.rcg)) * g * rf for x in rc for g in gears)
    inertia = (pt.engine.inertia + v.transmission_inertia) * slope * rc_rate_max * engine_speed_limit / r
    t_low, t_high = _torque_span(pt, engine_speed_limit)
    v_top = max(top_speed(pt, engine_speed_limit), MAX_SPEED)
    push = -float(veh.road_load_k(pv, 0.0, -MAX_GRADE, -MAX_WIND, m))
    resist = float(veh.road_load_k(pv, v_top, MAX_GRADE, MAX_WIND, m))
    high = (t_high * rtf_max / r + inertia + max(push, 0.0)) / m
    low = -(-t_low * rtf_max / r + inertia + resist) / m - max_brake_decel
    return low, high


@lru_cache(maxsize=64)
def table(
    pt: Powertrain,
    time_limit: float,
    engine_speed_limit: float,
    max_brake_decel: float = 0.0,
    rc_rate_max: float | None = None,
) -> tuple[Entry, ...]:
    """The observation entries for powertrain ``pt`` and a task ``time_limit`` (s), in order.

    ``engine_speed_limit`` (rad/s) is the overspeed protection's; ``max_brake_decel`` (m/s²) the
    full brake's; ``rc_rate_max`` (1/s; None = the powertrain's) the ratio rate at full action.
    Computed once per argument set (a few ms: every env build asks for it); the table is a tuple
    of immutable entries.
    """
    c = pt.cvpst
    rtf_max = float(pt.transmission_ratio(c.rc_max, 0)) * pt.vehicle.final_drive_ratio
    rate = c.rc_rate_max if rc_rate_max is None else rc_rate_max
    v_top = max(top_speed(pt, engine_speed_limit), SPEED_HEADROOM * MAX_SPEED)
    a_low, a_high = acceleration_span(pt, engine_speed_limit, max_brake_decel, rate)
    t_low, t_high = _torque_span(pt, engine_speed_limit)
    share = float(cv.belt_power_share(c.rc_min, c.rg, c.rcg))
    cap = c.belt_torque_capacity
    return (
        Entry("speed", "m/s", 0.0, v_top),
        Entry("acceleration", "m/s2", a_low, a_high),
        Entry("engine_speed", "rad/s", 0.0, engine_speed_limit),
        Entry("variator_ratio", "-", c.rc_min, c.rc_max),
        Entry("step_up_gear", "-", 0.0, float(max(pt.n_gears - 1, 1))),
        Entry("total_ratio", "-", 0.0, rtf_max),
        Entry("throttle", "-", 0.0, 1.0),
        Entry("target_speed", "m/s", 0.0, MAX_SPEED),
        Entry("speed_gap", "m/s", -v_top, MAX_SPEED),
        Entry("time_left", "s", 0.0, time_limit),
        Entry("belt_load", "-", min(t_low * share / cap, -0.5), max(t_high * share / cap, 1.5)),
        Entry("grade", "%", -MAX_GRADE, MAX_GRADE),
    )


SPEED_HEADROOM = 1.1
"""The speed range reaches at least this many times the largest target: the step that reaches a
target ends a little past it."""


N_OBS = 12
"""Length of the base observation vector (the Accel tasks'); a task may append entries."""

MAX_TRACKING_ERROR = 20.0 / 3.6
"""Range of the fine tracking-error entry, ±m/s (±20 km/h, ten times the ±2 km/h band)."""


def cycle_entries(preview: tuple[float, ...]) -> tuple[Entry, ...]:
    """Entries the drive-cycle task appends: target preview, tracking error, brake pedal."""
    return (
        *(Entry(f"target_speed_{p:g}s", "m/s", 0.0, MAX_SPEED) for p in preview),
        Entry("tracking_error", "m/s", -MAX_TRACKING_ERROR, MAX_TRACKING_ERROR),
        Entry("brake", "-", 0.0, 1.0),
    )


class Scaling(NamedTuple):
    """Affine map physical → [-1, 1]: ``o = (x − centre) · inv_half``; back: ``x = o · half + centre``."""

    centre: np.ndarray
    inv_half: np.ndarray
    half: np.ndarray
    """Half of each range, ``(high − low) / 2`` (computed from the range, not as ``1 / inv_half``)."""


def scaling(entries: tuple[Entry, ...]) -> Scaling:
    """The affine scaling of a table."""
    lo = np.array([e.low for e in entries])
    hi = np.array([e.high for e in entries])
    return Scaling(0.5 * (lo + hi), 2.0 / (hi - lo), 0.5 * (hi - lo))


def scale(s: Scaling | tuple[Entry, ...], x: np.ndarray) -> np.ndarray:
    """Scaled observations from physical values ``(..., n_entries)``, clipped to [-1, 1], float32.

    The map of the compiled step (:mod:`cvpst_gym.envs.kernel`), for one observation or a batch.
    """
    s = s if isinstance(s, Scaling) else scaling(s)
    o = (np.asarray(x, dtype=np.float64) - s.centre) * s.inv_half
    return np.clip(o, -1.0, 1.0).astype(np.float32)


def unscale(s: Scaling | tuple[Entry, ...], obs: np.ndarray) -> np.ndarray:
    """Physical values (SI, float64) from scaled observations, ``(n_entries,)`` or ``(n, n_entries)``.

    The inverse of :func:`scale` inside the ranges (to the float32 rounding of the observation);
    a value clipped at ±1 comes back as its range's bound. ``s`` is a table's :func:`scaling` or
    the table itself (``EnvParams.observation_table()``).
    """
    s = s if isinstance(s, Scaling) else scaling(s)
    return np.asarray(obs, dtype=np.float64) * s.half + s.centre


INFO_KEYS = (
    "speed_kmh", "acceleration", "distance_m", "time_s", "engine_speed_rpm", "engine_torque_nm",
    "engine_power_kw", "throttle", "variator_ratio", "cvpst_ratio", "step_up_gear", "total_ratio",
    "efficiency", "belt_torque_nm", "belt_power_share", "fuel_rate_gs", "fuel_g", "clutch_slipping",
    "constraint_overspeed", "constraint_belt", "constraint_stop", "belt_slip", "target_speed_kmh",
    "target_reached", "engine_work_j", "road_work_j", "transmission_loss_j", "clutch_loss_j",
    "kinetic_energy_j", "kinetic_energy0_j",
    *(f"reward_{k}" for k in TERMS), "engine_speed_max_rpm", "target_time_s", "step_up_shifts",
    "shift_loss_j", "accessory_work_j", "brake_work_j", "energy_residual_j", "tyre_force_n", "grip_force_n",
    "traction_cut_nm",
)  # fmt: skip
"""Keys of ``info`` (each a float per car; flags 0/1 are bools, gears, counts and cycle indices ints).

``engine_speed_max_rpm`` is the largest engine speed inside the step (located along the RK4
sub-steps, :func:`cvpst_gym.integrate.run_max_engine_speed_k`; the overspeed degree is judged on
it); ``target_time_s`` the located time the speed reached the target, in the step that reaches it
(root of the RK4 dense output, :func:`cvpst_gym.integrate.crossing_k`; 0 on every other step and on
drive cycles); ``step_up_shifts`` the step-up shifts in the episode so far."""

CYCLE_INFO_KEYS = (
    "tracking_error_kmh", "pedal", "brake_force_n", "brake_power_kw", "cycle_index",
    "cycle_time_s", *metrics_mod.METRIC_KEYS,
)  # fmt: skip
"""Keys the drive-cycle task adds to ``info``: the step's tracking error (V − Vt), pedal (−1 … 1),
brake force and power, the brake's work, the cycle and its time, and the episode metrics so far
(:func:`cvpst_gym.envs.metrics.cycle_metrics`; at the last step of an episode they are the
episode's)."""

BOOL_KEYS = ("clutch_slipping", "belt_slip", "target_reached")
"""Info keys that are flags."""
INT_KEYS = ("step_up_gear", "cycle_index", "step_up_shifts")
"""Info keys that are counts or indices."""


KIND_NUMBER, KIND_FLAG, KIND_COUNT = 0, 1, 2


def info_kinds(keys: Sequence[str]) -> np.ndarray:
    """How :func:`info_views` converts each of ``keys`` (``KIND_*``), for loops that record info rows.

    A compiled loop that copies info rows (:meth:`agents.cycle_baselines.CycleTracker.closed_loop`)
    converts them the same way: a flag to 1.0 or 0.0, a count to its integer value.
    """
    return np.array(
        [KIND_FLAG if k in BOOL_KEYS else KIND_COUNT if k in INT_KEYS else KIND_NUMBER for k in keys],
        dtype=np.int64,
    )


def info_views(keys: tuple[str, ...], rows: np.ndarray) -> dict[str, np.ndarray]:
    """``info`` of a batch: one ``(n,)`` array per key, views of ``rows`` (flags and indices converted)."""
    info = {k: rows[j] for j, k in enumerate(keys)}
    for k in BOOL_KEYS:
        info[k] = info[k] != 0.0
    for k in INT_KEYS:
        if k in info:
            info[k] = info[k].astype(np.int64)
    return info


class InfoScalars:
    """The ``info`` dict of one car as Python scalars (flags bools, indices ints), from its column.

    Built once per env from its info keys; a call copies a dict already holding every key (no
    rehashing as it grows) and fills it. A new dict each call: an info kept by the caller is
    never changed by a later step.
    """

    __slots__ = ("_counts", "_flags", "_template", "keys")

    def __init__(self, keys: tuple[str, ...]) -> None:
        """Plan the dict of ``keys`` (the env's ``params.kernel.info_keys``)."""
        self.keys = keys
        self._template: dict[str, float | int | bool] = dict.fromkeys(keys, 0.0)
        self._flags = tuple((k, keys.index(k)) for k in BOOL_KEYS)
        self._counts = tuple((k, keys.index(k)) for k in INT_KEYS if k in keys)

    def __call__(self, rows: np.ndarray, car: int = 0) -> dict[str, float | int | bool]:
        """Info of car ``car`` from the info rows ``(n_info, n)``."""
        values = rows[:, car].tolist()
        info = self._template.copy()
        info.update(zip(self.keys, values, strict=True))
        for k, j in self._flags:
            info[k] = values[j] != 0.0
        for k, j in self._counts:
            info[k] = int(values[j])
        return info
