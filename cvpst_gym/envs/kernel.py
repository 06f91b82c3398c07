"""The environment step of one car, compiled: advance, measure, constraints, reward, observation, info.

:func:`step_k` steps N cars in one call (:func:`step_parallel_k` on Numba's threads for large N).
Each car runs :func:`step_car_k`, which calls only the physics kernels
(:func:`cvpst_gym.integrate.advance_car_k`, :func:`cvpst_gym.integrate.derivatives_k`) and the
env's own kernels (:func:`~cvpst_gym.envs.constraints.degrees_k`,
:func:`~cvpst_gym.envs.reward.reward_terms_k`, :func:`~cvpst_gym.envs.metrics.cycle_metrics_k`).
A car's result depends on nothing but its own state and action, so car *i* of a batch is
bit-identical to the same car stepped alone.

Everything is written in place into preallocated arrays:

* the state ``S`` ``(N_S, n)`` float64 (rows ``S_*``: the integrated state of
  :mod:`cvpst_gym.integrate`, then the episode's clocks, conditions and accumulators) and ``G``
  ``(N_G, n)`` int64 (rows ``G_*``: gear, clutch locked, cycle index);
* the observation ``(n, n_obs)`` float32, the reward ``(n,)``, the end flags ``(2, n)`` bool and the
  info ``(n_info, n)`` float64 (rows in the order of :func:`cvpst_gym.envs.observation.info_keys`).

The task is data: :data:`E_TASK` selects the pedal mapping, the target and the extra observation
and info rows (0 reach a speed, 1 follow a cycle); the trace tables of a cycle task are passed as
arrays. The env parameter vector ``E`` (layout ``E_*``) is built by
:func:`cvpst_gym.envs.params.EnvParams.kernel_vector`.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from cvpst_gym import integrate as itg
from cvpst_gym.envs.constraints import degrees_k
from cvpst_gym.envs.metrics import cycle_metrics_k
from cvpst_gym.envs.reward import N_TERMS, reward_terms_k
from cvpst_gym.physics.cvpst import C_BELT_CAPACITY, C_RC_MAX, C_RC_MIN
from cvpst_gym.physics.engine import E_CUT, E_IDLE, E_LHV, E_MAX
from cvpst_gym.physics.jit import njit, njit_inline, njit_parallel, unmanaged
from cvpst_gym.physics.vehicle import V_RADIUS, V_RF
from cvpst_gym.powertrain import (
    CLUTCH_LOCKED,
    CLUTCH_SLIPPING,
    N_OUT,
    O_BELT_POWER_SHARE,
    O_BELT_TORQUE,
    O_BRAKE_POWER,
    O_EFFICIENCY,
    O_ENGINE_POWER,
    O_ENGINE_SPEED,
    O_ENGINE_TORQUE,
    O_FUEL_RATE,
    O_GRIP_FORCE,
    O_INPUT_SPEED,
    O_SLIPPING,
    O_TOTAL_RATIO,
    O_TRACTION_CUT,
    O_TYRE_FORCE,
    O_VARIATOR_RATIO,
    P_N_GEARS,
    REV_CUT_OFF,
    REV_CUT_ON,
    gear_ratio_k,
    input_speed_k,
    transmission_ratio_k,
    variator_ratio_for_total_k,
)  # fmt: skip
from cvpst_gym.units import KMH_PER_MS, RAD_S_PER_RPM

# State rows: the integrated state (0 … N_STATE-1), then the episode's own quantities.
S_TIME, S_SINCE_SHIFT = itg.N_STATE, itg.N_STATE + 1
S_TARGET, S_START, S_GRADE, S_WIND, S_MASS, S_THROTTLE, S_BRAKE = range(itg.N_STATE + 2, itg.N_STATE + 9)
S_BELT_OVER, S_KE0, S_HORIZON, S_OFFSET, S_SQ_ERROR, S_OUTSIDE, S_SHIFTS, S_ENGINE_WORK_POS = range(
    itg.N_STATE + 9, itg.N_STATE + 17
)
N_S = itg.N_STATE + 17
G_GEAR, G_LOCKED, G_CYCLE, G_REV_CUT = range(4)
N_G = 4

# The env parameter vector.
E_DT, E_SUBSTEPS, E_DWELL, E_RATE_MAX, E_OVERSPEED_MARGIN, E_BELT_ONSET, E_SLIP_TIME, E_SPEED_LIMIT = range(8)
E_W = 8
"""First of the reward weights (order of :data:`cvpst_gym.envs.reward.TERMS`)."""
E_TASK, E_BUDGETED, E_BAND, E_BRAKE_DECEL, E_SHIFT, E_N_PREVIEW, E_N_OBS = range(
    E_W + N_TERMS, E_W + N_TERMS + 7
)
E_DATA = E_W + N_TERMS + 7
"""Preview times, then the observation's centres, then its inverse half-ranges."""
TASK_REACH, TASK_CYCLE = 0, 1
TIME_TOLERANCE = 1e-6
"""How close to its horizon (s) an episode's clock counts as there (the clock accumulates steps)."""

