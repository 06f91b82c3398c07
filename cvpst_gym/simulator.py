"""Time-domain acceleration simulator: a schedule drives the powertrain, events are located exactly.

:func:`simulate` integrates :func:`cvpst_gym.integrate.rk4_k` with a fixed step (default 0.1 s)
under the controls of a :class:`~cvpst_gym.schedules.Schedule` (the thesis's schedules, as data).
A schedule's mode also has an *event function* of the state; when it, the target speed or the
launch clutch's lock-up changes sign inside a step, the step is cut back to the root (secant/Illinois
iteration on the RK4 step length, to 1e-9 s), the schedule's transition is applied (gear shift,
stage change) and integration resumes from there. Events are therefore located, not smeared over
a step. The whole loop, with its record of every point, is one compiled call (:func:`simulate_k`).

Times to speed are read from the trajectory by inverting the cubic Hermite interpolant of speed
between the two recorded points that bracket the speed (speed and acceleration known at both),
which keeps the RK4 step's O(h⁴) accuracy.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from cvpst_gym import integrate as itg
from cvpst_gym import schedules as sch
from cvpst_gym.ledger import energy_balance
from cvpst_gym.physics.jit import copy_into, njit
from cvpst_gym.powertrain import (
    N_OUT,
    O_BELT_POWER_SHARE,
    O_BELT_TORQUE,
    O_EFFICIENCY,
    O_ENGINE_SPEED,
    O_ENGINE_TORQUE,
    O_FUEL_RATE,
    O_INPUT_SPEED,
    O_SLIPPING,
    O_THROTTLE,
    O_TOTAL_RATIO,
    O_VARIATOR_RATIO,
    P_CLUTCH_SPEED,
    P_RIGID,
    P_STEP,
    V_RF,
    Powertrain,
    Road,
    gear_ratio_k,
    input_speed_k,
    pack,
)  # fmt: skip
from cvpst_gym.units import KMH_PER_MS

THRESHOLDS_KMH = (20, 40, 60, 80, 100, 120)
"""The speeds of table 6-4, km/h."""


@dataclass
class Trajectory:
    """A recorded run: one array per quantity (SI units), plus the events that happened."""

    time: np.ndarray
    speed: np.ndarray
    acceleration: np.ndarray
    distance: np.ndarray
    engine_speed: np.ndarray
    engine_torque: np.ndarray
    throttle: np.ndarray
    variator_ratio: np.ndarray
    cvpst_ratio: np.ndarray
    gear: np.ndarray
    total_ratio: np.ndarray
    efficiency: np.ndarray
    belt_power_share: np.ndarray
    belt_torque: np.ndarray
    fuel_rate: np.ndarray
    fuel: np.ndarray
    engine_work: np.ndarray
    road_work: np.ndarray
    transmission_loss: np.ndarray
    clutch_loss: np.ndarray
    brake_work: np.ndarray
    shift_loss: np.ndarray
    accessory_work: np.ndarray
    kinetic_energy: np.ndarray
    slipping: np.ndarray
    events: list[tuple[float, str]] = field(default_factory=list)
    meta: dict = field(default_factory=dict)
    lower_heating_value: float = float("nan")
    """The fuel's lower heating value, J/kg (for the fuel energy of the ledger)."""

    COLUMNS = (
        ("time", "s", 1.0),
        ("speed", "km/h", KMH_PER_MS),
        ("acceleration", "m/s2", 1.0),
        ("distance", "m", 1.0),
        ("engine_speed", "rpm", 30.0 / np.pi),
        ("engine_torque", "N.m", 1.0),
        ("throttle", "-", 1.0),
        ("variator_ratio", "-", 1.0),
        ("cvpst_ratio", "-", 1.0),
        ("gear", "-", 1.0),
        ("total_ratio", "-", 1.0),
        ("efficiency", "-", 1.0),
        ("belt_power_share", "-", 1.0),
        ("belt_torque", "N.m", 1.0),
        ("fuel_rate", "g/s", 1000.0),
        ("fuel", "g", 1000.0),
    )

    def time_to_speed(self, speed_ms: float) -> float | None:
        """Time (s) at which the car first reaches ``speed_ms`` (m/s); None if it never does."""
        v = self.speed
        idx = np.nonzero(v >= speed_ms)[0]
        if idx.size == 0:
            return None
        k = int(idx[0])
        if k == 0:
            return float(self.time[0])
        t0, t1 = self.time[k - 1], self.time[k]
        h = t1 - t0
        if h <= 0:
            return float(t1)
        v0, v1, a0, a1 = v[k - 1], v[k], self.acceleration[k - 1], self.acceleration[k]
        # Cubic Hermite V(s), s in [0, 1]; Newton from the linear guess.
        s = np.clip((speed_ms - v0) / max(v1 - v0, 1e-12), 0.0, 1.0)
        for _ in range(20):
            h00, h10 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s
            h01, h11 = -2 * s**3 + 3 * s**2, s**3 - s**2
            f = h00 * v0 + h10 * h * a0 + h01 * v1 + h11 * h * a1 - speed_ms
            d = (6 * s**2 - 6 * s) * v0 + (3 * s**2 - 4 * s + 1) * h * a0
            d += (-6 * s**2 + 6 * s) * v1 + (3 * s**2 - 2 * s) * h * a1
            if abs(d) < 1e-12:
                break
            step = f / d
            s = float(np.clip(s - step, 0.0, 1.0))
            if abs(step) < 1e-13:
                break
        return float(t0 + s * h)

    def times_to_speed(self, speeds_kmh: Iterable[float] = THRESHOLDS_KMH) -> dict[str, float | None]:
        """Times to each speed in km/h, keyed by the speed as a string (None = not reached)."""
        return {f"{s:g}": self.time_to_speed(s / KMH_PER_MS) for s in speeds_kmh}

    def summary(self) -> dict:
        """JSON-able summary: times to speed, final speed, distance, fuel, belt power share."""
        share = self.belt_power_share[np.isfinite(self.belt_power_share)]
        return {
            "times_to_speed_s": self.times_to_speed(),
            "final_speed_kmh": float(self.speed[-1] * KMH_PER_MS),
            "final_time_s": float(self.time[-1]),
            "distance_m": float(self.distance[-1]),
            "fuel_g": float(self.fuel[-1] * 1000.0),
            "max_belt_power_share": float(share.max()) if share.size else None,
            "energy_balance": self.energy_balance(),
            "events": [{"time_s": t, "event": e} for t, e in self.events],
            **self.meta,
        }

    def energy_balance(self) -> dict:
        """The energy ledger from start to end (:func:`cvpst_gym.ledger.energy_balance`)."""
        return energy_balance(
            self.fuel[-1] - self.fuel[0], self.lower_heating_value,
            self.engine_work[-1] - self.engine_work[0],
            kinetic_energy_j=self.kinetic_energy[-1] - self.kinetic_energy[0],
            road_work_j=self.road_work[-1] - self.road_work[0],
            brake_work_j=self.brake_work[-1] - self.brake_work[0],
            transmission_loss_j=self.transmission_loss[-1] - self.transmission_loss[0],
            clutch_loss_j=self.clutch_loss[-1] - self.clutch_loss[0],
            shift_loss_j=self.shift_loss[-1] - self.shift_loss[0],
            accessory_work_j=self.accessory_work[-1] - self.accessory_work[0],
        )  # fmt: skip

    def to_csv(self, path: str | Path) -> None:
        """Write the trajectory as CSV with a unit in every column header."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        cols = [(f"{name} [{unit}]", getattr(self, name) * scale) for name, unit, scale in self.COLUMNS]
        with path.open("w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow([c[0] for c in cols])
            for i in range(self.time.size):
                w.writerow([f"{c[1][i]:.6g}" for c in cols])


RECORD = (
    "time", "speed", "acceleration", "distance", "engine_speed", "engine_torque", "throttle",
    "variator_ratio", "cvpst_ratio", "gear", "total_ratio", "efficiency", "belt_power_share",
    "belt_torque", "fuel_rate", "fuel", "engine_work", "road_work", "transmission_loss",
    "clutch_loss", "brake_work", "shift_loss", "accessory_work", "kinetic_energy", "slipping",
)  # fmt: skip
"""The columns of :func:`simulate_k`'s record: the arrays of :class:`Trajectory`, in order."""
(
    R_TIME, R_SPEED, R_ACCELERATION, R_DISTANCE, R_ENGINE_SPEED, R_ENGINE_TORQUE, R_THROTTLE,
    R_VARIATOR_RATIO, R_CVPST_RATIO, R_GEAR, R_TOTAL_RATIO, R_EFFICIENCY, R_BELT_POWER_SHARE,
    R_BELT_TORQUE, R_FUEL_RATE, R_FUEL, R_ENGINE_WORK, R_ROAD_WORK, R_TRANSMISSION_LOSS,
    R_CLUTCH_LOSS, R_BRAKE_WORK, R_SHIFT_LOSS, R_ACCESSORY_WORK, R_KINETIC_ENERGY, R_SLIPPING,
) = range(len(RECORD))  # fmt: skip
N_RECORD = len(RECORD)

