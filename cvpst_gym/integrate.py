"""Time integration of the powertrain: classical Runge-Kutta with exactly located ratio events.

One integrator for everything: the simulator (the thesis's schedules, event location by secant
iteration) and the environments (zero-order-hold actions, :func:`advance_car_k`, which the env
step of :mod:`cvpst_gym.envs.kernel` calls per car). Both run the compiled per-car kernels of
this module (:func:`rk4_k`, :func:`advance_car_k`), which call :func:`cvpst_gym.powertrain.evaluate_k`.
Each car has its own events and its own convergence test, so a car's trajectory does not depend
on the batch it is in.

The integrated state is a ``(N_STATE, n_cars)`` float64 array with rows :data:`SPEED`,
:data:`DISTANCE`, :data:`VARIATOR_RATIO`, :data:`FUEL` and five energy accumulators (engine work,
road-load work, transmission loss, clutch slip loss, friction-brake work, all in J) used by the
energy-balance checks.
The discrete gear (step-up gear or step-box gear) is a separate int array.

Accuracy: RK4's error is O(h⁴) wherever the dynamics are smooth. Under a zero-order-hold action
the variator ratio moves linearly in time, so the instant it reaches a stop is known in closed
form: :func:`advance_car_k` splits the sub-step there, applies the step-up shift (the ratio reset so
that the total ratio is continuous, thesis eq. 5-13) and integrates the rest. What remains
unresolved inside a sub-step is the kink of the redline fuel cut.

Controls are data, not callbacks (:class:`Controls`): a ratio rate, a throttle, an engine speed to
hold, a torque interruption, a brake force, and optionally a straight torque line ``Te(N)`` that the
throttle follows at every RK4 stage (the thesis's best-fuel-economy schedules).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import numpy.typing as npt

from cvpst_gym.physics.cvpst import C_RC_MAX, C_RC_MIN
from cvpst_gym.physics.engine import E_INERTIA, friction_torque_k, wot_torque_k
from cvpst_gym.physics.gearbox import GearIndex
from cvpst_gym.physics.jit import njit, njit_inline
from cvpst_gym.physics.vehicle import V_IT, V_IW, V_RADIUS, total_mass_k
from cvpst_gym.powertrain import (
    CLUTCH_LOCKED,
    CLUTCH_SLIPPING,
    N_OUT,
    O_ACCESSORY_POWER,
    O_BRAKE_POWER,
    O_CLUTCH_LOSS,
    O_ENGINE_POWER,
    O_FUEL_RATE,
    O_ROAD_LOAD,
    O_TRANSMISSION_LOSS,
    O_VARIATOR_RATIO_RATE,
    P_CLUTCH_SPEED,
    P_N_GEARS,
    P_RIGID,
    P_STEP,
    V_RF,
    Outputs,
    Powertrain,
    Road,
    evaluate_k,
    input_speed_k,
    pack,
    transmission_ratio_k,
    variator_ratio_for_total_k,
)  # fmt: skip
from cvpst_gym.units import RAD_S_PER_RPM

__all__ = ["Controls", "DriveState", "Outputs", "advance_car_k", "derivatives", "rk4", "step_up_shift"]

SPEED, DISTANCE, VARIATOR_RATIO, FUEL, ENGINE_WORK, ROAD_WORK, TRANSMISSION_LOSS, CLUTCH_LOSS = range(8)
BRAKE_WORK = 8
"""Row of the work dissipated by the friction brakes, J."""
SHIFT_LOSS, ACCESSORY_WORK = 9, 10
"""Rows of the energy lost at gear shifts and taken by the accessories, J."""
N_STATE = 11
STATE_NAMES = (
    "speed", "distance", "variator_ratio", "fuel", "engine_work", "road_work", "transmission_loss",
    "clutch_loss", "brake_work", "shift_loss", "accessory_work",
)  # fmt: skip
"""Names of the state rows, for error messages."""

# Layout of a control row (:class:`Controls` as the kernels read it).
U_RATE, U_THROTTLE, U_HOLD, U_DISENGAGED, U_BRAKE, U_LINE_C, U_LINE_TOP, U_LINE_RPM = range(8)
N_U = 8


class Controls(NamedTuple):
    """Controls applied to the powertrain (floats or arrays, one value per car).

    Attributes:
        rc_rate: Variator ratio rate d rc/dt, 1/s (rate mode).
        throttle: Throttle in [0, 1] (ignored where ``torque_line`` is given).
        hold_speed: Engine speed to hold, rad/s; NaN = rate mode. None = all cars in rate mode.
        disengaged: True while a shift interrupts the torque; None = never.
        brake_force: Friction brake force at the tyres, N (≥ 0); None = no brake
            (:func:`cvpst_gym.powertrain.evaluate`).
        torque_line: ``(c, top, top_rpm)``: at every instant the throttle puts the engine on the
            straight torque line ``Te = min(c + (top − c) N / top_rpm, top)`` (N·m, N in rpm);
            None = the fixed ``throttle``.
    """

    rc_rate: np.ndarray | float
    throttle: np.ndarray | float
    hold_speed: np.ndarray | float | None = None
    disengaged: np.ndarray | bool | None = None
    brake_force: np.ndarray | float | None = None
    torque_line: tuple[float, float, float] | None = None


def _control_rows(controls: Controls, n: int) -> np.ndarray:
    """The controls as an ``(n, N_U)`` float array (layout ``U_*``)."""
    u = np.empty((n, N_U))
    u[:, U_RATE] = controls.rc_rate
    u[:, U_THROTTLE] = controls.throttle
    u[:, U_HOLD] = np.nan if controls.hold_speed is None else controls.hold_speed
    u[:, U_DISENGAGED] = 0.0 if controls.disengaged is None else np.asarray(controls.disengaged, dtype=float)
    u[:, U_BRAKE] = 0.0 if controls.brake_force is None else controls.brake_force
    line = (np.nan, np.nan, np.nan) if controls.torque_line is None else controls.torque_line
    u[:, U_LINE_C], u[:, U_LINE_TOP], u[:, U_LINE_RPM] = line
    return u


def _road_rows(road: Road | None, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Grade, wind and mass per car (NaN = the vehicle's)."""
    road = road or Road()
    cols = []
    for x in (road.grade_percent, road.wind, road.mass):
        c = np.empty(n)
        c[:] = np.nan if x is None else x
        cols.append(c)
    return cols[0], cols[1], cols[2]