# Info rows (the order of cvpst_gym.envs.observation.INFO_KEYS, then CYCLE_INFO_KEYS).
N_INFO_BASE = 40 + N_TERMS
N_INFO_CYCLE = 12

# Work rows of one car: the physics' work buffer, then the env's scratch.
W_DY, W_DEG, W_TERMS, W_CLOCK, W_Y, W_RAW, W_METRICS = range(itg.W_ROWS, itg.W_ROWS + 7)
NO_CROSSING = 0.0
"""``target_time_s`` before the target is reached (info must stay comparable step for step: no NaN)."""
W_ROWS = itg.W_ROWS + 7
"""Rows of a car's work buffer (:func:`work_k`): the integrator's, then the env's slopes, degrees,
reward terms, clock, state, raw observation and cycle metrics. One buffer serves every car of a
range (:func:`step_range_k`), so a step allocates nothing."""


@njit
def work_k(E: np.ndarray) -> np.ndarray:
    """A zeroed work buffer for the env ``E``: :data:`W_ROWS` rows, wide enough for its observation."""
    return np.zeros((W_ROWS, max(itg.W_COLS, int(E[E_N_OBS]))))


@njit_inline
def trace_index_k(times: np.ndarray, tt: float, hint: int) -> int:
    """The first index ``j`` with ``times[j] > tt`` (NumPy's ``searchsorted``, ``side="right"``).

    ``hint`` is where the search starts if it lies at or before the answer (``times[hint - 1] <=
    tt``): a few entries are scanned from there, then the rest is bisected. A wrong hint costs
    only the full bisection; the answer is the same for any hint.
    """
    n = times.size
    lo, hi = 0, n
    if 0 < hint <= n and times[hint - 1] <= tt:
        lo = hint
        for _ in range(8):
            if lo >= n or times[lo] > tt:
                return lo
            lo += 1
    while lo < hi:
        mid = (lo + hi) // 2
        if times[mid] <= tt:
            lo = mid + 1
        else:
            hi = mid
    return lo


@njit_inline
def speed_near_k(
    times: np.ndarray, speeds: np.ndarray, lengths: np.ndarray, shift: float, k: int, t: float, hint: int
) -> tuple[float, int]:
    """:func:`speed_at_k`, the table search started at ``hint`` (:func:`trace_index_k`); also its index.

    The stacked table (:class:`cvpst_gym.envs.tasks.FollowCycle`) offsets row ``k``'s times by
    ``k · shift`` so that one search serves every row.
    """
    tt = min(max(t, 0.0), lengths[k]) + k * shift
    lo = trace_index_k(times, tt, hint)
    j = min(max(lo, 1), times.size - 1)
    t0, t1 = times[j - 1], times[j]
    w = min(max((tt - t0) / (t1 - t0), 0.0), 1.0)
    return speeds[j - 1] + w * (speeds[j] - speeds[j - 1]), lo


@njit_inline
def speed_at_k(
    times: np.ndarray, speeds: np.ndarray, lengths: np.ndarray, shift: float, k: int, t: float
) -> float:
    """Trace speed (m/s) of cycle ``k`` at cycle time ``t`` (s), linear between points, held past the ends."""
    return speed_near_k(times, speeds, lengths, shift, k, t, 0)[0]


