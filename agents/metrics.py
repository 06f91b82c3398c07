"""Episode metrics from the env's per-step ``info`` dicts (physical quantities only, SI or named units).

An :class:`EpisodeRecorder` collects the info of the reset and of every step of one episode and
summarises it:

=====================  =====================================================================
key                    meaning
=====================  =====================================================================
time_to_target_s       time at which the speed first reaches the target: the env's located
                       crossing (``info["target_time_s"]``, the root of the RK4 dense output
                       inside the step), else a linear interpolation (NaN if never reached)
success                1 if the target was reached, else 0
fuel_g                 fuel burnt in the episode, g
fuel_l_per_100km       fuel volume per distance, L/100 km (gasoline 0.745 kg/L, Heywood 1988)
engine_efficiency      engine brake work / fuel energy (lower heating value 42.5 MJ/kg)
rms_jerk               RMS of the step-to-step change of acceleration, m/s³
violation_steps        steps over a hard limit: the engine over the redline (overspeed degree > 0)
                       or the belt torque over its capacity (belt slip)
belt_zone_steps        steps with the belt torque in the monitor's warning zone (belt degree > 0:
                       over 90 % of capacity by default), not a violation
stop_steps             steps in which the ratio command pushed the variator into a stop
max_engine_speed_rpm   highest engine speed, inside the steps (``info["engine_speed_max_rpm"]``)
belt_power_share       mean share of the engine power through the belt (steps under power)
=====================  =====================================================================

On a drive cycle (Cycle-v0, whose ``info`` carries the episode metrics of
:func:`cvpst_gym.envs.metrics.cycle_metrics`) :meth:`EpisodeRecorder.summary` gives
:data:`CYCLE_SUMMARY_KEYS` instead: the env's metrics at the episode's last step (fuel economy in
L/100 km and US mpg, tracking RMS, the fraction of time inside the band, engine efficiency, step-up
shifts), with the fuel in g, the distance, and the constraint counts and highest engine speed above,
and where the fuel goes (:data:`PHASE_KEYS`, :func:`fuel_by_phase`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from cvpst_gym.envs.metrics import METRIC_KEYS

GASOLINE_DENSITY = 745.0
"""Gasoline density, g/L (Heywood, *Internal Combustion Engine Fundamentals*, 1988, app. D)."""
LOWER_HEATING_VALUE = 42.5e6
"""Gasoline lower heating value, J/kg (as :class:`cvpst_gym.physics.engine.EngineParams`)."""

TRACE_KEYS = (
    "time_s", "speed_kmh", "acceleration", "engine_speed_rpm", "engine_torque_nm", "variator_ratio",
    "throttle", "step_up_gear", "belt_torque_nm", "belt_power_share", "engine_power_kw", "fuel_g",
    "distance_m", "engine_work_j", "constraint_overspeed", "constraint_belt", "constraint_stop", "belt_slip",
    "target_speed_kmh", "target_reached", "target_time_s", "engine_speed_max_rpm", "step_up_shifts",
    "total_ratio", "tracking_error_kmh", "pedal", "cycle_time_s", *METRIC_KEYS,
)  # fmt: skip
"""Info keys kept per step (the drive-cycle ones only where the env has them)."""

SUMMARY_KEYS = (
    "time_to_target_s", "success", "fuel_g", "fuel_l_per_100km", "engine_efficiency", "rms_jerk",
    "violation_steps", "belt_zone_steps",
    "stop_steps", "max_engine_speed_rpm", "belt_power_share",
)  # fmt: skip
"""Keys of :meth:`EpisodeRecorder.summary` on the reach-speed envs, in table order."""

CYCLE_SUMMARY_KEYS = (
    "fuel_l_per_100km", "fuel_mpg", "tracking_rms_kmh", "time_in_band", "engine_efficiency",
    "shift_count", "fuel_g", "distance_km", "violation_steps", "belt_zone_steps", "stop_steps",
    "max_engine_speed_rpm",
)  # fmt: skip
"""Keys of :meth:`EpisodeRecorder.summary` on a drive cycle, in table order."""

PHASE_KEYS = ("fuel_accel_g", "fuel_cruise_g", "fuel_decel_g", "fuel_stop_g", "closed_throttle_cut")
"""Where a drive cycle's fuel goes (:func:`fuel_by_phase`), also in its summary."""
PHASE_SLOPE = 0.05
"""Trace slope, m/s², beyond which a step is an acceleration or a deceleration of the trace (the
gentlest ramps of the EPA traces, 0.1 mph/s, are 0.045 m/s²)."""