# ---------------------------------------------------------------------------------------------
# Kernels (one car)
# ---------------------------------------------------------------------------------------------


@njit_inline
def throttle_for_torque_k(pe: np.ndarray, engine_speed: float, torque: float) -> float:
    """Throttle in [0, 1] that makes the engine deliver ``torque`` (N·m) at ``engine_speed`` (rad/s)."""
    tf = friction_torque_k(pe, engine_speed)
    wot = wot_torque_k(pe, engine_speed)
    return min(max((torque + tf) / max(wot + tf, 1e-9), 0.0), 1.0)


@njit_inline
def line_torque_k(c: float, top: float, top_rpm: float, engine_speed: float) -> float:
    """The straight torque line ``min(c + (top − c) N / top_rpm, top)``, N·m, N in rpm (thesis 6.2.2)."""
    n = engine_speed / RAD_S_PER_RPM
    return min(c + (top - c) * n / top_rpm, top)


@njit_inline
def shaft_speed_k(P: np.ndarray, y: np.ndarray, gear: int) -> float:
    """Kinematic speed of the transmission input shaft of state ``y``, ``rtf V / r``, rad/s."""
    return input_speed_k(P, y[SPEED], y[VARIATOR_RATIO], gear)


@njit_inline
def engine_speed_k(P: np.ndarray, y: np.ndarray, gear: int) -> float:
    """Kinematic engine speed of state ``y``: the input shaft's, or the clutch's held speed if higher."""
    w = shaft_speed_k(P, y, gear)
    if P[P_RIGID] == 0.0:
        w = max(w, P[P_CLUTCH_SPEED])
    return w


@njit_inline
def line_throttle_k(P: np.ndarray, y: np.ndarray, gear: int, c: float, top: float, top_rpm: float) -> float:
    """Throttle that puts the engine of state ``y`` on a straight torque line (:func:`line_torque_k`)."""
    w = engine_speed_k(P, y, gear)
    return throttle_for_torque_k(P, w, line_torque_k(c, top, top_rpm, w))