EV_TARGET, EV_CLUTCH_LOCKED, EV_SCHEDULE = range(3)
"""What an entry of :func:`simulate_k`'s event list is: the target speed reached, the launch clutch
locked, a schedule transition (its columns: time, kind, mode after, gear after, gear changed)."""
N_EVENT_COLS = 5
DONE, FULL, STUCK = 0, 1, 2
""":func:`simulate_k`'s status: finished; out of record rows (the caller retries with more); no progress."""
N_G = 3
"""Event functions of the loop: the schedule's, the target speed, the clutch's lock-up."""


@njit
def record_k(
    P: np.ndarray, u: np.ndarray, t: float, y: np.ndarray, gear: int, grade: float, wind: float,
    mass: float, clutch_mode: int, row: np.ndarray, work: np.ndarray,
) -> None:  # fmt: skip
    """One recorded point (columns ``R_*``) of the state ``y`` at ``t`` into ``row``."""
    dy = work[6, : itg.N_STATE]
    out = work[5, :N_OUT]
    itg.derivatives_k(P, y, gear, u, grade, wind, mass, clutch_mode, dy, out)
    cvpst = P[P_STEP] == 0.0
    row[R_TIME] = t
    row[R_SPEED] = y[itg.SPEED]
    row[R_ACCELERATION] = dy[itg.SPEED]
    row[R_DISTANCE] = y[itg.DISTANCE]
    row[R_ENGINE_SPEED] = out[O_ENGINE_SPEED]
    row[R_ENGINE_TORQUE] = out[O_ENGINE_TORQUE]
    row[R_THROTTLE] = out[O_THROTTLE]
    row[R_VARIATOR_RATIO] = out[O_VARIATOR_RATIO]
    row[R_CVPST_RATIO] = out[O_TOTAL_RATIO] / (P[V_RF] * gear_ratio_k(P, gear)) if cvpst else math.nan
    row[R_GEAR] = gear + 1
    row[R_TOTAL_RATIO] = out[O_TOTAL_RATIO]
    row[R_EFFICIENCY] = out[O_EFFICIENCY]
    row[R_BELT_POWER_SHARE] = out[O_BELT_POWER_SHARE] if cvpst else math.nan
    row[R_BELT_TORQUE] = out[O_BELT_TORQUE] if cvpst else math.nan
    row[R_FUEL_RATE] = out[O_FUEL_RATE]
    row[R_FUEL] = y[itg.FUEL]
    row[R_ENGINE_WORK] = y[itg.ENGINE_WORK]
    row[R_ROAD_WORK] = y[itg.ROAD_WORK]
    row[R_TRANSMISSION_LOSS] = y[itg.TRANSMISSION_LOSS]
    row[R_CLUTCH_LOSS] = y[itg.CLUTCH_LOSS]
    row[R_BRAKE_WORK] = y[itg.BRAKE_WORK]
    row[R_SHIFT_LOSS] = y[itg.SHIFT_LOSS]
    row[R_ACCESSORY_WORK] = y[itg.ACCESSORY_WORK]
    speed = y[itg.SPEED]
    row[R_KINETIC_ENERGY] = itg.kinetic_energy_k(P, mass, speed, out[O_INPUT_SPEED], out[O_ENGINE_SPEED])
    row[R_SLIPPING] = out[O_SLIPPING]


