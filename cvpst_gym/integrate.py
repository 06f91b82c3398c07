"""Time integration of the powertrain: classical Runge-Kutta with exactly located ratio events.

One integrator for everything: the simulator (the thesis's schedules, event location by secant
iteration, :func:`cvpst_gym.simulator.simulate_k`) and the environments (zero-order-hold actions,
:func:`advance_car_k`, which the env step of :mod:`cvpst_gym.envs.kernel` calls per car). Both run the
compiled per-car kernels of this module (:func:`rk4_k`, :func:`advance_car_k`), which call
:func:`cvpst_gym.powertrain.evaluate_k`. Each car has its own events and its own convergence test,
so a car's trajectory does not depend on the batch it is in.

The integrated state is a ``(N_STATE, n_cars)`` float64 array with rows :data:`SPEED`,
:data:`DISTANCE`, :data:`VARIATOR_RATIO`, :data:`FUEL` and five energy accumulators (engine work,
road-load work, transmission loss, clutch slip loss, friction-brake work, all in J) used by the
energy-balance checks.
The discrete gear (step-up gear or step-box gear) is a separate int array.

Accuracy: RK4's error is O(h⁴) wherever the dynamics are smooth. Under a zero-order-hold action
the variator ratio moves linearly in time, so the instant it reaches a stop is known in closed
form: :func:`advance_car_k` splits the sub-step there, applies the step-up shift (the ratio reset so
that the total ratio is continuous, thesis eq. 5-13) and integrates the rest. The other events
(clutch lock-up, the engine reaching its speed limit, the held ratio reaching a stop, the car
coming to rest) are located by Illinois iteration on the step length (:func:`locate_k`). What
remains unresolved inside a sub-step is the kink of the redline fuel cut. Inside each sub-step the
largest engine speed (a cubic Hermite between its ends) and the instant a watched speed is crossed
(the RK4 dense output) are located too, for the env's constraint monitor and times to speed.

Controls are data, not callbacks: a row ``u`` (layout ``U_*``) of a ratio rate, a throttle, an engine
speed to hold (NaN: none), a torque interruption, a brake force, optionally a straight torque line
``Te(N)`` that the throttle follows at every RK4 stage (the thesis's best-fuel-economy schedules) and
the rev limiter's mode.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from cvpst_gym.physics.cvpst import C_RC_MAX, C_RC_MIN, C_RCG, C_RG, cvpst_ratio_derivative_k
from cvpst_gym.physics.engine import E_CUT, E_INERTIA, E_MAX, friction_torque_k, wot_torque_k
from cvpst_gym.physics.jit import copy_into, njit, njit_inline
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
    REV_CUT_OFF,
    REV_CUT_ON,
    V_RF,
    Powertrain,
    evaluate_k,
    gear_ratio_k,
    input_speed_k,
    pack,
    transmission_ratio_k,
    variator_ratio_for_total_k,
)  # fmt: skip
from cvpst_gym.units import RAD_S_PER_RPM

__all__ = ["DriveState", "advance_car_k", "rk4_k"]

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

# Layout of a control row (what the kernels read as the controls ``u``).
U_RATE, U_THROTTLE, U_HOLD, U_DISENGAGED, U_BRAKE, U_LINE_C, U_LINE_TOP, U_LINE_RPM, U_REV_CUT = range(9)
N_U = 9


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
        u[U_DISENGAGED] != 0.0, clutch_mode, u[U_BRAKE], out, int(u[U_REV_CUT]),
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
    into this function once. The end speed is clamped at 0 (a car stops, it does not roll back);
    ``work[4, N_STATE]`` keeps it unclamped.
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
    work[4, N_STATE] = y_out[SPEED]  # before the clamp: where a stopping car would be (rest_time_k)
    y_out[SPEED] = max(y_out[SPEED], 0.0)


W_ROWS, W_COLS = 9, max(N_STATE, N_OUT, N_U)
"""Scratch space of one car's step (``work``, ``W_ROWS × W_COLS``): rows 0–3 the RK4 slopes, 4 a stage state
(and at ``[4, N_STATE]`` the last step's end speed before its clamp), 5 the outputs, 6 and 7 trial
states, 8 the control row."""

Q_INPUT_SPEED, Q_SPEED = np.int64(0), np.int64(1)
"""Quantities :func:`locate_k` watches: the input shaft's speed (rad/s) and the vehicle speed (m/s).
The car coming to rest is found by :func:`rest_time_k`. ``np.int64``, not ``int``, so that
:func:`locate_k` compiles once for both (:func:`cvpst_gym.physics.jit.njit`)."""


@njit_inline
def watched_k(P: np.ndarray, y: np.ndarray, gear: int, which: int) -> float:
    """The quantity ``which`` (``Q_*``) of state ``y``."""
    if which == Q_SPEED:
        return y[SPEED]
    return input_speed_k(P, y[SPEED], y[VARIATOR_RATIO], gear)


@njit
def hermite_root_k(
    P: np.ndarray,
    y0: np.ndarray,
    y1: np.ndarray,
    gear: int,
    h: float,
    which: int,
    sense: float,
    g0: float,
    g1: float,
    work: np.ndarray,
) -> float:
    """Root in (0, h) of the cubic Hermite of ``g`` between ``g0 < 0`` and ``g1 ≥ 0`` (-1: none found).

    The end slopes come from the last RK4 step over ``h`` (``work[0]`` its first stage, at ``y0``;
    ``work[3]`` its last, near ``y1``): the vehicle speed's is the acceleration; the input shaft's
    :func:`input_speed_slope_k`.
    """
    if which == Q_INPUT_SPEED:
        d0 = input_speed_slope_k(
            P, gear, y0[VARIATOR_RATIO], y0[SPEED], work[0, SPEED], work[0, VARIATOR_RATIO]
        )
        d1 = input_speed_slope_k(
            P, gear, y1[VARIATOR_RATIO], y1[SPEED], work[3, SPEED], work[3, VARIATOR_RATIO]
        )
    else:
        d0 = work[0, SPEED]
        d1 = work[3, SPEED]
    m0 = sense * d0 * h
    m1 = sense * d1 * h
    den = g1 - g0
    if not den > 0.0:
        return -1.0
    s = -g0 / den  # the secant's guess, then Newton on the cubic
    for _ in range(8):
        s2 = s * s
        s3 = s2 * s
        f = (2 * s3 - 3 * s2 + 1) * g0 + (s3 - 2 * s2 + s) * m0 + (-2 * s3 + 3 * s2) * g1 + (s3 - s2) * m1
        df = (
            (6 * s2 - 6 * s) * g0 + (3 * s2 - 4 * s + 1) * m0 + (-6 * s2 + 6 * s) * g1 + (3 * s2 - 2 * s) * m1
        )
        if df == 0.0 or not math.isfinite(df):
            return -1.0
        step = f / df
        s = s - step
        if not 0.0 < s < 1.0:
            return -1.0
        if abs(step) < 1e-12:
            break
    return s * h


@njit
def locate_k(
    P: np.ndarray,
    y: np.ndarray,
    gear: int,
    h: float,
    u: np.ndarray,
    grade: float,
    wind: float,
    mass: float,
    mode: int,
    which: int,
    target: float,
    sense: float,
    y_new: np.ndarray,
    y_try: np.ndarray,
    work: np.ndarray,
    tol: float = 1e-8,
    max_iter: int = 12,
) -> float:
    """The time in (0, h] at which ``sense · (q − target)`` reaches 0 (Illinois), and the state there.

    ``q`` is the quantity ``which`` (:func:`watched_k`); ``sense · (q − target)`` is negative at the
    start and ≥ 0 at ``y_new``, the end of the RK4 step of ``h`` just taken (its slopes in
    ``work[0:4]``). The root is returned from the ≥ 0 side; on return ``y_new`` holds the state
    there and ``work`` the slopes of the step to it. The iteration stops on this car's own bracket,
    so the answer does not depend on any other car. ``mode`` is the clutch mode held over the step
    (a variable, so that Numba compiles :func:`rk4_k` once, not per literal). Events: the clutch
    locking up and opening (input shaft at the clutch speed), the engine reaching its speed limit,
    the rev limiter's cut and resume, the held ratio reaching a stop (vehicle speed).
    """
    a = 0.0
    b = h
    ga = sense * (watched_k(P, y, gear, which) - target)
    gb = sense * (watched_k(P, y_new, gear, which) - target)
    # The first trial: the root of the cubic Hermite of g over the step, from its end slopes (the
    # first and last RK4 stages), which is O(h⁴) close; Illinois then closes the bracket in a few
    # more runs instead of ~8 from the secant.
    c0 = hermite_root_k(P, y, y_new, gear, h, which, sense, ga, gb, work)
    side = 0
    kept_last = True  # y_new and work are the step to b
    for it in range(max_iter):
        if it == 0 and 0.0 < c0 < b:
            c = c0
        else:
            den = gb - ga
            c = b - gb * (b - a) / den if den != 0.0 else 0.5 * (a + b)
        if not (math.isfinite(c) and a < c < b):
            c = 0.5 * (a + b)
        rk4_k(P, y, gear, c, u, grade, wind, mass, mode, y_try, work)
        gc = sense * (watched_k(P, y_try, gear, which) - target)
        if gc >= 0.0:
            if side == 1:
                ga = 0.5 * ga
            b, gb = c, gc
            copy_into(y_new, y_try)
            side = 1
            kept_last = True
        else:
            if side == -1:
                gb = 0.5 * gb
            a, ga = c, gc
            side = -1
            kept_last = False
        # Done when the bracket is narrow, or when the kept (≥ 0) side is at the root to round-off
        # (1e-10 of the watched quantity: well under ``tol`` in time at its rates of change).
        if b - a < tol or gb <= 1e-10 * max(abs(target), 1.0):
            break
    if not kept_last:  # the slopes in work are a rejected trial's: take the step to b again
        rk4_k(P, y, gear, b, u, grade, wind, mass, mode, y_new, work)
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
def held_ratio_k(P: np.ndarray, speed: float, gear: int, engine_speed: float) -> float:
    """The variator ratio that puts the engine at ``engine_speed`` (rad/s) at ``speed`` (m/s), unclamped."""
    return variator_ratio_for_total_k(P, gear, engine_speed * P[V_RADIUS] / max(speed, 1e-9))


LIMIT_TOLERANCE = 1e-9
"""Relative closeness to the engine speed limit at which the engine counts as there."""


@njit
def ratio_mode_k(
    P: np.ndarray,
    y: np.ndarray,
    gear: int,
    locked: bool,
    rc_rate: float,
    speed_limit: float,
    u: np.ndarray,
    grade: float,
    wind: float,
    mass: float,
    dy: np.ndarray,
    out: np.ndarray,
) -> tuple[bool, float, bool]:
    """How the variator moves from state ``y``: ``(held at the speed limit, ratio rate, upshift now)``.

    * At standstill the ratio stays put (rate 0): a belt variator changes ratio by the belt running
      radially up one pulley and down the other, which needs the pulleys to turn; with the car
      stopped the CVPST's launch clutch is open and its input shaft stands (Srivastava & Haque,
      "A review on belt and chain continuously variable transmissions (CVT): dynamics and
      control", Mech. Mach. Theory 44 (2009) 19–41, sec. 4: the shifting speed is proportional to
      the pulley speed). Production push-belt CVTs therefore shift to the low ratio while the car
      is still rolling to a stop.
    * With the engine at ``speed_limit`` (clutch locked), the overspeed protection holds it there
      when the commanded rate would raise it: the ratio follows the vehicle speed (the
      powertrain's hold mode, :func:`cvpst_gym.powertrain.evaluate_k`), until the commanded rate is
      below the holding one (it would lower the engine speed) or the held ratio pushes into a stop.
      Pushed into ``rc_min`` below the top step-up gear, the protection asks for the upshift
      (the third value), which does not wait for the dwell: waiting would let the wheels over-rev
      the engine.
    * Otherwise the commanded rate, 0 at a stop it pushes into (:func:`held_rate_k`).

    Holding costs one powertrain evaluation (into ``dy``, ``out``; ``u`` is overwritten).
    """
    if P[P_STEP] != 0.0:
        return False, 0.0, False
    speed = y[SPEED]
    if not speed > 0.0:
        return False, 0.0, False
    rc = y[VARIATOR_RATIO]
    commanded = held_rate_k(P, rc, rc_rate)
    if not locked:
        return False, commanded, False
    if not input_speed_k(P, speed, rc, gear) >= speed_limit * (1.0 - LIMIT_TOLERANCE):
        return False, commanded, False
    rc_min, rc_max = P[C_RC_MIN], P[C_RC_MAX]
    rc_hold = held_ratio_k(P, speed, gear, speed_limit)
    if not (rc_min - 1e-12 <= rc_hold <= rc_max + 1e-12):  # the tolerance of evaluate_k's hold
        return False, commanded, rc_hold < rc_min and gear < int(P[P_N_GEARS]) - 1
    u[U_RATE] = 0.0
    u[U_HOLD] = speed_limit
    derivatives_k(P, y, gear, u, grade, wind, mass, np.int64(CLUTCH_LOCKED), dy, out)
    hold_rate = out[O_VARIATOR_RATIO_RATE]
    if rc_rate < hold_rate and not (rc <= rc_min + 1e-12 and hold_rate < 0.0):
        return False, commanded, False
    if rc_hold <= rc_min + 1e-9 and hold_rate < 0.0:
        return False, commanded, gear < int(P[P_N_GEARS]) - 1
    if rc_hold >= rc_max - 1e-9 and hold_rate > 0.0:
        return False, commanded, False
    return True, hold_rate, False


@njit_inline
def shift_k(P: np.ndarray, y: np.ndarray, gear: int, new_gear: int) -> None:
    """Shift the step-up gearbox keeping the total ratio (eq. 5-13): the variator ratio is reset."""
    rc_min, rc_max = P[C_RC_MIN], P[C_RC_MAX]
    total = transmission_ratio_k(P, gear, y[VARIATOR_RATIO]) * P[V_RF]
    y[VARIATOR_RATIO] = min(max(variator_ratio_for_total_k(P, new_gear, total), rc_min), rc_max)


@njit_inline
def dense_speed_k(v0: float, h: float, k1: float, k2: float, k3: float, k4: float, theta: float) -> float:
    """Speed at ``θ h`` inside an RK4 step, from its stage slopes: the continuous extension of order 3.

    ``b1 = θ − 3θ²/2 + 2θ³/3``, ``b2 = b3 = θ² − 2θ³/3``, ``b4 = −θ²/2 + 2θ³/3`` (Hairer, Nørsett &
    Wanner, *Solving Ordinary Differential Equations I*, 2nd ed., sec. II.6); it equals the step's
    end at θ = 1 and needs no evaluation beyond the step's own.
    """
    t2 = theta * theta
    t3 = t2 * theta
    b1 = theta - 1.5 * t2 + t3 * (2.0 / 3.0)
    b23 = t2 - t3 * (2.0 / 3.0)
    b4 = -0.5 * t2 + t3 * (2.0 / 3.0)
    return v0 + h * (b1 * k1 + b23 * (k2 + k3) + b4 * k4)


@njit
def crossing_k(y0: np.ndarray, h: float, work: np.ndarray, target: float) -> float:
    """Fraction θ ∈ (0, 1] of the last RK4 step (slopes in ``work[0:4]``) where the speed reaches ``target``.

    The speed starts below ``target`` and ends at or above it; the root of the dense output
    (:func:`dense_speed_k`) by Illinois iteration on θ.
    """
    k1, k2, k3, k4 = work[0, SPEED], work[1, SPEED], work[2, SPEED], work[3, SPEED]
    v0 = y0[SPEED]
    a, fa = 0.0, v0 - target
    b = 1.0
    fb = max(dense_speed_k(v0, h, k1, k2, k3, k4, 1.0) - target, 0.0)
    side = 0
    for _ in range(60):
        den = fb - fa
        c = b - fb * (b - a) / den if den != 0.0 else 0.5 * (a + b)
        if not (a < c < b):
            c = 0.5 * (a + b)
        fc = dense_speed_k(v0, h, k1, k2, k3, k4, c) - target
        if fc >= 0.0:
            if side == 1:
                fa = 0.5 * fa
            b, fb = c, fc
            side = 1
        else:
            if side == -1:
                fb = 0.5 * fb
            a, fa = c, fc
            side = -1
        if b - a < 1e-13:
            break
    return b


K_TIME, K_SINCE_SHIFT, K_LOCKED, K_SHIFTS, K_MAX_ENGINE_SPEED, K_CROSSING, K_REV_CUT = range(7)
"""Layout of :func:`advance_car_k`'s ``clock``: time (s), time since the last shift (s), clutch locked
(0/1), shifts counted, two results of the call: the largest engine speed inside it (rad/s) and
the time (s) the speed first reached the watched speed (inf if it did not), and the rev limiter's
fuel cut (0/1, held between its located switches)."""
N_CLOCK = 7

EV_NONE, EV_LOCKUP, EV_LIMIT, EV_HOLD_STOP, EV_REST, EV_CUT_ON, EV_CUT_OFF, EV_OPEN = range(8)
"""Events located inside an RK4 run (:func:`advance_car_k`)."""


@njit_inline
def _cubic_at_k(w0: float, d0: float, c2: float, c3: float, t: float, best: float) -> float:
    """``max(best, w0 + d0 t + c2 t² + c3 t³)`` where ``t`` is inside (0, 1), else ``best``."""
    if 0.0 < t < 1.0:
        return max(best, w0 + t * (d0 + t * (c2 + t * c3)))
    return best


@njit_inline
def hermite_max_k(w0: float, w1: float, d0: float, d1: float) -> float:
    """Largest value on [0, 1] of the cubic Hermite with end values ``w0, w1`` and end slopes ``d0, d1``."""
    best = max(w0, w1)
    # p(θ) = w0 + d0 θ + c2 θ² + c3 θ³; its turning points are the roots of d0 + 2 c2 θ + 3 c3 θ².
    c2 = 3.0 * (w1 - w0) - 2.0 * d0 - d1
    c3 = 2.0 * (w0 - w1) + d0 + d1
    qa, qb = 3.0 * c3, 2.0 * c2
    if qa != 0.0:
        disc = qb * qb - 4.0 * qa * d0
        if disc >= 0.0:
            sq = math.sqrt(disc)
            best = _cubic_at_k(w0, d0, c2, c3, (-qb + sq) / (2.0 * qa), best)
            best = _cubic_at_k(w0, d0, c2, c3, (-qb - sq) / (2.0 * qa), best)
    elif qb != 0.0:
        best = _cubic_at_k(w0, d0, c2, c3, -d0 / qb, best)
    return best


@njit_inline
def input_speed_slope_k(
    P: np.ndarray, gear: int, rc: float, speed: float, accel: float, rate: float
) -> float:
    """``dω_in/dt = (rtf'(rc) ṙc V + rtf a) / r`` at ratio ``rc``, speed, acceleration and ratio rate."""
    rf = P[V_RF]
    gr = gear_ratio_k(P, gear)
    rtf = transmission_ratio_k(P, gear, rc) * rf
    rtf_rc = cvpst_ratio_derivative_k(rc, P[C_RG], P[C_RCG]) * gr * rf if P[P_STEP] == 0.0 else 0.0
    return (rtf_rc * rate * max(speed, 0.0) + rtf * accel) / P[V_RADIUS]


@njit
def run_max_engine_speed_k(
    P: np.ndarray,
    y0: np.ndarray,
    y1: np.ndarray,
    gear: int,
    h: float,
    rate: float,
    work: np.ndarray,
    shaft: bool,
) -> float:
    """Largest engine speed inside the last RK4 step from ``y0`` to ``y1`` (slopes in ``work[0:4]``).

    Where the engine turns with the input shaft (``shaft``: clutch locked or rigid launch, not
    held), the input speed ``ω = rtf(rc) V / r`` is taken as the cubic Hermite in time between the
    step's ends, with the slopes ``dω/dt`` (:func:`input_speed_slope_k`) from the first and last
    RK4 stages (the dense output's own end slopes); otherwise (clutch slipping: the clutch speed;
    held: the limit) the engine speed is constant and the ends bound it.
    """
    best = max(engine_speed_k(P, y0, gear), engine_speed_k(P, y1, gear))
    if not shaft:
        return best
    d0 = h * input_speed_slope_k(P, gear, y0[VARIATOR_RATIO], y0[SPEED], work[0, SPEED], rate)
    d1 = h * input_speed_slope_k(P, gear, y1[VARIATOR_RATIO], y1[SPEED], work[3, SPEED], rate)
    w0 = input_speed_k(P, y0[SPEED], y0[VARIATOR_RATIO], gear)
    w1 = input_speed_k(P, y1[SPEED], y1[VARIATOR_RATIO], gear)
    return max(best, hermite_max_k(w0, w1, d0, d1))


@njit
def shift_at_stop_k(
    P: np.ndarray,
    y: np.ndarray,
    gear: int,
    clock: np.ndarray,
    rate: float,
    min_dwell: float,
    top: int,
) -> int:
    """The step-up gearbox's shift at a variator stop, or back to first at standstill; returns the gear.

    ``rate`` is the ratio rate asked for (the command, or the holding rate at the speed limit).
    Every one of these shifts waits for the dwell (the overspeed protection's own upshift, which
    does not, is :func:`ratio_mode_k`'s).
    """
    rc = y[VARIATOR_RATIO]
    dwell_ok = clock[K_SINCE_SHIFT] >= min_dwell
    new = gear
    if not y[SPEED] > 0.0:
        if gear > 0 and dwell_ok:
            new = 0  # at rest the ratio cannot move: the gearbox changes alone
    elif rc <= P[C_RC_MIN] + 1e-12 and rate < 0.0 and gear < top and dwell_ok:
        shift_k(P, y, gear, gear + 1)
        new = gear + 1
    elif rc >= P[C_RC_MAX] - 1e-12 and rate > 0.0 and gear > 0 and dwell_ok:
        shift_k(P, y, gear, gear - 1)
        new = gear - 1
    if new != gear:
        clock[K_SINCE_SHIFT] = 0.0
        clock[K_SHIFTS] += 1.0
    return new


@njit
def run_to_event_k(
    P: np.ndarray,
    y: np.ndarray,
    gear: int,
    run: float,
    u: np.ndarray,
    grade: float,
    wind: float,
    mass: float,
    mode: int,
    holding: bool,
    rate: float,
    speed_limit: float,
    y_new: np.ndarray,
    work: np.ndarray,
) -> tuple[float, int]:
    """RK4 from ``y`` over ``run`` into ``y_new``, cut at the first event inside it: ``(length, EV_*)``.

    Each event found shortens the run to its instant (:func:`locate_k`) and the run is integrated
    again to there, so that the RK4 slopes in ``work[0:4]`` are the kept run's; the last event
    found is the first one.
    """
    y_try = work[7, :N_STATE]
    rc_min, rc_max = P[C_RC_MIN], P[C_RC_MAX]
    w_l = P[P_CLUTCH_SPEED]
    event = EV_NONE
    rk4_k(P, y, gear, run, u, grade, wind, mass, mode, y_new, work)
    if mode == CLUTCH_SLIPPING and input_speed_k(P, y_new[SPEED], y_new[VARIATOR_RATIO], gear) >= w_l:
        run = locate_k(
            P, y, gear, run, u, grade, wind, mass, mode, Q_INPUT_SPEED, w_l, 1.0, y_new, y_try, work
        )
        event = EV_LOCKUP
    if (
        P[P_STEP] == 0.0 and not holding and mode == CLUTCH_LOCKED
        and engine_speed_k(P, y, gear) < speed_limit
        and input_speed_k(P, y_new[SPEED], y_new[VARIATOR_RATIO], gear) > speed_limit
    ):  # fmt: skip
        run = locate_k(
            P, y, gear, run, u, grade, wind, mass, mode, Q_INPUT_SPEED, speed_limit, 1.0, y_new, y_try, work
        )
        event = EV_LIMIT
    if (
        mode == CLUTCH_LOCKED and P[P_RIGID] == 0.0
        and input_speed_k(P, y[SPEED], y[VARIATOR_RATIO], gear) >= w_l
        and input_speed_k(P, y_new[SPEED], y_new[VARIATOR_RATIO], gear) < w_l * (1 - 1e-9)
    ):  # fmt: skip
        # The wheels pull the shaft below the clutch speed: the clutch opens there (the engine
        # is then held at that speed, so its kinetic energy does not jump).
        run = locate_k(
            P, y, gear, run, u, grade, wind, mass, mode, Q_INPUT_SPEED, w_l, -1.0, y_new, y_try, work
        )
        event = EV_OPEN
    if mode == CLUTCH_LOCKED:  # the rev limiter: cut at the cut speed, resume at the redline
        w0 = input_speed_k(P, y[SPEED], y[VARIATOR_RATIO], gear)
        w1 = input_speed_k(P, y_new[SPEED], y_new[VARIATOR_RATIO], gear)
        if u[U_REV_CUT] == REV_CUT_OFF and w0 < P[E_CUT] and w1 > P[E_CUT]:
            run = locate_k(
                P, y, gear, run, u, grade, wind, mass, mode, Q_INPUT_SPEED, P[E_CUT], 1.0, y_new, y_try, work
            )
            event = EV_CUT_ON
        elif u[U_REV_CUT] == REV_CUT_ON and w0 > P[E_MAX] and w1 < P[E_MAX]:
            run = locate_k(
                P, y, gear, run, u, grade, wind, mass, mode, Q_INPUT_SPEED, P[E_MAX], -1.0, y_new, y_try, work
            )
            event = EV_CUT_OFF
    if holding:
        rc_end = held_ratio_k(P, y_new[SPEED], gear, speed_limit)
        if rc_end < rc_min - 1e-12 or rc_end > rc_max + 1e-12:
            at = rc_min if rc_end < rc_min else rc_max
            v_stop = speed_limit * P[V_RADIUS] / (transmission_ratio_k(P, gear, at) * P[V_RF])
            sense = 1.0 if rc_end < rc_min else -1.0
            run = locate_k(
                P, y, gear, run, u, grade, wind, mass, mode, Q_SPEED, v_stop, sense, y_new, y_try, work
            )
            event = EV_HOLD_STOP
    if not holding and y[SPEED] > 0.0 and not y_new[SPEED] > 0.0:  # at rest: the ratio, the ledger
        run = rest_time_k(P, y, gear, run, u, grade, wind, mass, mode, y_new, work)
        event = EV_REST
    return run, event


@njit
def rest_time_k(
    P: np.ndarray,
    y: np.ndarray,
    gear: int,
    h: float,
    u: np.ndarray,
    grade: float,
    wind: float,
    mass: float,
    mode: int,
    y_new: np.ndarray,
    work: np.ndarray,
) -> float:
    """The instant in (0, h] a car that stops inside a run of ``h`` comes to rest; the state there.

    A run past the stop has RK4 stages at rest (no motion, the brakes holding), so its end speed is
    not a smooth function of the run's length and a root search on it lands late. Newton on the
    length from below instead: ``t = −V0 / a0`` first (the deceleration falls as the road load
    does, so this is short of the stop), then ``t −= V(t) / a(t)`` with the run's own end slope,
    every run short of the stop (smooth). The state (speed set to exactly 0) is in ``y_new``.
    """
    a0 = work[0, SPEED]  # the first stage's slope: the acceleration at y
    t = min(h, y[SPEED] / max(-a0, 1e-12))
    for _ in range(8):
        rk4_k(P, y, gear, t, u, grade, wind, mass, mode, y_new, work)
        v = work[4, N_STATE]  # the end speed before the clamp
        a = work[3, SPEED]
        if not a < 0.0:
            break
        dt = -v / a
        t_next = min(max(t + dt, 0.0), h)
        if abs(t_next - t) < 1e-12:
            break
        t = t_next
    else:  # not converged in 8: the last t has not been run yet
        rk4_k(P, y, gear, t, u, grade, wind, mass, mode, y_new, work)
    y_new[SPEED] = 0.0
    return t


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
    speed_limit: float,
    watch_speed: float,
    work: np.ndarray,
) -> int:
    """Advance one car by ``dt`` under constant (zero-order-hold) ratio rate, throttle and brake.

    The variator follows :func:`ratio_mode_k`: the commanded rate, except at standstill (ratio
    frozen) and at the engine speed limit ``speed_limit`` (rad/s; inf = none), where the overspeed
    protection holds the engine as a transmission controller does: no command drives the engine
    past the limit while the ratio can still fall (the one case it cannot: the smallest total
    ratio, top step-up gear at ``rc_min``, where only the road can push the car faster).

    Inside each RK4 sub-step these events are located, so that no step straddles a discontinuity:

    * the variator meeting a stop: ``rc`` moves linearly under a constant rate, so the instant is
      computed in closed form. At ``rc_min`` with the ratio still falling, the CVPST's step-up
      gearbox shifts up (first → second) and the ratio is reset so that the total ratio is
      unchanged (eq. 5-13); at ``rc_max`` with the ratio rising it shifts down. Every shift waits
      until ``min_dwell`` seconds have passed since the last one (hysteresis against hunting), but
      for the upshift of the overspeed protection (held at the limit at ``rc_min``: waiting would
      let the wheels over-rev the engine). Otherwise the ratio stays at its stop (:func:`held_rate_k`);
    * the launch clutch locking up: the instant the input shaft reaches the clutch speed;
    * the engine reaching ``speed_limit`` in rate mode, and the held ratio reaching a stop;
    * the car coming to rest while its ratio moves (the ratio stops with the pulleys).

    The last four are found by Illinois iteration on the RK4 step length (:func:`locate_k`). At
    standstill the step-up gearbox returns to first (after the dwell; the ratio stays put) and
    holds it: with the ratio frozen no shift is asked for.

    ``y`` (N_STATE) is updated in place; ``clock`` (layout ``K_*``) holds the time, the time since
    the last shift, the clutch state and the shift count, updated too, and receives the largest
    engine speed inside the call (:func:`run_max_engine_speed_k`) and the first time the speed
    reaches ``watch_speed`` (root of the RK4 dense output, :func:`crossing_k`; inf if not, and
    not sought if the call starts at or above it). ``work`` is scratch of ``W_ROWS × W_COLS``.
    Returns the new gear.
    """
    cvpst = P[P_STEP] == 0.0
    rc_min, rc_max = P[C_RC_MIN], P[C_RC_MAX]
    top = int(P[P_N_GEARS]) - 1
    y_new = work[6, :N_STATE]
    u = work[8, :N_U]
    u[U_RATE] = 0.0
    u[U_THROTTLE] = throttle
    u[U_HOLD] = np.nan
    u[U_DISENGAGED] = 0.0
    u[U_BRAKE] = brake
    u[U_LINE_C] = np.nan
    u[U_LINE_TOP] = np.nan
    u[U_LINE_RPM] = np.nan
    clock[K_MAX_ENGINE_SPEED] = engine_speed_k(P, y, gear)
    clock[K_CROSSING] = math.inf
    watching = y[SPEED] < watch_speed
    h = dt / n_substeps
    for _ in range(n_substeps):
        remaining = h
        for _pass in range(12):  # run to an event, act on it, run on
            if _pass > 0 and not remaining > 1e-15:
                break
            locked = clock[K_LOCKED] != 0.0
            u[U_REV_CUT] = REV_CUT_ON if clock[K_REV_CUT] != 0.0 else REV_CUT_OFF
            holding, rate, upshift = ratio_mode_k(
                P, y, gear, locked, rc_rate, speed_limit, u, grade, wind, mass, work[0, :N_STATE],
                work[5, :N_OUT],
            )  # fmt: skip
            if upshift:  # the overspeed protection's upshift: no dwell
                shift_k(P, y, gear, gear + 1)
                gear += 1
                clock[K_SINCE_SHIFT] = 0.0
                clock[K_SHIFTS] += 1.0
                holding, rate, upshift = ratio_mode_k(
                    P, y, gear, locked, rc_rate, speed_limit, u, grade, wind, mass, work[0, :N_STATE],
                    work[5, :N_OUT],
                )  # fmt: skip
            u[U_HOLD] = speed_limit if holding else np.nan
            u[U_RATE] = 0.0 if holding else rate
            if holding:
                t_stop = math.inf
            elif rate < 0.0:
                t_stop = (rc_min - y[VARIATOR_RATIO]) / rate
            elif rate > 0.0:
                t_stop = (rc_max - y[VARIATOR_RATIO]) / rate
            else:
                t_stop = math.inf
            run = min(remaining, max(t_stop, 0.0))
            stop_hit = t_stop < remaining
            event = EV_NONE
            if run > 0.0:
                mode = CLUTCH_LOCKED if locked else CLUTCH_SLIPPING
                run, event = run_to_event_k(
                    P, y, gear, run, u, grade, wind, mass, mode, holding, rate, speed_limit, y_new, work
                )
                if event != EV_NONE:
                    stop_hit = False
                if holding:  # held at the limit (reached within the event tolerance)
                    w_max = max(speed_limit, engine_speed_k(P, y, gear))
                else:
                    w_max = run_max_engine_speed_k(P, y, y_new, gear, run, rate, work, locked)
                clock[K_MAX_ENGINE_SPEED] = max(clock[K_MAX_ENGINE_SPEED], w_max)
                if watching and clock[K_CROSSING] == math.inf and y_new[SPEED] >= watch_speed:
                    clock[K_CROSSING] = clock[K_TIME] + run * crossing_k(y, run, work, watch_speed)
                if event == EV_LOCKUP:
                    clock[K_LOCKED] = 1.0
                elif event == EV_CUT_ON:
                    clock[K_REV_CUT] = 1.0
                elif event == EV_CUT_OFF:
                    clock[K_REV_CUT] = 0.0
                elif event == EV_OPEN:
                    clock[K_LOCKED] = 0.0
                copy_into(y, y_new)
                if holding:  # the held ratio is algebraic: put it exactly where the engine is at the limit
                    rc_hold = held_ratio_k(P, y[SPEED], gear, speed_limit)
                    y[VARIATOR_RATIO] = min(max(rc_hold, rc_min), rc_max)
                    if event == EV_HOLD_STOP:
                        y[VARIATOR_RATIO] = rc_min if rate < 0.0 else rc_max
                if cvpst and stop_hit:
                    y[VARIATOR_RATIO] = rc_min if rate < 0.0 else rc_max
                clock[K_TIME] += run
                clock[K_SINCE_SHIFT] += run
                remaining -= run
            if cvpst:
                asked = rate if holding else rc_rate
                gear = shift_at_stop_k(P, y, gear, clock, asked, min_dwell, top)
            settle_modes_k(P, y, gear, clock)
        if remaining > 1e-15:  # more events than passes (a chatter): finish the sub-step without them
            locked = clock[K_LOCKED] != 0.0
            u[U_REV_CUT] = REV_CUT_ON if clock[K_REV_CUT] != 0.0 else REV_CUT_OFF
            u[U_RATE] = held_rate_k(P, y[VARIATOR_RATIO], rc_rate) if cvpst and y[SPEED] > 0.0 else 0.0
            u[U_HOLD] = np.nan
            rk4_k(P, y, gear, remaining, u, grade, wind, mass, CLUTCH_LOCKED if locked else CLUTCH_SLIPPING,
                  y_new, work)  # fmt: skip
            copy_into(y, y_new)
            if cvpst:
                y[VARIATOR_RATIO] = min(max(y[VARIATOR_RATIO], rc_min), rc_max)
            clock[K_TIME] += remaining
            clock[K_SINCE_SHIFT] += remaining
            settle_modes_k(P, y, gear, clock)
    return gear


@njit
def settle_modes_k(P: np.ndarray, y: np.ndarray, gear: int, clock: np.ndarray) -> None:
    """The held modes after a run and what followed it (a shift, the end of a sub-step), in ``clock``.

    The launch clutch opens where the wheels pulled the shaft below its speed. The rev limiter's
    cut is held between its located switches; where the engine speed has jumped past a threshold
    (the clutch opening, a shift) it follows: off at or below the redline, on above the cut speed,
    else unchanged (the hysteresis band).
    """
    if P[P_RIGID] == 0.0 and clock[K_LOCKED] != 0.0:
        if not input_speed_k(P, y[SPEED], y[VARIATOR_RATIO], gear) >= P[P_CLUTCH_SPEED] * (1 - 1e-9):
            clock[K_LOCKED] = 0.0
    w = engine_speed_k(P, y, gear)
    if clock[K_REV_CUT] != 0.0 and w <= P[E_MAX]:
        clock[K_REV_CUT] = 0.0
    elif clock[K_REV_CUT] == 0.0 and w > P[E_CUT]:
        clock[K_REV_CUT] = 1.0


# ---------------------------------------------------------------------------------------------
# The state of Python callers (the simulator, the envs' reset)
# ---------------------------------------------------------------------------------------------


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

    def update_clutch(self, pt: Powertrain) -> None:
        """Lock the launch clutch where the input shaft has reached the launch speed, open it below."""
        p = pack(pt)
        y, gear = self.y, self.gear
        self.clutch_locked = np.array(
            [clutch_locks_k(p, y[SPEED, i], y[VARIATOR_RATIO, i], int(gear[i])) for i in range(gear.size)],
            dtype=bool,
        )