@njit_inline
def target_k(
    E: np.ndarray,
    S: np.ndarray,
    G: np.ndarray,
    i: int,
    times: np.ndarray,
    speeds: np.ndarray,
    lengths: np.ndarray,
    ahead: float,
    hint: int,
) -> tuple[float, int]:
    """Car ``i``'s target speed ``ahead`` seconds after its current time (m/s), and its table index.

    The index (0 on a reach-speed task) is a ``hint`` for the next lookup at a later time
    (:func:`trace_index_k`): the step looks the target up now, then its preview from there.
    """
    if E[E_TASK] == TASK_CYCLE:
        return speed_near_k(
            times, speeds, lengths, E[E_SHIFT], G[G_CYCLE, i], S[S_OFFSET, i] + S[S_TIME, i] + ahead, hint
        )
    return S[S_TARGET, i], 0


@njit_inline
def measure_k(
    P: np.ndarray,
    E: np.ndarray,
    S: np.ndarray,
    G: np.ndarray,
    i: int,
    rc_rate: float,
    throttle: float,
    brake: float,
    work: np.ndarray,
) -> float:
    """Powertrain outputs of car ``i`` at its state under the held controls (into ``work[5]``); returns a.

    The variator moves as :func:`cvpst_gym.integrate.ratio_mode_k` says (held at the engine speed
    limit, frozen at standstill), as it does in the step.
    """
    u = work[8, : itg.N_U]
    u[itg.U_THROTTLE] = throttle
    u[itg.U_DISENGAGED] = 0.0
    u[itg.U_BRAKE] = brake
    u[itg.U_LINE_C] = np.nan
    u[itg.U_REV_CUT] = REV_CUT_ON if G[G_REV_CUT, i] != 0 else REV_CUT_OFF
    y = work[6, : itg.N_STATE]
    for j in range(itg.N_STATE):
        y[j] = S[j, i]
    locked = G[G_LOCKED, i] != 0
    mode = CLUTCH_LOCKED if locked else CLUTCH_SLIPPING
    dy = work[W_DY, : itg.N_STATE]
    gear = G[G_GEAR, i]
    limit = E[E_SPEED_LIMIT]
    holding, rate, _ = itg.ratio_mode_k(
        P, y, gear, locked, rc_rate, limit, u, S[S_GRADE, i], S[S_WIND, i], S[S_MASS, i], dy, work[5, :N_OUT]
    )
    u[itg.U_RATE] = 0.0 if holding else rate
    u[itg.U_HOLD] = limit if holding else np.nan
    itg.derivatives_k(P, y, gear, u, S[S_GRADE, i], S[S_WIND, i], S[S_MASS, i], mode, dy, work[5, :N_OUT])
    return dy[itg.SPEED]


@njit
def observe_k(
    P: np.ndarray,
    E: np.ndarray,
    S: np.ndarray,
    G: np.ndarray,
    i: int,
    times: np.ndarray,
    speeds: np.ndarray,
    lengths: np.ndarray,
    accel: float,
    out: np.ndarray,
    target: float,
    hint: int,
    obs_row: np.ndarray,
    raw: np.ndarray,
) -> bool:
    """Car ``i``'s observation into ``obs_row`` (float32, scaled, clipped); False if one is not finite.

    ``target`` is the target speed now and ``hint`` its trace index (:func:`target_k`), where the
    preview's lookups start. ``raw`` is scratch of at least ``n_obs`` entries (the unscaled observation).
    """
    n_preview = int(E[E_N_PREVIEW])
    n_obs = int(E[E_N_OBS])
    centre = E_DATA + n_preview
    inv_half = centre + n_obs
    speed = S[itg.SPEED, i]
    raw[0] = speed
    raw[1] = accel
    raw[2] = out[O_ENGINE_SPEED]
    raw[3] = S[itg.VARIATOR_RATIO, i]
    raw[4] = float(G[G_GEAR, i])
    raw[5] = out[O_TOTAL_RATIO]
    raw[6] = S[S_THROTTLE, i]
    raw[7] = target
    raw[8] = target - speed
    raw[9] = S[S_HORIZON, i] - S[S_TIME, i]
    raw[10] = out[O_BELT_TORQUE] / P[C_BELT_CAPACITY]
    raw[11] = S[S_GRADE, i]
    if E[E_TASK] == TASK_CYCLE:
        for k in range(n_preview):  # each lookup starts where the one before ended (the times increase)
            raw[12 + k], hint = target_k(E, S, G, i, times, speeds, lengths, E[E_DATA + k], hint)
        raw[12 + n_preview] = speed - target
        raw[13 + n_preview] = brake_fraction_k(E, S[S_BRAKE, i], S[S_MASS, i])
    finite = True
    for k in range(n_obs):
        if not math.isfinite(raw[k]):
            finite = False
        o = (raw[k] - E[centre + k]) * E[inv_half + k]
        obs_row[k] = min(max(o, -1.0), 1.0)
    return finite