@njit
def events_k(
    P: np.ndarray, S: np.ndarray, mode: int, t: float, t_end: float, y: np.ndarray, gear: int,
    target: float, clutch_open: bool, g: np.ndarray,
) -> None:  # fmt: skip
    """The loop's event functions (``N_G``) at ``(t, y)``; one not watched stays at -1."""
    g[0] = sch.event_k(P, S, mode, t, t_end, y, gear)
    g[1] = y[itg.SPEED] - target
    g[2] = -1.0
    if clutch_open:
        g[2] = input_speed_k(P, y[itg.SPEED], y[itg.VARIATOR_RATIO], gear) - P[P_CLUTCH_SPEED]


@njit
def locate_event_k(
    P: np.ndarray, S: np.ndarray, mode: int, t: float, t_end: float, y: np.ndarray, y1: np.ndarray,
    gear: int, h: float, u: np.ndarray, grade: float, wind: float, mass: float, clutch_mode: int,
    target: float, clutch_open: bool, k: int, g_a: float, g_b: float, y_out: np.ndarray,
    work: np.ndarray, tol: float = 1e-9,
) -> float:  # fmt: skip
    """Root in (0, h] of event function ``k``: Illinois-modified regula falsi on the step length.

    ``g_a`` is its value at ``y`` (< 0), ``g_b`` at ``y1``, the end of the RK4 step of ``h`` (≥ 0);
    the root is returned from the ≥ 0 side, its state in ``y_out``.
    """
    g = np.empty(N_G)
    y_c = np.empty(itg.N_STATE)
    a, b = 0.0, h
    ga, gb = g_a, g_b
    copy_into(y_out, y1)
    side = 0
    for _ in range(60):
        c = b - gb * (b - a) / (gb - ga) if gb != ga else 0.5 * (a + b)
        if not (a < c < b):
            c = 0.5 * (a + b)
        itg.rk4_k(P, y, gear, c, u, grade, wind, mass, clutch_mode, y_c, work)
        events_k(P, S, mode, t + c, t_end, y_c, gear, target, clutch_open, g)
        gc = g[k]
        if gc >= 0:
            b, gb = c, gc
            copy_into(y_out, y_c)
            if side == 1:
                ga *= 0.5
            side = 1
        else:
            a, ga = c, gc
            if side == -1:
                gb *= 0.5
            side = -1
        if b - a < tol:
            break
    return b