@dataclass
class EpisodeRecorder:
    """Per-step info of one episode (the reset info first, if available).

    Filled step by step (:meth:`add`: one info dict per step, as a callback sees them) or at once
    (:meth:`from_arrays`: one array per quantity, as :func:`agents.runner.run_episodes` records).
    """

    rows: list[dict[str, float]] = field(default_factory=list)
    arrays: dict[str, np.ndarray] = field(default_factory=dict)
    """The episode as one array per quantity (:meth:`from_arrays`); :attr:`rows` is empty then."""

    @classmethod
    def from_arrays(cls, arrays: dict[str, np.ndarray]) -> EpisodeRecorder:
        """An episode as one array per info key, one entry per step (keys beyond TRACE_KEYS dropped).

        Float64 arrays are kept as they are, not copied (:meth:`trace` hands out copies).
        """
        kept = {k: np.asarray(v, dtype=np.float64) for k, v in arrays.items() if k in TRACE_KEYS}
        if len({v.shape for v in kept.values()}) > 1 or any(v.ndim != 1 for v in kept.values()):
            raise ValueError(
                f"arrays must be 1-D and of one length, got shapes {[v.shape for v in kept.values()]}"
            )
        return cls(arrays=kept)

    def add(self, info: dict[str, Any]) -> None:
        """Append one step's info (a scalar env's dict, or one sub-env's slice)."""
        if self.arrays:
            raise ValueError("add() on an episode recorded with from_arrays(); start a new EpisodeRecorder")
        self.rows.append({k: float(info[k]) for k in TRACE_KEYS if k in info})

    @property
    def n_steps(self) -> int:
        """Number of recorded steps (the reset included)."""
        return len(next(iter(self.arrays.values()))) if self.arrays else len(self.rows)

    def trace(self, copy: bool = True) -> dict[str, np.ndarray]:
        """The recorded quantities as arrays, one entry per recorded step (NaN where a key is missing).

        ``copy=False`` hands out the recorder's own arrays (to read, not to write).
        """
        if self.arrays:
            n, own = self.n_steps, self.arrays
            return {
                k: (own[k].copy() if copy else own[k]) if k in own else np.full(n, np.nan) for k in TRACE_KEYS
            }
        return {k: np.array([r.get(k, np.nan) for r in self.rows]) for k in TRACE_KEYS}

    @property
    def is_cycle(self) -> bool:
        """True if the episode is a drive cycle (its info carries the cycle metrics)."""
        if self.arrays:
            return self.n_steps > 0 and "outside_band_frac" in self.arrays
        return bool(self.rows) and "outside_band_frac" in self.rows[-1]

    def summary(self) -> dict[str, float]:
        """The metrics of the module docstring (:data:`CYCLE_SUMMARY_KEYS` on a drive cycle)."""
        tr = self.trace(copy=False)  # the summaries only read
        return summarize_cycle(tr) if self.is_cycle else summarize(tr)


def time_to_target(time: np.ndarray, speed: np.ndarray, target: float) -> float:
    """First time ``speed`` reaches ``target`` (same units), linear inside the crossing step; NaN if never."""
    idx = np.flatnonzero(speed >= target)
    if idx.size == 0:
        return float("nan")
    k = int(idx[0])
    if k == 0:
        return float(time[0])
    v0, v1 = speed[k - 1], speed[k]
    s = (target - v0) / max(v1 - v0, 1e-12)
    return float(time[k - 1] + s * (time[k] - time[k - 1]))