@njit_inline
def pedal_k(task: float, pedal: float, full_brake: float) -> tuple[float, float]:
    """``(throttle, brake force)`` of a pedal action in [-1, 1] on task ``task`` (``TASK_*``).

    Reach-speed tasks: the whole range is the throttle, ``(pedal + 1) / 2``, and no brake. Drive
    cycles: ``pedal > 0`` is the throttle, ``pedal < 0`` the brake, ``full_brake`` (N) at -1.
    """
    if task == TASK_CYCLE:
        return max(pedal, 0.0), max(-pedal, 0.0) * full_brake
    return 0.5 * (pedal + 1.0), 0.0


@njit_inline
def brake_fraction_k(E: np.ndarray, brake: float, mass: float) -> float:
    """Brake force as a fraction of the full-pedal force (0 when the brake is disabled)."""
    full = E[E_BRAKE_DECEL] * mass
    return brake / full if full > 0.0 else 0.0


@njit
def info_k(
    P: np.ndarray,
    E: np.ndarray,
    S: np.ndarray,
    G: np.ndarray,
    i: int,
    times: np.ndarray,
    speeds: np.ndarray,
    lengths: np.ndarray,
    accel: float,
    out: np.ndarray,
    deg: np.ndarray,
    terms: np.ndarray,
    reached: bool | np.bool_,
    target: float,
    max_engine_speed: float,
    target_time: float,
    info: np.ndarray,
    m: np.ndarray,
) -> None:
    """Car ``i``'s info into column ``i`` of ``info`` (rows in the order of the info keys).

    ``max_engine_speed`` is the largest engine speed inside the step (rad/s), ``target_time`` the
    located time the speed reached the target (s; :data:`NO_CROSSING` if it did not in this step).
    ``m`` is scratch of 6 entries (the cycle metrics).
    """
    y = S
    gear = G[G_GEAR, i]
    rf = P[V_RF]
    speed = y[itg.SPEED, i]
    info[0, i] = speed * KMH_PER_MS
    info[1, i] = accel
    info[2, i] = y[itg.DISTANCE, i]
    info[3, i] = S[S_TIME, i]
    info[4, i] = out[O_ENGINE_SPEED] / RAD_S_PER_RPM
    info[5, i] = out[O_ENGINE_TORQUE]
    info[6, i] = out[O_ENGINE_POWER] / 1000.0
    info[7, i] = S[S_THROTTLE, i]
    info[8, i] = y[itg.VARIATOR_RATIO, i]
    info[9, i] = out[O_TOTAL_RATIO] / (rf * gear_ratio_k(P, gear))
    info[10, i] = float(gear)
    info[11, i] = out[O_TOTAL_RATIO]
    info[12, i] = out[O_EFFICIENCY]
    info[13, i] = out[O_BELT_TORQUE]
    info[14, i] = out[O_BELT_POWER_SHARE]
    info[15, i] = out[O_FUEL_RATE] * 1000.0
    info[16, i] = y[itg.FUEL, i] * 1000.0
    info[17, i] = out[O_SLIPPING]
    info[18, i] = deg[0]
    info[19, i] = deg[1]
    info[20, i] = deg[2]
    info[21, i] = deg[3]
    info[22, i] = target * KMH_PER_MS
    info[23, i] = 1.0 if reached else 0.0
    info[24, i] = y[itg.ENGINE_WORK, i]
    info[25, i] = y[itg.ROAD_WORK, i]
    info[26, i] = y[itg.TRANSMISSION_LOSS, i]
    info[27, i] = y[itg.CLUTCH_LOSS, i]
    ke = itg.kinetic_energy_k(P, S[S_MASS, i], speed, out[O_INPUT_SPEED], out[O_ENGINE_SPEED])
    info[28, i] = ke
    info[29, i] = S[S_KE0, i]
    for k in range(N_TERMS):
        info[30 + k, i] = terms[k]
    info[30 + N_TERMS, i] = max_engine_speed / RAD_S_PER_RPM
    info[31 + N_TERMS, i] = target_time
    info[32 + N_TERMS, i] = S[S_SHIFTS, i]
    # The energy ledger (cvpst_gym/ledger.py): the rows, and what they leave unaccounted.
    b = 33 + N_TERMS
    info[b, i] = y[itg.SHIFT_LOSS, i]
    info[b + 1, i] = y[itg.ACCESSORY_WORK, i]
    info[b + 2, i] = y[itg.BRAKE_WORK, i]
    spent = ke - S[S_KE0, i] + y[itg.ROAD_WORK, i] + y[itg.TRANSMISSION_LOSS, i] + y[itg.CLUTCH_LOSS, i]
    spent += y[itg.SHIFT_LOSS, i] + y[itg.ACCESSORY_WORK, i] + y[itg.BRAKE_WORK, i]
    info[b + 3, i] = y[itg.ENGINE_WORK, i] - spent
    info[b + 4, i] = out[O_TYRE_FORCE]
    info[b + 5, i] = out[O_GRIP_FORCE] if math.isfinite(out[O_GRIP_FORCE]) else -1.0
    info[b + 6, i] = out[O_TRACTION_CUT]
    if E[E_TASK] == TASK_CYCLE:
        b = N_INFO_BASE
        brake = S[S_BRAKE, i]
        info[b, i] = (speed - target) * KMH_PER_MS
        info[b + 1, i] = -brake_fraction_k(E, brake, S[S_MASS, i]) if brake > 0.0 else S[S_THROTTLE, i]
        info[b + 2, i] = brake
        info[b + 3, i] = out[O_BRAKE_POWER] / 1000.0
        info[b + 4, i] = float(G[G_CYCLE, i])
        info[b + 5, i] = S[S_OFFSET, i] + S[S_TIME, i]
        cycle_metrics_k(
            y[itg.FUEL, i], y[itg.DISTANCE, i], S[S_TIME, i], S[S_SQ_ERROR, i], S[S_OUTSIDE, i],
            S[S_ENGINE_WORK_POS, i], S[S_SHIFTS, i], P[E_LHV], m,
        )  # fmt: skip
        for k in range(6):
            info[b + 6 + k, i] = m[k]


