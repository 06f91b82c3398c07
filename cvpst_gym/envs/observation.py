"""The observation vector: which physical quantities, their ranges and the scaling to [-1, 1].

Each entry ``x`` with physical range ``[lo, hi]`` is mapped affinely, ``o = 2 (x − lo)/(hi − lo) − 1``,
then clipped to [-1, 1] and cast to float32 (by the compiled step, :mod:`cvpst_gym.envs.kernel`); a
non-finite value is never masked: the step raises ``ValueError`` naming it. The ranges cover
everything the car can do, so clipping only bites at the extremes (deceleration beyond 10 m/s²,
belt torque beyond 1.5 × capacity). With the default car and the Accel task:

=====  ==============================  =====  ======  =======
index  quantity                        unit   min     max
=====  ==============================  =====  ======  =======
0      vehicle speed V                 km/h   0       200
1      acceleration a                  m/s²   −10     10
2      engine speed ωe                 rpm    0       4000
3      variator ratio rc               —      0.5     2.5
4      step-up gear (0 = first)        —      0       1
5      total ratio rtf                 —      0       15.6
6      last throttle                   —      0       1
7      target speed Vt                 km/h   0       200
8      gap to target Vt − V            km/h   −200    200
9      time left                       s      0       30
10     belt torque / capacity          —      −0.5    1.5
11     road grade                      %      −20     20
=====  ==============================  =====  ======  =======

Rows 3–5 and 9 follow the parameters (variator stops, number of step-up gears, the largest total
ratio ``rt(rc_max) · rst1 · rf``, the task's time limit). Internally everything is SI; the units above
are those of the ranges as written.

The drive-cycle task (``task="cycle"``) appends :func:`cycle_entries`: the target previewed 1, 2, 5
and 10 s ahead, the tracking error on a finer scale, and the last brake pedal (rows 12–17). Row 7 is
then the target now, row 8 the gap to it and row 9 the time left in the episode.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from cvpst_gym.envs import metrics as metrics_mod
from cvpst_gym.envs.options import MAX_GRADE, MAX_SPEED
from cvpst_gym.envs.reward import TERMS
from cvpst_gym.powertrain import Powertrain
from cvpst_gym.units import RAD_S_PER_RPM

MAX_ACCEL = 10.0
"""Acceleration range, ±m/s² (a car on dry asphalt manages about ±10 m/s²)."""
MAX_ENGINE_SPEED = 4000.0 * RAD_S_PER_RPM
"""Engine speed range top, rad/s (4000 rpm: the redline plus the overspeed zone)."""


class Entry(NamedTuple):
    """One observation entry: name, SI unit and physical range."""

    name: str
    unit: str
    low: float
    high: float


def table(pt: Powertrain, time_limit: float) -> tuple[Entry, ...]:
    """The observation entries for powertrain ``pt`` and a task ``time_limit`` (s), in order."""
    c = pt.cvpst
    rtf_max = float(pt.transmission_ratio(c.rc_max, 0)) * pt.vehicle.final_drive_ratio
    return (
        Entry("speed", "m/s", 0.0, MAX_SPEED),
        Entry("acceleration", "m/s2", -MAX_ACCEL, MAX_ACCEL),
        Entry("engine_speed", "rad/s", 0.0, MAX_ENGINE_SPEED),
        Entry("variator_ratio", "-", c.rc_min, c.rc_max),
        Entry("step_up_gear", "-", 0.0, float(max(pt.n_gears - 1, 1))),
        Entry("total_ratio", "-", 0.0, rtf_max),
        Entry("throttle", "-", 0.0, 1.0),
        Entry("target_speed", "m/s", 0.0, MAX_SPEED),
        Entry("speed_gap", "m/s", -MAX_SPEED, MAX_SPEED),
        Entry("time_left", "s", 0.0, time_limit),
        Entry("belt_load", "-", -0.5, 1.5),
        Entry("grade", "%", -MAX_GRADE, MAX_GRADE),
    )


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
    """Affine map physical → [-1, 1]: ``o = (x − centre) · inv_half``."""

    centre: np.ndarray
    inv_half: np.ndarray


def scaling(entries: tuple[Entry, ...]) -> Scaling:
    """The affine scaling of a table."""
    lo = np.array([e.low for e in entries])
    hi = np.array([e.high for e in entries])
    return Scaling(0.5 * (lo + hi), 2.0 / (hi - lo))


def unscale(s: Scaling, obs: np.ndarray) -> np.ndarray:
    """Physical values ``(n, n_entries)`` from scaled observations (exact inside the ranges)."""
    return np.asarray(obs, dtype=float) / s.inv_half + s.centre


INFO_KEYS = (
    "speed_kmh", "acceleration", "distance_m", "time_s", "engine_speed_rpm", "engine_torque_nm",
    "engine_power_kw", "throttle", "variator_ratio", "cvpst_ratio", "step_up_gear", "total_ratio",
    "efficiency", "belt_torque_nm", "belt_power_share", "fuel_rate_gs", "fuel_g", "clutch_slipping",
    "constraint_overspeed", "constraint_belt", "constraint_stop", "belt_slip", "target_speed_kmh",
    "target_reached", "engine_work_j", "road_work_j", "transmission_loss_j", "clutch_loss_j",
    "kinetic_energy_j", "kinetic_energy0_j",
    *(f"reward_{k}" for k in TERMS),
    "shift_loss_j", "accessory_work_j", "brake_work_j", "energy_residual_j", "tyre_force_n", "grip_force_n",
    "traction_cut_nm",
)  # fmt: skip
"""Keys of ``info`` (each a float per car; flags 0/1 are bools, gears and cycle indices ints)."""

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
INT_KEYS = ("step_up_gear", "cycle_index")
"""Info keys that are counts or indices."""


def info_views(keys: tuple[str, ...], rows: np.ndarray) -> dict[str, np.ndarray]:
    """``info`` of a batch: one ``(n,)`` array per key, views of ``rows`` (flags and indices converted)."""
    info = {k: rows[j] for j, k in enumerate(keys)}
    for k in BOOL_KEYS:
        info[k] = info[k] != 0.0
    for k in INT_KEYS:
        if k in info:
            info[k] = info[k].astype(np.int64)
    return info


def info_scalars(keys: tuple[str, ...], rows: np.ndarray) -> dict[str, float | int | bool]:
    """``info`` of car 0 as Python scalars (flags bools, indices ints)."""
    column = rows.ravel() if rows.shape[1] == 1 else rows[:, 0]
    info: dict[str, float | int | bool] = dict(zip(keys, column.tolist(), strict=True))
    for k in BOOL_KEYS:
        info[k] = info[k] != 0.0
    for k in INT_KEYS:
        if k in info:
            info[k] = int(info[k])
    return info
