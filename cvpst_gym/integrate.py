"""Time integration of the powertrain: classical Runge-Kutta with exactly located ratio events.

One integrator for everything: the simulator (continuous-time schedules, event location by
secant iteration) and the environments (zero-order-hold actions, :func:`advance`). Both call
:func:`rk4`, which calls :func:`cvpst_gym.powertrain.evaluate`.

The integrated state is a ``(N_STATE, n_cars)`` float64 array with rows :data:`SPEED`,
:data:`DISTANCE`, :data:`VARIATOR_RATIO`, :data:`FUEL` and five energy accumulators (engine work,
road-load work, transmission loss, clutch slip loss, friction-brake work, all in J) used by the
energy-balance checks.
The discrete gear (step-up gear or step-box gear) is a separate int array.

Accuracy: RK4's error is O(h⁴) wherever the dynamics are smooth. Under a zero-order-hold action
the variator ratio moves linearly in time, so the instant it reaches a stop is known in closed
form: :func:`advance` splits the sub-step there, applies the step-up shift (the ratio reset so
that the total ratio is continuous, thesis eq. 5-13) and integrates the rest. What remains
unresolved inside a sub-step are the kinks of clutch lock-up and of the redline fuel cut.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from cvpst_gym.powertrain import Outputs, Powertrain, Road, evaluate

__all__ = ["Controls", "DriveState", "Outputs", "advance", "derivatives", "rk4", "step_up_shift"]

SPEED, DISTANCE, VARIATOR_RATIO, FUEL, ENGINE_WORK, ROAD_WORK, TRANSMISSION_LOSS, CLUTCH_LOSS = range(8)
BRAKE_WORK = 8
"""Row of the work dissipated by the friction brakes, J."""
N_STATE = 9


class Controls(NamedTuple):
    """Controls applied to the powertrain (arrays, one value per car).

    Attributes:
        rc_rate: Variator ratio rate d rc/dt, 1/s (rate mode).
        throttle: Throttle in [0, 1].
        hold_speed: Engine speed to hold, rad/s; NaN = rate mode. None = all cars in rate mode.
        disengaged: True while a shift interrupts the torque; None = never.
        brake_force: Friction brake force at the tyres, N (≥ 0); None = no brake
            (:func:`cvpst_gym.powertrain.evaluate`).
    """

    rc_rate: np.ndarray | float
    throttle: np.ndarray | float
    hold_speed: np.ndarray | None = None
    disengaged: np.ndarray | None = None
    brake_force: np.ndarray | float | None = None


ControlLaw = Callable[[float, np.ndarray, np.ndarray], Controls]
"""A continuous-time control law ``(t, y, gear) -> Controls``, evaluated at every RK4 stage."""


def derivatives(
    pt: Powertrain,
    y: np.ndarray,
    gear: np.ndarray,
    controls: Controls,
    road: Road | None,
    clutch_locked: np.ndarray | None = None,
) -> tuple[np.ndarray, Outputs]:
    """Time derivative of the integrated state, and the powertrain outputs at ``y``.

    A single car (``y.shape[1] == 1``) is evaluated on Python floats, which is an order of
    magnitude faster than NumPy on one-element arrays; the physics code is the same.
    """
    if y.shape[1] == 1:
        return _derivatives_one(pt, y, gear, controls, road, clutch_locked)
    speed = np.maximum(y[SPEED], 0.0)
    out = evaluate(
        pt,
        speed,
        y[VARIATOR_RATIO],
        gear,
        controls.rc_rate,
        controls.throttle,
        controls.hold_speed,
        road,
        controls.disengaged,
        clutch_locked,
        controls.brake_force,
    )
    accel = np.where((speed <= 0.0) & (out.acceleration < 0.0), 0.0, out.acceleration)
    dy = np.empty_like(y)
    dy[SPEED] = accel
    dy[DISTANCE] = speed
    dy[VARIATOR_RATIO] = out.variator_ratio_rate if pt.transmission == "cvpst" else 0.0
    dy[FUEL] = out.fuel_rate
    dy[ENGINE_WORK] = out.engine_power
    dy[ROAD_WORK] = out.road_load * speed
    dy[TRANSMISSION_LOSS] = out.transmission_loss_power
    dy[CLUTCH_LOSS] = out.clutch_loss_power
    dy[BRAKE_WORK] = out.brake_power
    return dy, out


def _first(x):
    """The single value of a one-car argument, as a Python scalar (None stays None)."""
    if x is None or isinstance(x, (float, int, bool)):
        return x
    return np.asarray(x).reshape(-1)[0].item()


def _derivatives_one(pt, y, gear, controls, road, clutch_locked):
    speed = max(float(y[SPEED, 0]), 0.0)
    if road is not None and any(v is not None for v in (road.grade_percent, road.wind, road.mass)):
        road = Road(_first(road.grade_percent), _first(road.wind), _first(road.mass))
    out = evaluate(
        pt,
        speed,
        float(y[VARIATOR_RATIO, 0]),
        int(np.asarray(gear).reshape(-1)[0]),
        _first(controls.rc_rate),
        _first(controls.throttle),
        _first(controls.hold_speed),
        road,
        _first(controls.disengaged),
        _first(clutch_locked),
        _first(controls.brake_force),
    )
    accel = 0.0 if (speed <= 0.0 and out.acceleration < 0.0) else out.acceleration
    rc_rate = out.variator_ratio_rate if pt.transmission == "cvpst" else 0.0
    dy = np.array(
        [
            [accel], [speed], [rc_rate], [out.fuel_rate], [out.engine_power],
            [out.road_load * speed], [out.transmission_loss_power], [out.clutch_loss_power],
            [out.brake_power],
        ]
    )  # fmt: skip
    return dy, out


def rk4(
    pt: Powertrain,
    y: np.ndarray,
    gear: np.ndarray,
    t: float | np.ndarray,
    h: float | np.ndarray,
    law: ControlLaw,
    road: Road | None = None,
    clutch_locked: np.ndarray | None = None,
) -> np.ndarray:
    """One classical RK4 step of length ``h`` (scalar, or one length per car; 0 leaves a car as is).

    ``clutch_locked`` (per car) is held for the whole step; None lets the powertrain decide from
    the speeds at every stage.
    """
    lk = clutch_locked
    k1, _ = derivatives(pt, y, gear, law(t, y, gear), road, lk)
    y2 = y + 0.5 * h * k1
    k2, _ = derivatives(pt, y2, gear, law(t + 0.5 * h, y2, gear), road, lk)
    y3 = y + 0.5 * h * k2
    k3, _ = derivatives(pt, y3, gear, law(t + 0.5 * h, y3, gear), road, lk)
    y4 = y + h * k3
    k4, _ = derivatives(pt, y4, gear, law(t + h, y4, gear), road, lk)
    out = y + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    out[SPEED] = np.maximum(out[SPEED], 0.0)
    return out


@dataclass(slots=True)
class DriveState:
    """Integrated state of ``n`` cars plus their discrete gear and time since the last shift."""

    y: np.ndarray
    gear: np.ndarray
    time: np.ndarray
    since_shift: np.ndarray
    clutch_locked: np.ndarray

    @classmethod
    def initial(cls, pt: Powertrain, n: int, speed=0.0, rc=None, gear=0) -> DriveState:
        """Cars at ``speed`` (m/s) with variator ratio ``rc`` (default: its maximum) in ``gear``."""
        y = np.zeros((N_STATE, n))
        y[SPEED] = speed
        y[VARIATOR_RATIO] = pt.cvpst.rc_max if rc is None else rc
        if pt.transmission != "cvpst":
            y[VARIATOR_RATIO] = np.nan
        state = cls(y, np.full(n, gear, dtype=np.int64), np.zeros(n), np.full(n, np.inf), np.ones(n, bool))
        state.update_clutch(pt)
        return state

    def copy(self) -> DriveState:
        """A deep copy."""
        return DriveState(
            self.y.copy(), self.gear.copy(), self.time.copy(), self.since_shift.copy(),
            self.clutch_locked.copy(),
        )  # fmt: skip

    def input_speed(self, pt: Powertrain) -> np.ndarray:
        """Speed of the transmission input shaft, rad/s."""
        return input_speed(pt, self.y, self.gear)

    def update_clutch(self, pt: Powertrain) -> None:
        """Lock the launch clutch where the input shaft has reached the launch speed, open it below."""
        if pt.launch == "rigid":
            self.clutch_locked = np.ones_like(self.clutch_locked)
        else:
            self.clutch_locked = self.input_speed(pt) >= pt.clutch_speed


def _constant(rc_rate: np.ndarray, throttle: np.ndarray, brake_force: np.ndarray | None = None) -> ControlLaw:
    controls = Controls(rc_rate, throttle, brake_force=brake_force)
    return lambda t, y, gear: controls


def step_up_shift(pt: Powertrain, state: DriveState, mask: np.ndarray, new_gear: np.ndarray) -> None:
    """Shift the step-up gearbox of the cars in ``mask`` keeping the total ratio (eq. 5-13)."""
    if not np.any(mask):
        return
    c = pt.cvpst
    # Cars outside the mask may be asked for a gear that does not exist (top + 1, -1): keep the
    # index valid for them; their new gear is discarded below.
    new_gear = np.clip(new_gear, 0, pt.n_gears - 1)
    rc = state.y[VARIATOR_RATIO]
    total = pt.transmission_ratio(rc, state.gear) * pt.vehicle.final_drive_ratio
    rc_new = np.clip(pt.variator_ratio_for_total(total, new_gear), c.rc_min, c.rc_max)
    state.y[VARIATOR_RATIO] = np.where(mask, rc_new, rc)
    state.gear = np.where(mask, new_gear, state.gear)
    state.since_shift = np.where(mask, 0.0, state.since_shift)


def _road_subset(road: Road | None, idx: np.ndarray) -> Road | None:
    """The road conditions of the cars ``idx`` (array fields indexed, scalars kept)."""
    if road is None:
        return None

    def pick(x):
        return x[idx] if isinstance(x, np.ndarray) and x.ndim > 0 else x

    return Road(pick(road.grade_percent), pick(road.wind), pick(road.mass))


def input_speed(pt: Powertrain, y: np.ndarray, gear) -> np.ndarray:
    """Kinematic speed of the transmission input shaft, ``rtf V / r`` (eq. 3-5), rad/s, per car."""
    rtf = pt.transmission_ratio(y[VARIATOR_RATIO], gear) * pt.vehicle.final_drive_ratio
    return rtf * np.maximum(y[SPEED], 0.0) / pt.vehicle.wheel_radius


def _locate_lockup(pt, y, gear, t, h, law, road, tol=1e-8, max_iter=12):
    """Per car, the time in (0, h] at which the input shaft reaches the clutch speed (Illinois).

    All cars are slipping at the start (g < 0) and locked-up by ``h`` (g ≥ 0); returns the root
    from the g ≥ 0 side and the state there, integrated with the slipping dynamics.
    """
    w_l = pt.clutch_speed
    slipping = np.zeros(y.shape[1], dtype=bool)
    a = np.zeros(y.shape[1])
    b = np.array(h, dtype=float)
    ga = input_speed(pt, y, gear) - w_l
    yb = rk4(pt, y, gear, t, b, law, road, slipping)
    gb = input_speed(pt, yb, gear) - w_l
    side = np.zeros(y.shape[1], dtype=np.int8)
    for _ in range(max_iter):
        with np.errstate(divide="ignore", invalid="ignore"):
            c = b - gb * (b - a) / (gb - ga)
        c = np.where(np.isfinite(c) & (c > a) & (c < b), c, 0.5 * (a + b))
        yc = rk4(pt, y, gear, t, c, law, road, slipping)
        gc = input_speed(pt, yc, gear) - w_l
        pos = gc >= 0
        ga = np.where(pos & (side == 1), 0.5 * ga, ga)
        gb = np.where(~pos & (side == -1), 0.5 * gb, gb)
        b, gb, yb = np.where(pos, c, b), np.where(pos, gc, gb), np.where(pos, yc, yb)
        a, ga = np.where(pos, a, c), np.where(pos, ga, gc)
        side = np.where(pos, 1, -1).astype(np.int8)
        if np.all(b - a < tol):
            break
    return b, yb


def _subset_law(
    rate: np.ndarray, throttle: np.ndarray, idx: np.ndarray, brake_force: np.ndarray | None = None
) -> ControlLaw:
    r = rate[idx] if rate.ndim else rate
    u = throttle[idx] if throttle.ndim else throttle
    b = None if brake_force is None else brake_force[idx]
    return _constant(r, u, b)


def advance(
    pt: Powertrain,
    state: DriveState,
    rc_rate: np.ndarray,
    throttle: np.ndarray,
    dt: float,
    n_substeps: int = 1,
    road: Road | None = None,
    min_dwell: float = 0.5,
    brake_force: np.ndarray | None = None,
) -> DriveState:
    """Advance every car by ``dt`` under constant (zero-order-hold) ratio rate, throttle and brake.

    Inside each RK4 sub-step two kinds of event are located, so that no step straddles a
    discontinuity:

    * the variator meeting a stop: ``rc`` moves linearly under a constant rate, so the instant is
      computed in closed form. At ``rc_min`` with the ratio still falling, the CVPST's step-up
      gearbox shifts up (first → second) and the ratio is reset so that the total ratio is
      unchanged (eq. 5-13); at ``rc_max`` with the ratio rising it shifts down, provided
      ``min_dwell`` seconds have passed since the last shift (hysteresis against hunting).
      Otherwise the ratio stays at its stop;
    * the launch clutch locking up: the instant the input shaft reaches the clutch speed is found
      by Illinois iteration on the RK4 step length, only for the cars that lock up in that step.

    Args:
        pt: Powertrain.
        state: Current state (modified in place and returned).
        rc_rate: Commanded variator ratio rate, 1/s, per car.
        throttle: Throttle in [0, 1], per car.
        dt: Step length, s.
        n_substeps: RK4 sub-steps per step.
        road: Per-car road conditions.
        min_dwell: Least time between two step-up shifts, s.
        brake_force: Friction brake force per car, N (≥ 0); None = no brake.
    """
    n = state.gear.shape[0]
    rc_rate = np.broadcast_to(np.asarray(rc_rate, dtype=float), (n,))
    throttle = np.broadcast_to(np.asarray(throttle, dtype=float), (n,))
    if brake_force is not None:
        brake_force = np.broadcast_to(np.asarray(brake_force, dtype=float), (n,))
    h = dt / n_substeps
    everyone = np.arange(n)
    for _ in range(n_substeps):
        remaining = np.full(n, h)
        idx = everyone
        for _pass in range(6):  # run to a stop or lock-up, shift, run on: only the cars with time left
            if idx.size == 0:
                break
            full = idx.size == n
            sub = state if full else _take_state(state, idx)
            sub_road = road if full else _road_subset(road, idx)
            rem = remaining[idx]
            brake = None if brake_force is None else brake_force[idx]
            _pass_once(pt, sub, rc_rate[idx], throttle[idx], rem, sub_road, min_dwell, brake)
            if not full:
                _put_state(state, idx, sub)
            remaining[idx] = rem
            idx = idx[rem > 1e-15]
    return state


def _take_state(state: DriveState, idx: np.ndarray) -> DriveState:
    return DriveState(
        state.y[:, idx], state.gear[idx], state.time[idx], state.since_shift[idx], state.clutch_locked[idx]
    )


def _put_state(state: DriveState, idx: np.ndarray, sub: DriveState) -> None:
    state.y[:, idx] = sub.y
    state.gear[idx] = sub.gear
    state.time[idx] = sub.time
    state.since_shift[idx] = sub.since_shift
    state.clutch_locked[idx] = sub.clutch_locked


def _pass_once(
    pt: Powertrain,
    state: DriveState,
    rc_rate: np.ndarray,
    throttle: np.ndarray,
    remaining: np.ndarray,
    road: Road | None,
    min_dwell: float,
    brake_force: np.ndarray | None = None,
) -> None:
    """Integrate every car of ``state`` up to its next event or the end of ``remaining``.

    Then apply the event (stop, step-up shift, clutch lock-up). ``remaining`` is reduced in place.
    """
    n = state.gear.shape[0]
    cvpst = pt.transmission == "cvpst"
    clutch = pt.launch == "clutch"
    c = pt.cvpst
    top = pt.n_gears - 1
    if cvpst:
        rc = state.y[VARIATOR_RATIO]
        at_min = (rc <= c.rc_min + 1e-12) & (rc_rate < 0)
        at_max = (rc >= c.rc_max - 1e-12) & (rc_rate > 0)
        rate = np.where(at_min | at_max, 0.0, rc_rate)
        with np.errstate(divide="ignore", invalid="ignore"):
            t_stop = np.where(
                rate < 0, (c.rc_min - rc) / rate, np.where(rate > 0, (c.rc_max - rc) / rate, np.inf)
            )
    else:
        rate = np.zeros(n)
        t_stop = np.full(n, np.inf)
    run = np.minimum(remaining, np.maximum(t_stop, 0.0))
    stop_hit = t_stop < remaining
    if np.any(run > 0):
        y_new = rk4(
            pt,
            state.y,
            state.gear,
            state.time,
            run,
            _constant(rate, throttle, brake_force),
            road,
            state.clutch_locked,
        )
        if clutch:
            w_l = pt.clutch_speed
            locks = ~state.clutch_locked & (run > 0) & (input_speed(pt, y_new, state.gear) >= w_l)
            if np.any(locks):
                idx = np.nonzero(locks)[0]
                t_lock, y_lock = _locate_lockup(
                    pt, state.y[:, idx], state.gear[idx], state.time[idx], run[idx],
                    _subset_law(rate, throttle, idx, brake_force), _road_subset(road, idx),
                )  # fmt: skip
                y_new[:, idx] = y_lock
                run[idx] = t_lock
                stop_hit[idx] = False
                state.clutch_locked[idx] = True
        state.y = y_new
        if cvpst:
            state.y[VARIATOR_RATIO] = np.where(
                stop_hit, np.where(rate < 0, c.rc_min, c.rc_max), state.y[VARIATOR_RATIO]
            )
        state.time = state.time + run
        state.since_shift = state.since_shift + run
        remaining -= run
    if cvpst:
        rc = state.y[VARIATOR_RATIO]
        dwell_ok = state.since_shift >= min_dwell
        up = (rc <= c.rc_min + 1e-12) & (rc_rate < 0) & (state.gear < top) & dwell_ok
        down = (rc >= c.rc_max - 1e-12) & (rc_rate > 0) & (state.gear > 0) & dwell_ok
        step_up_shift(pt, state, up, state.gear + 1)
        step_up_shift(pt, state, down, state.gear - 1)
    if clutch:  # the clutch opens where the wheels pulled the input shaft below its speed
        w_in = input_speed(pt, state.y, state.gear)
        state.clutch_locked = state.clutch_locked & (w_in >= pt.clutch_speed * (1 - 1e-9))