@njit_inline
def degrees_of_k(
    P: np.ndarray,
    E: np.ndarray,
    out: np.ndarray,
    max_engine_speed: float,
    gear: int,
    ratio_action: float,
    deg: np.ndarray,
) -> None:
    """The constraint degrees of a car (:func:`~cvpst_gym.envs.constraints.degrees_k`).

    Overspeed is judged on ``max_engine_speed``, the largest engine speed inside the step; belt and
    stop on the outputs at the step's end.
    """
    c = P
    degrees_k(
        P[E_MAX], E[E_OVERSPEED_MARGIN], c[C_BELT_CAPACITY], E[E_BELT_ONSET], c[C_RC_MIN], c[C_RC_MAX],
        int(P[P_N_GEARS]) - 1, max_engine_speed, out[O_BELT_TORQUE], out[O_VARIATOR_RATIO], gear,
        ratio_action, deg,
    )  # fmt: skip


@njit_inline
def step_car_k(
    P: np.ndarray,
    E: np.ndarray,
    S: np.ndarray,
    G: np.ndarray,
    i: int,
    actions: np.ndarray,
    times: np.ndarray,
    speeds: np.ndarray,
    lengths: np.ndarray,
    obs: np.ndarray,
    reward: np.ndarray,
    ends: np.ndarray,
    info: np.ndarray,
    work: np.ndarray,
) -> int:
    """One env step of car ``i`` under ``actions[i]``; returns -1, or the code of a non-finite value.

    Codes: a state row (0 … N_STATE-1), ``N_STATE`` the observation, ``N_STATE + 1`` the reward.
    """
    a0 = min(max(actions[i, 0], -1.0), 1.0)
    a1 = min(max(actions[i, 1], -1.0), 1.0)
    rc_rate = a0 * E[E_RATE_MAX]
    mass = S[S_MASS, i]
    throttle, brake = pedal_k(E[E_TASK], a1, E[E_BRAKE_DECEL] * mass)
    speed0 = S[itg.SPEED, i]
    time0 = S[S_TIME, i]
    fuel0 = S[itg.FUEL, i]
    work0 = S[itg.ENGINE_WORK, i]
    gear0 = G[G_GEAR, i]
    y_car = work[W_Y, : itg.N_STATE]  # the car's state, integrated in place
    for j in range(itg.N_STATE):
        y_car[j] = S[j, i]
    clock = work[W_CLOCK, : itg.N_CLOCK]
    clock[itg.K_TIME] = S[S_TIME, i]
    clock[itg.K_SINCE_SHIFT] = S[S_SINCE_SHIFT, i]
    clock[itg.K_LOCKED] = float(G[G_LOCKED, i])
    clock[itg.K_SHIFTS] = 0.0
    clock[itg.K_REV_CUT] = float(G[G_REV_CUT, i])
    cycle = E[E_TASK] == TASK_CYCLE
    watch = math.inf if cycle else S[S_TARGET, i]
    gear = itg.advance_car_k(
        P, y_car, gear0, clock, rc_rate, throttle, brake, S[S_GRADE, i], S[S_WIND, i], mass,
        E[E_DT], int(E[E_SUBSTEPS]), E[E_DWELL], E[E_SPEED_LIMIT], watch, work,
    )  # fmt: skip
    for j in range(itg.N_STATE):
        S[j, i] = y_car[j]
    S[S_TIME, i] = clock[itg.K_TIME]
    S[S_SINCE_SHIFT, i] = clock[itg.K_SINCE_SHIFT]
    G[G_LOCKED, i] = 1 if clock[itg.K_LOCKED] != 0.0 else 0
    G[G_REV_CUT, i] = 1 if clock[itg.K_REV_CUT] != 0.0 else 0
    shifts = clock[itg.K_SHIFTS]
    max_engine_speed = clock[itg.K_MAX_ENGINE_SPEED]
    crossing = clock[itg.K_CROSSING]
    G[G_GEAR, i] = gear
    S[S_THROTTLE, i] = throttle
    S[S_BRAKE, i] = brake
    bad = -1
    for j in range(itg.N_STATE):
        if bad < 0 and not math.isfinite(y_car[j]):
            bad = j
    accel = measure_k(P, E, S, G, i, rc_rate, throttle, brake, work)
    out = work[5, :N_OUT]
    deg = work[W_DEG, :4]
    degrees_of_k(P, E, out, max_engine_speed, gear, a0, deg)
    belt_slip = deg[3] != 0.0
    dt = E[E_DT]
    S[S_BELT_OVER, i] = S[S_BELT_OVER, i] + dt if belt_slip else 0.0
    speed1 = S[itg.SPEED, i]
    target, hint = target_k(E, S, G, i, times, speeds, lengths, 0.0, 0)
    reached = (not cycle) and (speed1 >= target or crossing < math.inf)
    target_time = crossing if crossing < math.inf else (S[S_TIME, i] if reached else NO_CROSSING)
    slip_end = S[S_BELT_OVER, i] >= E[E_SLIP_TIME] - 1e-9 and belt_slip and not reached
    terminated = reached or slip_end
    # The clock sums 0.1 s steps: after 18,000 of them it is ~1e-8 s short of the exact time, so
    # the horizon is met within a microsecond (a tighter 1e-9 ran long cycles one step over).
    truncated = S[S_TIME, i] >= S[S_HORIZON, i] - TIME_TOLERANCE and not terminated
    missed = truncated and E[E_BUDGETED] != 0.0
    fuel_g = (S[itg.FUEL, i] - fuel0) * 1000.0
    error = speed1 - target
    S[S_SQ_ERROR, i] = S[S_SQ_ERROR, i] + error * error * dt
    band = E[E_BAND]
    S[S_OUTSIDE, i] = S[S_OUTSIDE, i] + (dt if abs(error) > band else 0.0)
    S[S_SHIFTS, i] = S[S_SHIFTS, i] + shifts
    S[S_ENGINE_WORK_POS, i] = S[S_ENGINE_WORK_POS, i] + max(S[itg.ENGINE_WORK, i] - work0, 0.0)
    terms = work[W_TERMS, :N_TERMS]
    time_dt = min(max(crossing - time0, 0.0), dt) if crossing < math.inf else dt
    r = reward_terms_k(
        E[E_W : E_W + N_TERMS], dt, time_dt, speed0, speed1, target, S[S_START, i], fuel_g, deg[0], deg[1],
        deg[2], slip_end, missed, cycle, error / band, shifts, terms,
    )  # fmt: skip
    reward[i] = r
    ends[0, i] = terminated
    ends[1, i] = truncated
    info_k(
        P, E, S, G, i, times, speeds, lengths, accel, out, deg, terms, reached, target, max_engine_speed,
        target_time, info, work[W_METRICS],
    )  # fmt: skip
    raw = work[W_RAW]
    finite_obs = observe_k(P, E, S, G, i, times, speeds, lengths, accel, out, target, hint, obs[i], raw)
    if bad < 0 and not finite_obs:
        bad = itg.N_STATE
    if bad < 0 and not math.isfinite(r):
        bad = itg.N_STATE + 1
    return bad