@njit
def derivatives_k(
    P: np.ndarray,
    y: np.ndarray,
    gear: int,
    u: np.ndarray,
    grade: float,
    wind: float,
    mass: float,
    clutch_mode: int,
    dy: np.ndarray,
    out: np.ndarray,
) -> None:
    """Time derivative of the state ``y`` of one car into ``dy``; powertrain outputs into ``out``."""
    speed = max(y[SPEED], 0.0)
    throttle = u[U_THROTTLE]
    if not math.isnan(u[U_LINE_C]):
        throttle = line_throttle_k(P, y, gear, u[U_LINE_C], u[U_LINE_TOP], u[U_LINE_RPM])
    accel = evaluate_k(
        P, speed, y[VARIATOR_RATIO], gear, u[U_RATE], throttle, u[U_HOLD], grade, wind, mass,
        u[U_DISENGAGED] != 0.0, clutch_mode, u[U_BRAKE], out,
    )  # fmt: skip
    if speed <= 0.0 and accel < 0.0:
        accel = 0.0
    dy[SPEED] = accel
    dy[DISTANCE] = speed
    dy[VARIATOR_RATIO] = out[O_VARIATOR_RATIO_RATE] if P[P_STEP] == 0.0 else 0.0
    dy[FUEL] = out[O_FUEL_RATE]
    dy[ENGINE_WORK] = out[O_ENGINE_POWER]
    dy[ROAD_WORK] = out[O_ROAD_LOAD] * speed
    dy[TRANSMISSION_LOSS] = out[O_TRANSMISSION_LOSS]
    dy[CLUTCH_LOSS] = out[O_CLUTCH_LOSS]
    dy[BRAKE_WORK] = out[O_BRAKE_POWER]
    dy[SHIFT_LOSS] = 0.0
    dy[ACCESSORY_WORK] = out[O_ACCESSORY_POWER]


@njit
def rk4_k(
    P: np.ndarray,
    y: np.ndarray,
    gear: int,
    h: float,
    u: np.ndarray,
    grade: float,
    wind: float,
    mass: float,
    clutch_mode: int,
    y_out: np.ndarray,
    work: np.ndarray,
) -> None:
    """One classical RK4 step of length ``h`` from ``y`` into ``y_out`` (``work``: scratch space).

    The four stages are one loop around one :func:`derivatives_k`, so the powertrain is compiled
    into this function once.
    """
    yt = work[4, :N_STATE]
    out = work[5, :N_OUT]
    for stage in range(4):
        if stage == 0:
            for j in range(N_STATE):
                yt[j] = y[j]
        else:
            k_prev = work[stage - 1]
            hs = h if stage == 3 else 0.5 * h
            for j in range(N_STATE):
                yt[j] = y[j] + hs * k_prev[j]
        derivatives_k(P, yt, gear, u, grade, wind, mass, clutch_mode, work[stage, :N_STATE], out)
    k1, k2, k3, k4 = work[0], work[1], work[2], work[3]
    for j in range(N_STATE):
        y_out[j] = y[j] + (h / 6.0) * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j])
    y_out[SPEED] = max(y_out[SPEED], 0.0)


W_ROWS, W_COLS = 9, max(N_STATE, N_OUT, N_U)
"""Scratch space of one car's step (``work``, ``W_ROWS × W_COLS``): rows 0–3 the RK4 slopes, 4 a stage state,
5 the outputs, 6 and 7 trial states, 8 the control row."""


@njit
def locate_lockup_k(
    P: np.ndarray,
    y: np.ndarray,
    gear: int,
    h: float,
    u: np.ndarray,
    grade: float,
    wind: float,
    mass: float,
    mode: int,
    y_lock: np.ndarray,
    y_try: np.ndarray,
    work: np.ndarray,
    sign: float = 1.0,
    tol: float = 1e-8,
    max_iter: int = 12,
) -> float:
    """The time in (0, h] at which the input shaft reaches the clutch speed (Illinois), and the state there.

    ``sign`` 1: the clutch slips at the start and the shaft has come up to the clutch speed by
    ``h`` (lock-up); −1: it is locked at the start and the wheels have pulled the shaft below by
    ``h`` (it opens). The root is returned from the far side, the state (integrated in the
    starting mode ``mode``) in ``y_lock``. The iteration stops on this car's own bracket, so the
    answer does not depend on any other car. ``mode`` is a variable, so that Numba compiles
    :func:`rk4_k` once, not per literal.
    """
    w_l = P[P_CLUTCH_SPEED]
    a = 0.0
    b = h
    ga = sign * (shaft_speed_k(P, y, gear) - w_l)
    rk4_k(P, y, gear, b, u, grade, wind, mass, mode, y_lock, work)
    gb = sign * (shaft_speed_k(P, y_lock, gear) - w_l)
    side = 0
    for _ in range(max_iter):
        den = gb - ga
        c = b - gb * (b - a) / den if den != 0.0 else 0.5 * (a + b)
        if not (math.isfinite(c) and a < c < b):
            c = 0.5 * (a + b)
        rk4_k(P, y, gear, c, u, grade, wind, mass, mode, y_try, work)
        gc = sign * (shaft_speed_k(P, y_try, gear) - w_l)
        if gc >= 0.0:
            if side == 1:
                ga = 0.5 * ga
            b, gb = c, gc
            y_lock[:] = y_try
            side = 1
        else:
            if side == -1:
                gb = 0.5 * gb
            a, ga = c, gc
            side = -1
        if b - a < tol:
            break
    return b