@njit
def simulate_k(
    P: np.ndarray, S: np.ndarray, y0: np.ndarray, gear0: int, mode0: int, target: float, dt: float,
    t_max: float, grade: float, wind: float, mass: float, rows: np.ndarray, events: np.ndarray,
) -> tuple[int, int, int]:  # fmt: skip
    """Run the schedule ``S`` from ``y0`` (module docstring): (status, recorded rows, events).

    ``rows`` (``(capacity, N_RECORD)``) receives one point per step plus one at every event, and two
    at a transition (before and after it); ``events`` (``(capacity, N_EVENT_COLS)``) the events.
    """
    y = y0.copy()
    y1 = np.empty(itg.N_STATE)
    y_k = np.empty(itg.N_STATE)
    y_best = np.empty(itg.N_STATE)
    g_old = np.empty(N_G)
    g_new = np.empty(N_G)
    u = np.empty(itg.N_U)
    work = np.zeros((itg.W_ROWS, itg.W_COLS))
    gear, mode = gear0, mode0
    t, t_end = 0.0, math.nan
    clutch = P[P_RIGID] == 0.0
    locked = itg.clutch_locks_k(P, y[itg.SPEED], y[itg.VARIATOR_RATIO], gear)
    sch.controls_k(P, S, mode, u)
    n_rows, n_events = 0, 0
    capacity = rows.shape[0]
    record_k(P, u, t, y, gear, grade, wind, mass, int(locked), rows[0], work)
    n_rows = 1
    n_steps = 0
    while t < t_max - 1e-12:
        n_steps += 1
        if n_steps > 100000:
            return STUCK, n_rows, n_events
        if n_rows + 2 > capacity or n_events + 1 > events.shape[0]:
            return FULL, n_rows, n_events
        h = min(dt, t_max - t)
        clutch_mode = int(locked)
        clutch_open = clutch and not locked
        itg.rk4_k(P, y, gear, h, u, grade, wind, mass, clutch_mode, y1, work)
        events_k(P, S, mode, t, t_end, y, gear, target, clutch_open, g_old)
        events_k(P, S, mode, t + h, t_end, y1, gear, target, clutch_open, g_new)
        best_k, best_t = -1, math.inf
        for k in range(N_G):
            if g_old[k] < 0 and g_new[k] >= 0:
                tk = locate_event_k(
                    P, S, mode, t, t_end, y, y1, gear, h, u, grade, wind, mass, clutch_mode, target,
                    clutch_open, k, g_old[k], g_new[k], y_k, work,
                )  # fmt: skip
                if best_k < 0 or tk < best_t:
                    best_k, best_t = k, tk
                    copy_into(y_best, y_k)
        if best_k < 0:
            copy_into(y, y1)
            t = t + h
            record_k(P, u, t, y, gear, grade, wind, mass, clutch_mode, rows[n_rows], work)
            n_rows += 1
            continue
        t = t + best_t
        copy_into(y, y_best)
        record_k(P, u, t, y, gear, grade, wind, mass, clutch_mode, rows[n_rows], work)
        n_rows += 1
        ev = events[n_events]
        ev[0] = t
        n_events += 1
        if best_k == 1:  # target speed reached
            ev[1], ev[2], ev[3], ev[4] = EV_TARGET, mode, gear, 0.0
            break
        if best_k == 2:  # clutch locked: a kink in the dynamics, nothing to switch
            ev[1], ev[2], ev[3], ev[4] = EV_CLUTCH_LOCKED, mode, gear, 0.0
            locked = True
            continue
        ke_before = rows[n_rows - 1, R_KINETIC_ENERGY]
        mode, new_gear, t_end = sch.transition_k(P, S, mode, t, y, gear)
        sch.controls_k(P, S, mode, u)
        if new_gear != gear:
            # An instantaneous shift changes the engine speed at a fixed car speed: the clutch
            # absorbs the rotational energy that changes (book it, so that the ledger closes).
            record_k(P, u, t, y, new_gear, grade, wind, mass, int(locked), rows[n_rows], work)
            y[itg.SHIFT_LOSS] += ke_before - rows[n_rows, R_KINETIC_ENERGY]
        ev[1], ev[2], ev[3], ev[4] = EV_SCHEDULE, mode, new_gear, 1.0 if new_gear != gear else 0.0
        gear = new_gear
        record_k(P, u, t, y, gear, grade, wind, mass, int(locked), rows[n_rows], work)
        n_rows += 1
    return DONE, n_rows, n_events