@njit
def start_car_k(
    P: np.ndarray,
    E: np.ndarray,
    S: np.ndarray,
    G: np.ndarray,
    i: int,
    times: np.ndarray,
    speeds: np.ndarray,
    lengths: np.ndarray,
    obs: np.ndarray,
    info: np.ndarray,
    work: np.ndarray,
) -> int:
    """Observation and info of car ``i`` just reset (controls zero, no reward); sets its kinetic energy."""
    accel = measure_k(P, E, S, G, i, 0.0, 0.0, 0.0, work)
    out = work[5, :N_OUT]
    S[S_KE0, i] = itg.kinetic_energy_k(
        P, S[S_MASS, i], S[itg.SPEED, i], out[O_INPUT_SPEED], out[O_ENGINE_SPEED]
    )
    deg = work[W_DEG, :4]
    w = out[O_ENGINE_SPEED]
    degrees_of_k(P, E, out, w, G[G_GEAR, i], 0.0, deg)
    terms = work[W_TERMS, :N_TERMS]
    terms[:] = 0.0
    target, hint = target_k(E, S, G, i, times, speeds, lengths, 0.0, 0)
    reached = np.bool_(False)  # not a literal: info_k compiles once (physics.jit.njit)
    info_k(
        P, E, S, G, i, times, speeds, lengths, accel, out, deg, terms, reached, target, w, NO_CROSSING, info,
        work[W_METRICS],
    )  # fmt: skip
    finite = observe_k(P, E, S, G, i, times, speeds, lengths, accel, out, target, hint, obs[i], work[W_RAW])
    return -1 if finite else itg.N_STATE