def summarize(tr: dict[str, np.ndarray]) -> dict[str, float]:
    """Episode metrics (module docstring) from a :meth:`EpisodeRecorder.trace`."""
    t = tr["time_s"]
    target = float(tr["target_speed_kmh"][-1])
    ttt = time_to_target(t, tr["speed_kmh"], target)
    located = tr["target_time_s"][tr["target_time_s"] > 0.0]
    if located.size and np.isfinite(ttt):
        ttt = float(located[0])
    fuel = float(tr["fuel_g"][-1] - tr["fuel_g"][0])
    dist = float(tr["distance_m"][-1] - tr["distance_m"][0])
    work = float(tr["engine_work_j"][-1] - tr["engine_work_j"][0])
    dt = np.diff(t)
    jerk = np.diff(tr["acceleration"]) / np.where(dt > 0, dt, np.nan)
    jerk = jerk[np.isfinite(jerk)]
    violated = (tr["constraint_overspeed"] > 0) | (tr["belt_slip"] > 0)
    powered = tr["engine_power_kw"] > 0
    share = tr["belt_power_share"][powered]
    share = share[np.isfinite(share)]
    return {
        "time_to_target_s": ttt,
        "success": float(np.isfinite(ttt)),
        "fuel_g": fuel,
        "fuel_l_per_100km": fuel / GASOLINE_DENSITY / (dist / 1e5) if dist > 0 else float("nan"),
        "engine_efficiency": work / (fuel * 1e-3 * LOWER_HEATING_VALUE) if fuel > 0 else float("nan"),
        "rms_jerk": float(np.sqrt(np.mean(jerk**2))) if jerk.size else 0.0,
        "violation_steps": float(np.count_nonzero(violated[1:])),
        "belt_zone_steps": float(np.count_nonzero(tr["constraint_belt"][1:] > 0)),
        "stop_steps": float(np.count_nonzero(tr["constraint_stop"][1:] > 0)),
        "max_engine_speed_rpm": float(np.nanmax(np.fmax(tr["engine_speed_rpm"], tr["engine_speed_max_rpm"]))),
        "belt_power_share": float(share.mean()) if share.size else float("nan"),
    }


def closed_throttle_steps(tr: dict[str, np.ndarray]) -> np.ndarray:
    """Mask of the steps (rows ``1 …`` of the trace) that end with the throttle closed on a moving car.

    The steps whose fuel cut :func:`fuel_by_phase` and :mod:`agents.fuel_cut` count.
    """
    return (tr["throttle"][1:] <= 0.0) & (tr["speed_kmh"][1:] > 0.0)


def fuel_by_phase(tr: dict[str, np.ndarray]) -> dict[str, float]:
    """The fuel of a drive-cycle episode split by what its trace does in each step, and the fuel cut.

    Each step (row ``k`` of the trace against row ``k − 1``; row 0 is the reset) is *stop* if the
    trace is at rest at both ends, else *accel*/*decel* if the trace's slope over it exceeds
    ±:data:`PHASE_SLOPE`, else *cruise*; the four fuels sum to the episode's. ``closed_throttle_cut``
    is the share of the steps with the throttle closed and the car moving at their end in which no
    fuel was burnt: the engine's overrun fuel cut, which an engine dropped to idle speed does not get
    (NaN if there is no such step).
    """
    fuel = np.diff(tr["fuel_g"])
    target = tr["target_speed_kmh"] / 3.6
    dt = np.diff(tr["time_s"])
    slope = np.diff(target) / np.where(dt > 0, dt, np.nan)
    stop = (target[1:] <= 0.0) & (target[:-1] <= 0.0)
    accel = ~stop & (slope > PHASE_SLOPE)
    decel = ~stop & (slope < -PHASE_SLOPE)
    cruise = ~(stop | accel | decel)
    closed = closed_throttle_steps(tr)
    return {
        "fuel_accel_g": float(fuel[accel].sum()),
        "fuel_cruise_g": float(fuel[cruise].sum()),
        "fuel_decel_g": float(fuel[decel].sum()),
        "fuel_stop_g": float(fuel[stop].sum()),
        "closed_throttle_cut": float(np.mean(fuel[closed] <= 0.0)) if closed.any() else float("nan"),
    }


def summarize_cycle(tr: dict[str, np.ndarray]) -> dict[str, float]:
    """Drive-cycle episode metrics (module docstring) from a :meth:`EpisodeRecorder.trace`.

    The fuel economy, tracking, band, efficiency and shift numbers are the env's own
    (:func:`cvpst_gym.envs.metrics.cycle_metrics` in the last step's ``info``), not recomputed.
    """
    base = summarize(tr)
    last = {k: float(tr[k][-1]) for k in METRIC_KEYS}
    return {
        "fuel_l_per_100km": last["fuel_l_per_100km"],
        "fuel_mpg": last["fuel_mpg"],
        "tracking_rms_kmh": last["tracking_rms_kmh"],
        "time_in_band": 1.0 - last["outside_band_frac"],
        "engine_efficiency": last["engine_efficiency"],
        "shift_count": last["shift_count"],
        "fuel_g": base["fuel_g"],
        "distance_km": float(tr["distance_m"][-1] - tr["distance_m"][0]) / 1000.0,
        "violation_steps": base["violation_steps"],
        "belt_zone_steps": base["belt_zone_steps"],
        "stop_steps": base["stop_steps"],
        "max_engine_speed_rpm": base["max_engine_speed_rpm"],
        **fuel_by_phase(tr),
    }
