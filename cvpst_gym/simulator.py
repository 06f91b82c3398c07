"""Time-domain acceleration simulator: a schedule drives the powertrain, events are located exactly.

:func:`simulate` integrates :func:`cvpst_gym.integrate.rk4` with a fixed step (default 0.1 s)
under the controls supplied by a :class:`Schedule` (the thesis's schedules live
in :mod:`cvpst_gym.schedules`). A schedule also names *event functions* of the state; when one of
them changes sign inside a step the step is cut back to the root (secant/Illinois iteration on
the RK4 step length, to 1e-9 s), the schedule's transition is applied (gear shift, stage change)
and integration resumes from there. Events are therefore located, not smeared over a step.

Times to speed are read from the trajectory by inverting the cubic Hermite interpolant of speed
between the two recorded points that bracket the speed (speed and acceleration known at both),
which keeps the RK4 step's O(h⁴) accuracy.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass, field
from pathlib import Path
from typing import Protocol

import numpy as np

from cvpst_gym import integrate as itg
from cvpst_gym.ledger import energy_balance
from cvpst_gym.powertrain import Powertrain, Road
from cvpst_gym.units import KMH_PER_MS

THRESHOLDS_KMH = (20, 40, 60, 80, 100, 120)
"""The speeds of table 6-4, km/h."""


class Schedule(Protocol):
    """A controller for the simulator: modes, a control law per mode, and mode transitions."""

    name: str

    def start(self, pt: Powertrain) -> tuple[str, int, float]:
        """Initial (mode, gear, variator ratio)."""
        ...

    def law(self, pt: Powertrain, mode: str) -> itg.Controls:
        """The controls in ``mode`` (:class:`~cvpst_gym.integrate.Controls`)."""
        ...

    def events(self, pt: Powertrain, mode: str, t: float, y: np.ndarray, gear: int) -> np.ndarray:
        """Event functions; an event fires when one goes from negative to ≥ 0."""
        ...

    def transition(
        self, pt: Powertrain, mode: str, event: int, t: float, y: np.ndarray, gear: int
    ) -> tuple[str, int, np.ndarray]:
        """New (mode, gear, state) after event ``event`` fired."""
        ...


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

    def times_to_speed(self, speeds_kmh=THRESHOLDS_KMH) -> dict[str, float | None]:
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


def _record(pt: Powertrain, law: itg.Controls, t, y, gear, road, locked) -> dict:
    dy, out = itg.derivatives(pt, y, gear, law, road, locked)
    accel = dy[itg.SPEED]
    return {
        "time": t,
        "speed": y[itg.SPEED, 0],
        "acceleration": accel[0],
        "distance": y[itg.DISTANCE, 0],
        "engine_speed": out.engine_speed[0],
        "engine_torque": out.engine_torque[0],
        "throttle": out.throttle[0],
        "variator_ratio": out.variator_ratio[0],
        "cvpst_ratio": out.total_ratio[0] / (pt.vehicle.final_drive_ratio * pt.gear_ratio(gear[0]))
        if pt.transmission == "cvpst"
        else np.nan,
        "gear": gear[0] + 1,
        "total_ratio": out.total_ratio[0],
        "efficiency": out.efficiency[0],
        "belt_power_share": out.belt_power_share[0] if pt.transmission == "cvpst" else np.nan,
        "belt_torque": out.belt_torque[0] if pt.transmission == "cvpst" else np.nan,
        "fuel_rate": out.fuel_rate[0],
        "fuel": y[itg.FUEL, 0],
        "engine_work": y[itg.ENGINE_WORK, 0],
        "road_work": y[itg.ROAD_WORK, 0],
        "transmission_loss": y[itg.TRANSMISSION_LOSS, 0],
        "clutch_loss": y[itg.CLUTCH_LOSS, 0],
        "brake_work": y[itg.BRAKE_WORK, 0],
        "shift_loss": y[itg.SHIFT_LOSS, 0],
        "accessory_work": y[itg.ACCESSORY_WORK, 0],
        "kinetic_energy": kinetic_energy(pt, y[itg.SPEED, 0], out, road),
        "slipping": out.slipping[0],
        "_rc_out": out.variator_ratio[0],
    }


def kinetic_energy(pt: Powertrain, speed: float, out: itg.Outputs, road: Road | None) -> float:
    """Kinetic energy of car and rotating parts at one recorded point, J."""
    mass = np.nan if road is None or road.mass is None else float(road.mass)
    p = pt.packed
    return float(itg.kinetic_energy_k(p, mass, speed, float(out.input_speed[0]), float(out.engine_speed[0])))


def _locate(pt, y, gear, t, h, law, road, locked, g_fun, k, tol=1e-9):
    """Root of event function ``k`` in (0, h]: Illinois-modified regula falsi on the step length."""
    a, b = 0.0, h
    ga = g_fun(t, y, gear)[k]
    yb = itg.rk4(pt, y, gear, b, law, road, locked)
    gb = g_fun(t + b, yb, gear)[k]
    side = 0
    yc = yb
    for _ in range(60):
        c = b - gb * (b - a) / (gb - ga) if gb != ga else 0.5 * (a + b)
        if not (a < c < b):
            c = 0.5 * (a + b)
        yc = itg.rk4(pt, y, gear, c, law, road, locked)
        gc = g_fun(t + c, yc, gear)[k]
        if gc >= 0:
            b, gb, yb = c, gc, yc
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
    return b, yb


def simulate(
    pt: Powertrain,
    schedule: Schedule,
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
    if not (target_speed > initial_speed >= 0):
        raise ValueError(
            "target_speed must exceed initial_speed >= 0, got "
            f"target_speed={target_speed}, initial_speed={initial_speed}"
        )
    mode, g0, rc0 = schedule.start(pt)
    state = itg.DriveState.initial(pt, 1, speed=initial_speed, rc=rc0, gear=g0)
    y, gear = state.y, state.gear
    t = 0.0
    rows = []
    events: list[tuple[float, str]] = []
    law = schedule.law(pt, mode)

    clutch = pt.launch == "clutch"
    locked = state.clutch_locked

    def g_fun(tt, yy, gg):
        ev = schedule.events(pt, mode, tt, yy, int(gg[0]))
        extra = [yy[itg.SPEED, 0] - target_speed]
        if clutch and not locked[0]:  # lock-up: wheels bring the input shaft to the held speed
            extra.append(float(itg.input_speed(pt, yy[:, 0], int(gg[0]))) - pt.clutch_speed)
        return np.append(ev, extra)

    rows.append(_record(pt, law, t, y, gear, road, locked))
    n_guard = 0
    while t < t_max - 1e-12:
        n_guard += 1
        if n_guard > 100000:
            raise RuntimeError("simulator did not progress")
        h = min(dt, t_max - t)
        y1 = itg.rk4(pt, y, gear, h, law, road, locked)
        g_old = g_fun(t, y, gear)
        g_new = g_fun(t + h, y1, gear)
        fired = np.nonzero((g_old < 0) & (g_new >= 0))[0]
        if fired.size == 0:
            y, t = y1, t + h
            rows.append(_record(pt, law, t, y, gear, road, locked))
            continue
        best = None
        for k in fired:
            tk, yk = _locate(pt, y, gear, t, h, law, road, locked, g_fun, int(k))
            if best is None or tk < best[0]:
                best = (tk, yk, int(k))
        tk, y, k = best
        t = t + tk
        rows.append(_record(pt, law, t, y, gear, road, locked))
        n_schedule = len(g_old) - (2 if clutch and not locked[0] else 1)
        if k == n_schedule:  # target speed reached
            events.append((t, "target speed"))
            break
        if k == n_schedule + 1:  # clutch locked: a kink in the dynamics, nothing to switch
            events.append((t, "clutch locked"))
            locked = np.ones(1, dtype=bool)
            continue
        ke_before = rows[-1]["kinetic_energy"]
        mode, g_new_gear, y = schedule.transition(pt, mode, k, t, y, int(gear[0]))
        if g_new_gear != gear[0]:
            # An instantaneous shift changes the engine speed at a fixed car speed: the clutch
            # absorbs the rotational energy that changes (book it, so that the ledger closes).
            _, out_new = itg.derivatives(pt, y, np.array([g_new_gear]), schedule.law(pt, mode), road, locked)
            y = y.copy()
            y[itg.SHIFT_LOSS, 0] += ke_before - kinetic_energy(pt, y[itg.SPEED, 0], out_new, road)
        events.append((t, f"{mode}" if g_new_gear == gear[0] else f"{mode} (gear {g_new_gear + 1})"))
        gear = np.array([g_new_gear], dtype=np.int64)
        law = schedule.law(pt, mode)
        rows.append(_record(pt, law, t, y, gear, road, locked))

    cols = {k: np.array([r[k] for r in rows], dtype=float) for k in rows[0] if not k.startswith("_")}
    cols["slipping"] = cols["slipping"].astype(bool)
    return Trajectory(
        **cols,
        events=events,
        meta={
            "transmission": pt.transmission,
            "launch": pt.launch,
            "schedule": schedule.name,
            "inertia_model": pt.vehicle.inertia_model,
            "dt_s": dt,
        },
        lower_heating_value=pt.engine.lower_heating_value,
    )