@njit
def initial_ratio_k(P: np.ndarray, speed: float) -> tuple[float, int]:
    """Variator ratio and step-up gear at reset (:func:`cvpst_gym.envs.state.initial_ratio`)."""
    c = P
    rc_min, rc_max = c[C_RC_MIN], c[C_RC_MAX]
    if not speed > 0.0:
        return rc_max, 0
    pe = P
    w_mid = 0.5 * (pe[E_IDLE] + pe[E_MAX])
    rf = P[V_RF]
    rtf_max = transmission_ratio_k(P, 0, rc_max) * rf  # the largest total ratio there is
    rtf_min_first = transmission_ratio_k(P, 0, rc_min) * rf
    # Below ~6 km/h even rc_max cannot bring the engine to w_mid: take the largest ratio (the
    # inverse of eq. 4-4 has no solution there and would give a negative rc).
    want = min(w_mid * P[V_RADIUS] / max(speed, 1e-9), rtf_max)
    gear = 0 if want >= rtf_min_first else int(P[P_N_GEARS]) - 1
    rc = min(max(variator_ratio_for_total_k(P, gear, want), rc_min), rc_max)
    return rc, gear


@njit
def place_k(P: np.ndarray, S: np.ndarray, G: np.ndarray, idx: np.ndarray) -> None:
    """Put the cars ``idx`` (speeds set) at their initial ratio and gear, the clutch locked if it can be."""
    for i in idx:
        rc, gear = initial_ratio_k(P, S[itg.SPEED, i])
        S[itg.VARIATOR_RATIO, i] = rc
        G[G_GEAR, i] = gear
        S[S_SINCE_SHIFT, i] = np.inf
        G[G_LOCKED, i] = 1 if itg.clutch_locks_k(P, S[itg.SPEED, i], rc, gear) else 0
        over = input_speed_k(P, S[itg.SPEED, i], rc, gear) > P[E_CUT]
        G[G_REV_CUT, i] = 1 if G[G_LOCKED, i] != 0 and over else 0