@njit_inline
def kinetic_energy_k(
    P: np.ndarray, mass: float, speed: float, input_speed: float, engine_speed: float
) -> float:
    """``½ M V² + ½ I_w (V/r)² + ½ It ω_in² + ½ Ie ωe²``, J (``mass`` NaN = the vehicle's).

    The kinetic energy the ledger books (:mod:`cvpst_gym.ledger`); exact for the ``inertias``
    model, whose equation of motion it is the energy of (physics/vehicle.py docstring).
    """
    v = max(speed, 0.0)
    w_wheel = v / P[V_RADIUS]
    m = total_mass_k(P, mass)
    return 0.5 * (
        m * v * v + P[V_IW] * w_wheel**2 + P[V_IT] * input_speed**2 + P[E_INERTIA] * engine_speed**2
    )


@njit_inline
def clutch_locks_k(P: np.ndarray, speed: float, rc: float, gear: int) -> bool:
    """Whether the launch clutch is locked: always for a rigid launch, else from the launch speed on."""
    return P[P_RIGID] != 0.0 or input_speed_k(P, speed, rc, gear) >= P[P_CLUTCH_SPEED]


@njit_inline
def held_rate_k(P: np.ndarray, rc: float, rc_rate: float) -> float:
    """The ratio rate the variator follows: 0 while it sits at a stop and is pushed into it."""
    at_min = rc <= P[C_RC_MIN] + 1e-12 and rc_rate < 0.0
    at_max = rc >= P[C_RC_MAX] - 1e-12 and rc_rate > 0.0
    return 0.0 if (at_min or at_max) else rc_rate


@njit_inline
def shift_k(P: np.ndarray, y: np.ndarray, gear: int, new_gear: int) -> None:
    """Shift the step-up gearbox keeping the total ratio (eq. 5-13): the variator ratio is reset."""
    rc_min, rc_max = P[C_RC_MIN], P[C_RC_MAX]
    total = transmission_ratio_k(P, gear, y[VARIATOR_RATIO]) * P[V_RF]
    y[VARIATOR_RATIO] = min(max(variator_ratio_for_total_k(P, new_gear, total), rc_min), rc_max)