def simulate(
    pt: Powertrain,
    schedule: sch.Schedule,
    target_speed: float = 120.0 / KMH_PER_MS,
    dt: float = 0.1,
    t_max: float = 60.0,
    initial_speed: float = 0.0,
    road: Road | None = None,
) -> Trajectory:
    """Run ``schedule`` on ``pt`` from ``initial_speed`` until ``target_speed`` (m/s) or ``t_max``.

    Args:
        pt: Powertrain (its ``launch`` decides rigid or clutch launch).
        schedule: The controller (see :mod:`cvpst_gym.schedules`).
        target_speed: Stop when this speed is reached (located exactly), m/s.
        dt: RK4 step, s (default 0.1). Halving it changes the 0–100 km/h time by far less than 0.1 %
            (``tests/test_simulator.py`` shows it).
        t_max: Give up after this time, s.
        initial_speed: Starting speed, m/s.
        road: Road conditions.

    Returns:
        The recorded :class:`Trajectory`, one point per step plus one at every event.
    """
    if not (dt > 0 and np.isfinite(dt)):
        raise ValueError(f"dt must be a positive finite number of seconds, got dt={dt}")
    if not (t_max > 0 and np.isfinite(t_max)):
        raise ValueError(f"t_max must be a positive finite number of seconds, got t_max={t_max}")
    if not (target_speed > initial_speed >= 0):
        raise ValueError(
            "target_speed must exceed initial_speed >= 0, got "
            f"target_speed={target_speed}, initial_speed={initial_speed}"
        )
    mode, g0, rc0 = schedule.start(pt)
    state = itg.DriveState.initial(pt, 1, speed=initial_speed, rc=rc0, gear=g0)
    road = road or Road()
    given = (road.grade_percent, road.wind, road.mass)
    grade, wind, mass = (np.nan if x is None else float(x) for x in given)
    capacity = int(t_max / dt) + 64
    while True:
        rows = np.empty((capacity, N_RECORD))
        events = np.empty((capacity // 4 + 16, N_EVENT_COLS))
        status, n_rows, n_events = simulate_k(
            pack(pt), schedule.spec(pt), np.ascontiguousarray(state.y[:, 0]), g0, mode, float(target_speed),
            float(dt), float(t_max), grade, wind, mass, rows, events,
        )  # fmt: skip
        if status != FULL:
            break
        capacity *= 2
    if status == STUCK:
        raise RuntimeError("simulator did not progress")
    cols = {name: rows[:n_rows, j].copy() for j, name in enumerate(RECORD)}
    cols["slipping"] = cols["slipping"] != 0.0
    return Trajectory(
        **cols,
        events=[_event_name(e) for e in events[:n_events]],
        meta={
            "transmission": pt.transmission,
            "launch": pt.launch,
            "schedule": schedule.name,
            "inertia_model": pt.vehicle.inertia_model,
            "dt_s": dt,
        },
        lower_heating_value=pt.engine.lower_heating_value,
    )


def _event_name(e: np.ndarray) -> tuple[float, str]:
    """(time, name) of one row of :func:`simulate_k`'s event list."""
    kind = int(e[1])
    if kind == EV_TARGET:
        return float(e[0]), "target speed"
    if kind == EV_CLUTCH_LOCKED:
        return float(e[0]), "clutch locked"
    mode = sch.MODE_NAMES[int(e[2])]
    return float(e[0]), mode if e[4] == 0.0 else f"{mode} (gear {int(e[3]) + 1})"