@njit
def step_range_k(
    P: np.ndarray,
    E: np.ndarray,
    S: np.ndarray,
    G: np.ndarray,
    actions: np.ndarray,
    times: np.ndarray,
    speeds: np.ndarray,
    lengths: np.ndarray,
    obs: np.ndarray,
    reward: np.ndarray,
    ends: np.ndarray,
    info: np.ndarray,
    bad: np.ndarray,
    start: int,
    stop: int,
    work: np.ndarray,
) -> int:
    """Step the cars ``start … stop − 1`` (:func:`step_car_k`); returns how many went non-finite.

    :func:`step_k` runs it over chunks of cars; compiled loops that step some cars only (a
    closed-loop rollout, the drive-cycle DP) call it directly. ``work`` is scratch from
    :func:`work_k`, reused from call to call (one per thread). Every array is used through its
    :func:`~cvpst_gym.physics.jit.unmanaged` view: the caller keeps them alive, and the atomic
    reference counts of the views and calls below cost a quarter of the step otherwise.
    """
    P, E, S, G, actions = unmanaged(P), unmanaged(E), unmanaged(S), unmanaged(G), unmanaged(actions)
    times, speeds, lengths = unmanaged(times), unmanaged(speeds), unmanaged(lengths)
    obs, reward, ends, info = unmanaged(obs), unmanaged(reward), unmanaged(ends), unmanaged(info)
    bad, work = unmanaged(bad), unmanaged(work)
    n_bad = 0
    for i in range(start, stop):
        bad[i] = step_car_k(P, E, S, G, i, actions, times, speeds, lengths, obs, reward, ends, info, work)
        if bad[i] >= 0:
            n_bad += 1
    return n_bad


@njit_inline
def actions_finite_k(actions: np.ndarray) -> bool:
    """True if every action is a finite number (checked before any car is stepped)."""
    for i in range(actions.shape[0]):
        for j in range(actions.shape[1]):
            if not math.isfinite(actions[i, j]):
                return False
    return True


@njit
def step_k(
    P: np.ndarray,
    E: np.ndarray,
    S: np.ndarray,
    G: np.ndarray,
    actions: np.ndarray,
    times: np.ndarray,
    speeds: np.ndarray,
    lengths: np.ndarray,
    obs: np.ndarray,
    reward: np.ndarray,
    ends: np.ndarray,
    info: np.ndarray,
    bad: np.ndarray,
) -> int:
    """Step every car (module docstring); returns the number of cars with a non-finite value.

    ``bad[i]`` ≥ 0 names car ``i``'s non-finite value. With a non-finite action nothing is stepped
    and -1 is returned.
    """
    if not actions_finite_k(actions):
        return -1
    n = G.shape[1]
    n_bad = 0
    work = work_k(E)
    for k in range((n + CHUNK - 1) // CHUNK):
        n_bad += step_range_k(
            P, E, S, G, actions, times, speeds, lengths, obs, reward, ends, info, bad, k * CHUNK,
            min((k + 1) * CHUNK, n), work,
        )  # fmt: skip
    return n_bad


CHUNK = 16
"""Cars per task of :func:`step_parallel_k` (small, so that 2 threads share a batch of 32 already)."""


@njit_parallel
def step_parallel_k(
    P: np.ndarray,
    E: np.ndarray,
    S: np.ndarray,
    G: np.ndarray,
    actions: np.ndarray,
    times: np.ndarray,
    speeds: np.ndarray,
    lengths: np.ndarray,
    obs: np.ndarray,
    reward: np.ndarray,
    ends: np.ndarray,
    info: np.ndarray,
    bad: np.ndarray,
) -> int:
    """:func:`step_k` with the cars split over Numba's threads (results do not depend on the split)."""
    if not actions_finite_k(actions):
        return -1
    n = G.shape[1]
    n_bad = 0
    for k in numba.prange((n + CHUNK - 1) // CHUNK):
        n_bad += step_range_k(
            P, E, S, G, actions, times, speeds, lengths, obs, reward, ends, info, bad, k * CHUNK,
            min((k + 1) * CHUNK, n), work_k(E),
        )  # fmt: skip
    return n_bad


@njit
def start_k(
    P: np.ndarray,
    E: np.ndarray,
    S: np.ndarray,
    G: np.ndarray,
    idx: np.ndarray,
    times: np.ndarray,
    speeds: np.ndarray,
    lengths: np.ndarray,
    obs: np.ndarray,
    info: np.ndarray,
    bad: np.ndarray,
) -> None:
    """Observation and info of the cars ``idx`` after a reset (their rows of ``obs`` and ``info``)."""
    work = work_k(E)
    for i in idx:
        bad[i] = start_car_k(P, E, S, G, i, times, speeds, lengths, obs, info, work)