@njit
def advance_car_k(
    P: np.ndarray,
    y: np.ndarray,
    gear: int,
    clock: np.ndarray,
    rc_rate: float,
    throttle: float,
    brake: float,
    grade: float,
    wind: float,
    mass: float,
    dt: float,
    n_substeps: int,
    min_dwell: float,
    work: np.ndarray,
) -> int:
    """Advance one car by ``dt`` under constant (zero-order-hold) ratio rate, throttle and brake.

    Inside each RK4 sub-step two kinds of event are located, so that no step straddles a
    discontinuity:

    * the variator meeting a stop: ``rc`` moves linearly under a constant rate, so the instant is
      computed in closed form. At ``rc_min`` with the ratio still falling, the CVPST's step-up
      gearbox shifts up (first → second) and the ratio is reset so that the total ratio is
      unchanged (eq. 5-13); at ``rc_max`` with the ratio rising it shifts down, provided
      ``min_dwell`` seconds have passed since the last shift (hysteresis against hunting).
      Otherwise the ratio stays at its stop (:func:`held_rate_k`);
    * the launch clutch locking up: the instant the input shaft reaches the clutch speed is found
      by Illinois iteration on the RK4 step length (:func:`locate_lockup_k`).

    ``y`` (N_STATE) is updated in place; ``clock`` holds ``[time, since_shift, clutch_locked]`` and is
    updated too; ``work`` is scratch of ``W_ROWS × W_COLS``. Returns the new gear.
    """
    pp = P
    cvpst = pp[P_STEP] == 0.0
    clutch = pp[P_RIGID] == 0.0
    w_l = pp[P_CLUTCH_SPEED]
    rc_min, rc_max = P[C_RC_MIN], P[C_RC_MAX]
    top = int(pp[P_N_GEARS]) - 1
    y_new = work[6, :N_STATE]
    y_try = work[7, :N_STATE]
    u = work[8, :N_U]
    u[U_RATE] = 0.0
    u[U_THROTTLE] = throttle
    u[U_HOLD] = np.nan
    u[U_DISENGAGED] = 0.0
    u[U_BRAKE] = brake
    u[U_LINE_C] = np.nan
    u[U_LINE_TOP] = np.nan
    u[U_LINE_RPM] = np.nan
    h = dt / n_substeps
    for _ in range(n_substeps):
        remaining = h
        for _pass in range(6):  # run to a stop or lock-up, shift, run on
            if _pass > 0 and not remaining > 1e-15:
                break
            if cvpst:
                rc = y[VARIATOR_RATIO]
                rate = held_rate_k(P, rc, rc_rate)
                if rate < 0.0:
                    t_stop = (rc_min - rc) / rate
                elif rate > 0.0:
                    t_stop = (rc_max - rc) / rate
                else:
                    t_stop = math.inf
            else:
                rate = 0.0
                t_stop = math.inf
            run = min(remaining, max(t_stop, 0.0))
            stop_hit = t_stop < remaining
            if run > 0.0:
                u[U_RATE] = rate
                locked = clock[2] != 0.0
                mode = CLUTCH_LOCKED if locked else CLUTCH_SLIPPING
                rk4_k(P, y, gear, run, u, grade, wind, mass, mode, y_new, work)
                if clutch and not locked:
                    if shaft_speed_k(P, y_new, gear) >= w_l:
                        run = locate_lockup_k(P, y, gear, run, u, grade, wind, mass, mode, y_new, y_try, work)
                        stop_hit = False
                        clock[2] = 1.0
                y[:] = y_new
                if cvpst and stop_hit:
                    y[VARIATOR_RATIO] = rc_min if rate < 0.0 else rc_max
                clock[0] += run
                clock[1] += run
                remaining -= run
            if cvpst:
                rc = y[VARIATOR_RATIO]
                dwell_ok = clock[1] >= min_dwell
                if rc <= rc_min + 1e-12 and rc_rate < 0.0 and gear < top and dwell_ok:
                    shift_k(P, y, gear, gear + 1)
                    gear += 1
                    clock[1] = 0.0
                elif rc >= rc_max - 1e-12 and rc_rate > 0.0 and gear > 0 and dwell_ok:
                    shift_k(P, y, gear, gear - 1)
                    gear -= 1
                    clock[1] = 0.0
            if clutch and clock[2] != 0.0:  # the clutch opens where the wheels pulled the shaft below
                if not shaft_speed_k(P, y, gear) >= w_l * (1 - 1e-9):
                    clock[2] = 0.0
    return gear


@njit
def _derivatives_batch_k(
    P: np.ndarray,
    y: np.ndarray,
    gear: np.ndarray,
    u: np.ndarray,
    grade: np.ndarray,
    wind: np.ndarray,
    mass: np.ndarray,
    clutch: np.ndarray,
    dy: np.ndarray,
    rows: np.ndarray,
) -> None:
    yi = np.empty(N_STATE)
    di = np.empty(N_STATE)
    for i in range(gear.size):
        for j in range(N_STATE):
            yi[j] = y[j, i]
        derivatives_k(P, yi, gear[i], u[i], grade[i], wind[i], mass[i], clutch[i], di, rows[i])
        for j in range(N_STATE):
            dy[j, i] = di[j]


@njit
def _rk4_batch_k(
    P: np.ndarray,
    y: np.ndarray,
    gear: np.ndarray,
    h: np.ndarray,
    u: np.ndarray,
    grade: np.ndarray,
    wind: np.ndarray,
    mass: np.ndarray,
    clutch: np.ndarray,
    y_out: np.ndarray,
) -> None:
    work = np.zeros((W_ROWS, W_COLS))
    yi = np.empty(N_STATE)
    yo = np.empty(N_STATE)
    for i in range(gear.size):
        for j in range(N_STATE):
            yi[j] = y[j, i]
        rk4_k(P, yi, gear[i], h[i], u[i], grade[i], wind[i], mass[i], clutch[i], yo, work)
        for j in range(N_STATE):
            y_out[j, i] = yo[j]


# ---------------------------------------------------------------------------------------------
# Front-ends for Python callers (the simulator, the envs' reset, tests)
# ---------------------------------------------------------------------------------------------


def _gears(gear: npt.ArrayLike, n: int) -> np.ndarray:
    g = np.empty(n, dtype=np.int64)
    g[:] = gear
    return g


def _clutch_modes(clutch_locked: np.ndarray | None, n: int) -> np.ndarray:
    modes = np.empty(n, dtype=np.int64)
    modes[:] = -1 if clutch_locked is None else clutch_locked
    return modes


def derivatives(
    pt: Powertrain,
    y: np.ndarray,
    gear: np.ndarray,
    controls: Controls,
    road: Road | None,
    clutch_locked: np.ndarray | None = None,
) -> tuple[np.ndarray, Outputs]:
    """Time derivative of the integrated state ``(N_STATE, n)``, and the powertrain outputs at ``y``."""
    n = y.shape[1]
    gear_i = _gears(gear, n)
    grade, wind, mass = _road_rows(road, n)
    dy = np.empty((N_STATE, n))
    rows = np.empty((n, N_OUT))
    _derivatives_batch_k(
        pack(pt), np.ascontiguousarray(y, dtype=float), gear_i, _control_rows(controls, n), grade, wind, mass,
        _clutch_modes(clutch_locked, n), dy, rows,
    )  # fmt: skip
    return dy, Outputs.from_rows(rows)


def rk4(
    pt: Powertrain,
    y: np.ndarray,
    gear: np.ndarray,
    h: float | np.ndarray,
    controls: Controls,
    road: Road | None = None,
    clutch_locked: np.ndarray | None = None,
) -> np.ndarray:
    """One classical RK4 step of length ``h`` (scalar, or one length per car; 0 leaves a car as is).

    ``clutch_locked`` (per car) is held for the whole step; None lets the powertrain decide from
    the speeds at every stage.
    """
    n = y.shape[1]
    out = np.empty((N_STATE, n))
    grade, wind, mass = _road_rows(road, n)
    hh = np.empty(n)
    hh[:] = h
    _rk4_batch_k(
        pack(pt), np.ascontiguousarray(y, dtype=float),
        _gears(gear, n), hh, _control_rows(controls, n),
        grade, wind, mass, _clutch_modes(clutch_locked, n), out,
    )  # fmt: skip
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
    def initial(
        cls,
        pt: Powertrain,
        n: int,
        speed: npt.ArrayLike = 0.0,
        rc: npt.ArrayLike | None = None,
        gear: npt.ArrayLike = 0,
    ) -> DriveState:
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
        p = pack(pt)
        y, gear = self.y, self.gear
        self.clutch_locked = np.array(
            [clutch_locks_k(p, y[SPEED, i], y[VARIATOR_RATIO, i], int(gear[i])) for i in range(gear.size)],
            dtype=bool,
        )


def input_speed(pt: Powertrain, y: np.ndarray, gear: GearIndex) -> np.ndarray:
    """Kinematic speed of the transmission input shaft, ``rtf V / r`` (eq. 3-5), rad/s, per car."""
    rtf = pt.transmission_ratio(y[VARIATOR_RATIO], gear) * pt.vehicle.final_drive_ratio
    return rtf * np.maximum(y[SPEED], 0.0) / pt.vehicle.wheel_radius


def step_up_shift(pt: Powertrain, state: DriveState, mask: np.ndarray, new_gear: np.ndarray) -> None:
    """Shift the step-up gearbox of the cars in ``mask`` keeping the total ratio (eq. 5-13)."""
    p = pack(pt)
    new_gear = np.broadcast_to(np.asarray(new_gear, dtype=np.int64), state.gear.shape)
    for i in np.flatnonzero(np.broadcast_to(mask, state.gear.shape)):
        yi = np.ascontiguousarray(state.y[:, i])
        shift_k(p, yi, int(state.gear[i]), int(new_gear[i]))
        state.y[:, i] = yi
        state.gear[i] = new_gear[i]
        state.since_shift[i] = 0.0
