"""Cycle-v0's fuel optimum over a whole drive cycle, by dynamic programming on the env's own step.

The speed trace is imposed: at every 0.1 s stage the car must end on the trace. What is left to
choose is the variator ratio (and with it the step-up gear): the DP state is

    step-up gear × variator ratio on a grid (``n_ratio`` points, rc_min … rc_max) × shift dwell
    (still running, or passed),

and a stage's decision is a constant ratio rate (the env's action ``a₀``) that ends the step on a
grid point of the same gear, or, through a step-up shift at a variator stop, of the other gear
(the env shifts by itself at the stops once the dwell has passed: eq. 5-13 resets the ratio so
that the total ratio is continuous, and the rate carries on in the new gear). Moves of up to
:data:`FINE_MOVES` grid points are all decisions, longer ones a geometric ladder up to the most
one step reaches (:func:`move_ladder`). For each (state, rate) the pedal ``a₁`` that ends the step
on the trace is solved (a safeguarded Newton/secant iteration, :func:`solve_pedal`). The stage
cost is the fuel of the step.

**The stage model is the env's own compiled step** (the per-car kernel of
:func:`cvpst_gym.envs.state.step_batch`, on :class:`~cvpst_gym.envs.state.EnvState` cars), so
clutch lock-up, shifts, the idle floor, the overrun fuel cut and every located event are the
env's. And the DP never snaps a state onto its grid: each grid node carries the **actual** env
state of the best path that reached it (ratio, dwell clock, clutch, rev limiter, distance, fuel),
and the next stage's rates are computed from that actual ratio to the grid targets. Nodes are
only the bins in which paths compete. Hence the DP's value is the fuel of a real trajectory of
the env under float32 actions (the replay's precision): replaying the returned actions from
reset reproduces it to round-off (the pitfall of the earlier study, a stage model that errs on
steps straddling clutch lock-up or a shift, cannot occur). The price is that two paths in one bin
are not quite the same state (a ratio off the grid after a shift, a dwell clock that has run for
a different time); the one with less fuel so far wins, as in any DP on a grid.

Each stage is solved in two passes (:func:`stage`): every decision's pedal to
:data:`SCREEN_TOLERANCE`, its fuel extrapolated to the trace, picks each node's winner; only the
winners are solved to :data:`SPEED_TOLERANCE`, and their exact fuel is what the DP carries.

Constraints, read from the env's own constraint monitor at each step: the engine never above the
redline inside a step (overspeed degree 0, judged on the located largest engine speed), the belt
torque within its capacity (no belt slip), the throttle within [0, 1] (the engine's full load).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numba
import numpy as np

from cvpst_gym import integrate as itg
from cvpst_gym.envs import kernel as kn
from cvpst_gym.envs.params import EnvParams, make_params
from cvpst_gym.envs.state import EnvState, reset_batch
from cvpst_gym.physics.cvpst import C_RC_MAX, C_RC_MIN, C_RCG, C_RG, cvpst_ratio_derivative_k
from cvpst_gym.physics.engine import E_INERTIA, E_LHV, friction_torque_k, wot_torque_k
from cvpst_gym.physics.jit import njit, njit_inline, njit_parallel
from cvpst_gym.physics.vehicle import V_IT, V_RADIUS, V_RF, effective_mass_k
from cvpst_gym.powertrain import (
    P_CLUTCH_SPEED,
    P_N_GEARS,
    gear_ratio_k,
    transmission_efficiency_k,
    transmission_ratio_k,
    variator_ratio_for_total_k,
)

SPEED_TOLERANCE = 1e-5
"""End-of-step speed error (m/s) at which the pedal iteration stops (3.6e-5 km/h)."""
SCREEN_TOLERANCE = 1e-3
"""End speed error (m/s) of the screening pass, in which every decision competes for its node on
its fuel extrapolated to the trace (:func:`run_dp`); only each node's winner is then solved to
:data:`SPEED_TOLERANCE`."""
MARGINAL_EFFICIENCY = 0.35
"""An engine's fuel per unit of extra work, as an efficiency (the Willans line's slope, ~0.3–0.39)."""
ACCEPT_TOLERANCE = 1e-4
"""Largest end-of-step speed error (m/s) a stage may keep (when float32 pedals cannot do better)."""
MAX_PEDAL_ITERATIONS = 10
"""Env steps per (state, rate) at most in the pedal iteration."""
CHUNK = 16
"""Cars per task of the threaded pedal iteration."""


@dataclass(frozen=True, slots=True)
class Grid:
    """The DP's grid: variator ratios, dwell buckets and the ratio the shifts land on."""

    ratios: np.ndarray
    """Variator ratio grid points, rc_min … rc_max (the same in every step-up gear)."""
    moves: np.ndarray
    """Ratio moves a decision may make, in grid points (≥ 0; each also negated): every move up to
    :data:`FINE_MOVES`, then a geometric ladder to the most one step reaches."""
    n_buckets: int
    """Dwell buckets: 0 = the dwell since the last shift still running, 1 = passed (a shift allowed)."""
    rate_step: float
    """Largest ratio change in one step, ``rc_rate_max · dt``."""
    jump_up: np.ndarray
    """Variator ratio in gear ``g + 1`` right after an upshift from ``rc_min`` in gear ``g``."""
    jump_down: np.ndarray
    """Variator ratio in gear ``g − 1`` right after a downshift from ``rc_max`` in gear ``g``."""

    @classmethod
    def build(cls, params: EnvParams, n_ratio: int) -> Grid:
        """The grid of ``n_ratio`` variator ratios for the env ``params``."""
        if not (isinstance(n_ratio, int | np.integer) and n_ratio >= 3):
            raise ValueError(f"n_ratio must be an integer >= 3, got n_ratio={n_ratio!r}")
        P = params.powertrain.packed
        rc_min, rc_max = float(P[C_RC_MIN]), float(P[C_RC_MAX])
        n_gears = int(P[P_N_GEARS])
        up = np.full(n_gears, np.nan)
        down = np.full(n_gears, np.nan)
        for g in range(n_gears):
            if g + 1 < n_gears:
                up[g] = _jump_k(P, g, g + 1, rc_min)
            if g > 0:
                down[g] = _jump_k(P, g, g - 1, rc_max)
        ratios = np.linspace(rc_min, rc_max, int(n_ratio))
        rate_step = params.rc_rate_max * params.dt
        return cls(
            ratios=ratios,
            moves=move_ladder(int(rate_step / (ratios[1] - ratios[0]) * (1.0 + 1e-9))),
            n_buckets=2,
            rate_step=rate_step,
            jump_up=up,
            jump_down=down,
        )

    @property
    def spacing(self) -> float:
        """Distance between grid points."""
        return float(self.ratios[1] - self.ratios[0])


FINE_MOVES = 3
"""Moves up to this many grid points are all decisions; beyond, :data:`MOVE_GROWTH` spaces them."""
MOVE_GROWTH = 1.6
"""Ratio of successive moves beyond :data:`FINE_MOVES` (3, 5, 8, 12, 20 at 101 points)."""


def move_ladder(reach: int) -> np.ndarray:
    """The moves (grid points) up to ``reach``: all to :data:`FINE_MOVES`, then geometric, then ``reach``."""
    moves = list(range(min(FINE_MOVES, reach) + 1))
    m = float(FINE_MOVES)
    while True:
        m *= MOVE_GROWTH
        k = int(round(m))
        if k >= reach:
            break
        if k > moves[-1]:
            moves.append(k)
    if reach > moves[-1]:
        moves.append(reach)
    return np.array(moves, dtype=np.int64)


@njit
def _jump_k(P: np.ndarray, gear: int, new_gear: int, rc: float) -> float:
    """The variator ratio in ``new_gear`` with the total ratio of ``rc`` in ``gear`` (eq. 5-13)."""
    total = transmission_ratio_k(P, gear, rc) * P[V_RF]
    return min(max(variator_ratio_for_total_k(P, new_gear, total), P[C_RC_MIN]), P[C_RC_MAX])


@njit
def candidates_k(
    grid: np.ndarray,
    moves: np.ndarray,
    jump_up: np.ndarray,
    jump_down: np.ndarray,
    rate_step: float,
    dwell: float,
    dt: float,
    rc: np.ndarray,
    gear: np.ndarray,
    since_shift: np.ndarray,
    speed: np.ndarray,
    parent: np.ndarray,
    a0: np.ndarray,
) -> int:
    """Every node's ratio-rate decisions into ``parent`` and ``a₀``; returns how many.

    From a node at ratio ``rc`` (its actual ratio) in gear ``g``, nearest grid point ``j``: the
    grid points ``j ± m`` of gear ``g`` for each move ``m`` that one step reaches
    (``|Δrc| ≤ rc_rate_max dt``); and, where the dwell has passed by the time the rate reaches
    the stop, the grid points of the neighbouring gear ``m = 1, …`` points beyond the ratio the
    shift lands on (eq. 5-13) that the same rate reaches by the end of the step. A car at rest
    has one decision, ``a₀ = 0`` (the ratio cannot move at standstill).
    """
    n_grid = grid.size
    rc_min, rc_max = grid[0], grid[n_grid - 1]
    spacing = grid[1] - grid[0]
    top = jump_up.size - 1
    k = 0
    reach = rate_step * (1.0 + 1e-12)
    for i in range(rc.size):
        if not speed[i] > 0.0:
            parent[k] = i
            a0[k] = 0.0
            k += 1
            continue
        r0, g = rc[i], gear[i]
        near = min(max(int(round((r0 - rc_min) / spacing)), 0), n_grid - 1)
        for m in moves:
            for sign in (1, -1):
                if m == 0 and sign < 0:
                    continue
                j = near + sign * m
                d = grid[j] - r0 if 0 <= j < n_grid else math.inf
                if abs(d) <= reach:
                    parent[k] = i
                    a0[k] = min(max(d / rate_step, -1.0), 1.0)
                    k += 1
        if g < top:  # upshift at rc_min, then on down the new gear's ratios
            to_stop = r0 - rc_min
            first = int(math.ceil((jump_up[g] - rc_min) / spacing - 1e-9)) - 1  # first point below
            for m in moves:
                j = first - (m - 1)
                if m == 0 or j < 0:
                    continue
                dist = to_stop + (jump_up[g] - grid[j])
                if dist <= reach and since_shift[i] + dt * to_stop / dist >= dwell:
                    parent[k] = i
                    a0[k] = -min(dist / rate_step, 1.0)
                    k += 1
        if g > 0:  # downshift at rc_max, then on up the new gear's ratios
            to_stop = rc_max - r0
            first = int(math.floor((jump_down[g] - rc_min) / spacing + 1e-9)) + 1  # first point above
            for m in moves:
                j = first + (m - 1)
                if m == 0 or j >= n_grid:
                    continue
                dist = to_stop + (grid[j] - jump_down[g])
                if dist <= reach and since_shift[i] + dt * to_stop / dist >= dwell:
                    parent[k] = i
                    a0[k] = min(dist / rate_step, 1.0)
                    k += 1
    return k


def max_candidates(n_nodes: int, n_moves: int) -> int:
    """An upper bound on :func:`candidates_k`'s count for ``n_nodes`` nodes and ``n_moves`` moves."""
    return n_nodes * (4 * n_moves + 1)


@njit
def pedal_slopes_k(
    P: np.ndarray,
    E: np.ndarray,
    S: np.ndarray,
    G: np.ndarray,
    s_throttle: np.ndarray,
    s_brake: np.ndarray,
    s_fuel: np.ndarray,
) -> None:
    """Estimates of ``∂V_end/∂a₁`` (m/s per unit pedal) of each car: throttle side, brake side.

    The full-throttle torque span (WOT plus friction) through the car's ratio and efficiency over
    its effective mass, and the full-pedal brake force over the effective mass, each times ``dt``:
    only the Newton steps of :func:`solve_pedal` before it has a bracket use them. And
    ``∂fuel/∂V_end`` (kg per m/s) of a driving engine: the kinetic energy ``m_eff V ΔV`` through
    the transmission at :data:`MARGINAL_EFFICIENCY` (the screening's estimate after one trial).
    """
    r = P[V_RADIUS]
    dt = E[kn.E_DT]
    for i in range(G.shape[1]):
        gear = G[kn.G_GEAR, i]
        rc = S[itg.VARIATOR_RATIO, i]
        mass = S[kn.S_MASS, i]
        rtf = transmission_ratio_k(P, gear, rc) * P[V_RF]
        eta = transmission_efficiency_k(P, gear, rc)
        locked = G[kn.G_LOCKED, i] != 0
        inertia = P[V_IT] + (P[E_INERTIA] if locked else 0.0)
        m_eff = effective_mass_k(P, rtf, eta, inertia, mass)
        w = max(rtf * max(S[itg.SPEED, i], 0.0) / r, P[P_CLUTCH_SPEED])
        span = wot_torque_k(P, w) + friction_torque_k(P, w)
        s_throttle[i] = max(dt * span * rtf * eta / (r * m_eff), 1e-6)
        s_brake[i] = max(dt * E[kn.E_BRAKE_DECEL] * mass / m_eff, 1e-6)
        s_fuel[i] = m_eff * max(S[itg.SPEED, i], 0.0) / (eta * MARGINAL_EFFICIENCY * P[E_LHV])


@njit
def pedal_guess_k(
    P: np.ndarray,
    E: np.ndarray,
    S: np.ndarray,
    G: np.ndarray,
    a0: np.ndarray,
    parent_a0: np.ndarray,
    parent_pedal: np.ndarray,
    dv_change: float,
    s_throttle: np.ndarray,
    s_brake: np.ndarray,
    guess: np.ndarray,
) -> None:
    """A first pedal for each (state, rate): the pedal that brought the state, corrected.

    Two corrections, on the piecewise-linear model of :func:`pedal_slopes_k`: the change of the
    trace's speed step ``dv_change`` (m/s), and the change of the ratio-change inertia term
    ``I_in V ṙtf / r`` (the torque that spins the input inertia as the ratio moves) between the
    parent's rate and this one, as speed over the step.
    """
    r = P[V_RADIUS]
    dt = E[kn.E_DT]
    rate_max = E[kn.E_RATE_MAX]
    for i in range(G.shape[1]):
        gear = G[kn.G_GEAR, i]
        rc = S[itg.VARIATOR_RATIO, i]
        speed = max(S[itg.SPEED, i], 0.0)
        rtf = transmission_ratio_k(P, gear, rc) * P[V_RF]
        eta = transmission_efficiency_k(P, gear, rc)
        locked = G[kn.G_LOCKED, i] != 0
        inertia = P[V_IT] + (P[E_INERTIA] if locked else 0.0)
        m_eff = effective_mass_k(P, rtf, eta, inertia, S[kn.S_MASS, i])
        drtf = cvpst_ratio_derivative_k(rc, P[C_RG], P[C_RCG]) * gear_ratio_k(P, gear) * P[V_RF]
        d_rate = (a0[i] - parent_a0[i]) * rate_max
        ratio_dv = dt * eta * inertia * speed * drtf * d_rate * rtf / (r * r * m_eff)
        guess[i] = newton_pedal_k(parent_pedal[i], -(dv_change + ratio_dv), s_throttle[i], s_brake[i])


@dataclass(slots=True)
class PedalSolution:
    """The pedal of each (state, rate) and the env state and info at the end of its step."""

    pedal: np.ndarray
    """``a₁`` (float32), the last one tried."""
    state: EnvState
    """The cars after the step under ``(a₀, pedal)``."""
    violated: np.ndarray
    """The step broke a constraint: the engine above the redline inside it, or the belt slipping."""
    error: np.ndarray
    """End speed minus the target, m/s."""
    evaluations: int
    """Car-steps spent."""
    slope: np.ndarray
    """``∂V_end/∂a₁`` from the last two trials, m/s per unit pedal (NaN after a single trial)."""
    fuel_estimate: np.ndarray
    """The fuel (kg, cumulative) extrapolated to an end speed exactly on the target."""


@njit_inline
def newton_pedal_k(a: float, f: float, s_t: float, s_b: float) -> float:
    """Newton on the piecewise-linear model ``V(a₁)`` (slope ``s_t`` above 0, ``s_b`` below)."""
    dv = -f  # speed still to gain (> 0: more pedal)
    if dv > 0.0:
        room = -a * s_b if a < 0.0 else 0.0  # up from a brake pedal: the brake side to 0 first
        return a + dv / s_b if dv <= room else max(a, 0.0) + (dv - room) / s_t
    room = a * s_t if a > 0.0 else 0.0
    return a + dv / s_t if -dv <= room else min(a, 0.0) + (dv + room) / s_b


@njit_inline
def pedal_car_k(
    P: np.ndarray,
    E: np.ndarray,
    S0: np.ndarray,
    G0: np.ndarray,
    S: np.ndarray,
    G: np.ndarray,
    i: int,
    actions: np.ndarray,
    target: float,
    guess: float,
    s_t: float,
    s_b: float,
    tol: float,
    fuel_per_speed_guess: float,
    times: np.ndarray,
    speeds: np.ndarray,
    lengths: np.ndarray,
    obs: np.ndarray,
    reward: np.ndarray,
    ends: np.ndarray,
    info: np.ndarray,
    bad: np.ndarray,
    work: np.ndarray,
) -> tuple[float, float, int, float, float]:
    """Car ``i``'s pedal iteration (:func:`solve_pedal`) to an end speed error within ``tol``.

    Each trial restores column ``i`` of ``S``, ``G`` from ``S0``, ``G0`` and runs the env's step
    on it; on return the column holds the step of the returned pedal. Returns ``(pedal, end
    error, env steps, ∂V/∂a₁, ∂fuel/∂V)``, the two slopes from the last two trials (after a
    single one NaN and ``fuel_per_speed_guess``).
    """
    a = float(np.float32(min(max(guess, -1.0), 1.0)))
    lo, hi = -math.inf, math.inf  # pedals known short of the target / past it
    pa, pf = math.nan, math.nan
    f = math.inf
    fuel, p_fuel = math.nan, math.nan
    a_last = a
    n = 0
    for _ in range(MAX_PEDAL_ITERATIONS):
        for j in range(S.shape[0]):
            S[j, i] = S0[j, i]
        for j in range(G.shape[0]):
            G[j, i] = G0[j, i]
        actions[i, 1] = a
        kn.step_range_k(
            P, E, S, G, actions, times, speeds, lengths, obs, reward, ends, info, bad, i, i + 1, work
        )  # fmt: skip
        n += 1
        p_fuel, fuel = fuel, S[itg.FUEL, i]
        if n > 1:
            pa, pf = a_last, f
        f = S[itg.SPEED, i] - target
        a_last = a
        if abs(f) <= tol or (target <= 0.0 and f <= tol) or n == MAX_PEDAL_ITERATIONS:
            break  # (at the cap: stop on the pedal just stepped, so the state is the pedal's)
        if f < 0.0:
            lo = max(lo, a)
            if a >= 1.0:
                break  # full throttle is short: infeasible here
        else:
            hi = min(hi, a)
            if a <= -1.0:
                break
        if math.isfinite(lo) and math.isfinite(hi):
            nxt = 0.5 * (lo + hi)
            if math.isfinite(pa) and f != pf:
                sec = a - f * (a - pa) / (f - pf)
                if lo < sec < hi:
                    nxt = sec
        else:
            nxt = newton_pedal_k(a, f, s_t, s_b)
        nxt = float(np.float32(min(max(nxt, -1.0), 1.0)))
        if nxt == a:
            break  # float32 cannot split the bracket further
        a = nxt
    slope = (f - pf) / (a - pa) if n > 1 and a != pa else math.nan
    if n > 1 and f != pf:
        fuel_per_speed = (fuel - p_fuel) / (f - pf)
    else:  # one trial: the engine's marginal fuel for the kinetic energy (none on overrun or brake)
        fuel_per_speed = fuel_per_speed_guess if a > 0.0 else 0.0
    return a, f, n, slope, fuel_per_speed


@njit_parallel
def solve_pedal_k(
    P: np.ndarray,
    E: np.ndarray,
    S0: np.ndarray,
    G0: np.ndarray,
    S: np.ndarray,
    G: np.ndarray,
    actions: np.ndarray,
    target: float,
    guess: np.ndarray,
    times: np.ndarray,
    speeds: np.ndarray,
    lengths: np.ndarray,
    obs: np.ndarray,
    reward: np.ndarray,
    ends: np.ndarray,
    info: np.ndarray,
    bad: np.ndarray,
    over_row: int,
    slip_row: int,
    tol: float,
    s_t: np.ndarray,
    s_b: np.ndarray,
    s_f: np.ndarray,
    pedal: np.ndarray,
    error: np.ndarray,
    violated: np.ndarray,
    slope: np.ndarray,
    fuel_estimate: np.ndarray,
) -> int:
    """:func:`pedal_car_k` for every car, on Numba's threads; returns the env steps spent.

    ``S``, ``G`` (copies of the start ``S0``, ``G0``) and the step's outputs ``obs`` … ``bad``
    (as :func:`cvpst_gym.envs.kernel.step_k` takes them) receive each car's last trial; every car
    writes only its own column, so the threads share the arrays.
    """
    n = G0.shape[1]
    n_chunks = (n + CHUNK - 1) // CHUNK
    steps = np.zeros(n_chunks, dtype=np.int64)
    for c in numba.prange(n_chunks):
        work = kn.work_k(E)  # the chunk's scratch (each thread its own)
        for i in range(c * CHUNK, min((c + 1) * CHUNK, n)):
            a, f, k, dv_da, dfuel_dv = pedal_car_k(
                P, E, S0, G0, S, G, i, actions, target, guess[i], s_t[i], s_b[i], tol, s_f[i], times, speeds,
                lengths, obs, reward, ends, info, bad, work,
            )  # fmt: skip
            pedal[i] = a
            error[i] = f
            slope[i] = dv_da
            fuel_estimate[i] = S[itg.FUEL, i] - dfuel_dv * f
            violated[i] = info[over_row, i] > 0.0 or info[slip_row, i] != 0.0
            steps[c] += k
    return int(steps.sum())


def solve_pedal(
    params: EnvParams,
    start: EnvState,
    a0: np.ndarray,
    target: float,
    guess: np.ndarray,
    tol: float = SPEED_TOLERANCE,
    slope: np.ndarray | None = None,
    parent_a0: np.ndarray | None = None,
    dv_change: float = 0.0,
) -> PedalSolution:
    """The pedal ``a₁`` that ends each car's step at ``target`` (m/s) under its ratio rate ``a₀``.

    Every trial is one env step (float32 actions, as a replay sends them). Before a bracket is
    known, Newton on the piecewise-linear model of :func:`pedal_slopes_k` (or on ``slope``,
    ``∂V/∂a₁`` per car where finite), from ``guess``; then the secant through the last two trials
    when it falls inside the bracket, else bisection. A car stops when its end speed is within
    ``tol`` (at a stop, ``target`` 0: at or below it), when its pedal is pinned at ±1 and still
    short (infeasible), or when float32 cannot split its bracket further. With ``parent_a0``
    (the rate each state was reached with), ``guess`` is that step's pedal, corrected by
    :func:`pedal_guess_k` for this step's rate and the trace's change of speed step ``dv_change``.
    """
    n = start.n
    k = params.kernel
    s_t = np.empty(n)
    s_b = np.empty(n)
    s_f = np.empty(n)
    pedal_slopes_k(k.powertrain, k.env, start.S, start.G, s_t, s_b, s_f)
    if parent_a0 is not None:
        corrected = np.empty(n)
        pedal_guess_k(
            k.powertrain, k.env, start.S, start.G, np.asarray(a0, dtype=np.float64),
            np.asarray(parent_a0, dtype=np.float64), np.asarray(guess, dtype=np.float64), float(dv_change),
            s_t, s_b, corrected,
        )  # fmt: skip
        guess = corrected
    if slope is not None:
        given = np.isfinite(slope) & (slope > 0.0)
        s_t[given] = s_b[given] = slope[given]
    end = start.copy()
    actions = np.zeros((n, 2))
    actions[:, 0] = np.asarray(a0, dtype=np.float32)
    keys = params.info_keys()
    pedal = np.empty(n)
    error = np.empty(n)
    violated = np.empty(n, dtype=np.bool_)
    dv_da = np.empty(n)
    fuel = np.empty(n)
    steps = solve_pedal_k(
        k.powertrain, k.env, start.S, start.G, end.S, end.G, actions, float(target),
        np.ascontiguousarray(guess, dtype=np.float64), k.times, k.speeds, k.lengths,
        np.empty((n, k.n_obs), dtype=np.float32), np.empty(n), np.empty((2, n), dtype=np.bool_),
        np.empty((len(k.info_keys), n)), np.empty(n, dtype=np.int64),
        keys.index("constraint_overspeed"), keys.index("belt_slip"), float(tol), s_t, s_b, s_f, pedal, error,
        violated, dv_da, fuel,
    )  # fmt: skip
    return PedalSolution(pedal.astype(np.float32), end, violated, error, steps, dv_da, fuel)


@dataclass(slots=True)
class _Stage:
    """The nodes kept after one stage: where each came from and the action that brought it."""

    parent: np.ndarray
    actions: np.ndarray


def bucket_keys(grid: Grid, state: EnvState, dwell: float) -> np.ndarray:
    """The DP node of each car: ``(gear, nearest grid ratio, dwell bucket)`` as one integer."""
    n_ratio = grid.ratios.size
    idx = np.clip(np.rint((state.S[itg.VARIATOR_RATIO] - grid.ratios[0]) / grid.spacing), 0, n_ratio - 1)
    bucket = (state.S[kn.S_SINCE_SHIFT] >= dwell).astype(np.int64)
    return ((state.G[kn.G_GEAR] * n_ratio + idx.astype(np.int64)) * grid.n_buckets + bucket).astype(np.int64)


def _cars(state: EnvState, idx: np.ndarray) -> EnvState:
    """The cars ``idx`` of ``state`` (a copy)."""
    return EnvState(state.S[:, idx], state.G[:, idx])


def _best_per_key(keys: np.ndarray, cost: np.ndarray) -> np.ndarray:
    """Index of the cheapest entry of each distinct key."""
    order = np.lexsort((cost, keys))
    first = np.ones(order.size, dtype=bool)
    first[1:] = keys[order[1:]] != keys[order[:-1]]
    return order[first]


def targets(params: EnvParams, state: EnvState, n_steps: int) -> np.ndarray:
    """The trace speed (m/s) at the end of each of the ``n_steps`` steps of car 0's episode."""
    t = state.S[kn.S_OFFSET, 0] + state.S[kn.S_TIME, 0] + params.dt * np.arange(1, n_steps + 1)
    return params.task.speed_at(np.full(n_steps, state.G[kn.G_CYCLE, 0]), t)


@dataclass(slots=True)
class Frontier:
    """The DP's nodes at a stage: the actual env state of each and the action that reached it."""

    state: EnvState
    pedal: np.ndarray
    """``a₁`` (float32) of the step into each node (0 at reset): the next pedal's first guess."""
    rate: np.ndarray
    """``a₀`` (float32) of that step."""


def decisions(params: EnvParams, grid: Grid, nodes: EnvState) -> tuple[np.ndarray, np.ndarray]:
    """Every node's decisions (:func:`candidates_k`): ``(parent node, a₀ float32)``."""
    parent = np.empty(max_candidates(nodes.n, grid.moves.size), dtype=np.int64)
    a0 = np.empty(parent.size, dtype=np.float32)
    m = candidates_k(
        grid.ratios, grid.moves, grid.jump_up, grid.jump_down, grid.rate_step, params.min_dwell, params.dt,
        nodes.S[itg.VARIATOR_RATIO], nodes.G[kn.G_GEAR], nodes.S[kn.S_SINCE_SHIFT], nodes.S[itg.SPEED],
        parent, a0,
    )  # fmt: skip
    return parent[:m], a0[:m]


def stage(
    params: EnvParams,
    grid: Grid,
    frontier: Frontier,
    target: float,
    dv_change: float,
    screen_tolerance: float = SCREEN_TOLERANCE,
) -> tuple[_Stage, Frontier, dict[str, int]]:
    """One DP stage: every decision from every node, the cheapest arrival kept per node.

    Screening: each decision's pedal is solved to ``screen_tolerance`` and its fuel
    extrapolated to the trace; per node the decision of least such fuel wins, and only the winners
    are solved to :data:`SPEED_TOLERANCE` (their fuel, exactly the env's, is what the DP carries).
    If no decision tracks the trace within the constraints, every decision is solved fully and
    the closest ones are kept (counted as ``untracked``).
    """
    dwell = params.min_dwell
    parent, a0 = decisions(params, grid, frontier.state)
    start = _cars(frontier.state, parent)
    screen = solve_pedal(
        params, start, a0, target, frontier.pedal[parent], screen_tolerance, None, frontier.rate[parent],
        dv_change,
    )  # fmt: skip
    win = np.flatnonzero(~screen.violated & (np.abs(screen.error) <= screen_tolerance))
    win = win[_best_per_key(bucket_keys(grid, _cars(screen.state, win), dwell), screen.fuel_estimate[win])]
    slope = screen.slope[win]
    newton = np.where(np.isfinite(slope) & (slope > 0), slope, np.inf)  # one step on the measured slope
    guess = screen.pedal[win] - screen.error[win] / newton
    sol = solve_pedal(params, _cars(start, win), a0[win], target, guess, SPEED_TOLERANCE, slope)
    counts = {"car_steps": screen.evaluations + sol.evaluations, "candidates": parent.size, "untracked": 0}
    ok = ~sol.violated & (np.abs(sol.error) <= ACCEPT_TOLERANCE)
    if not ok.any():  # nothing tracks: keep the closest within the constraints
        win = np.arange(parent.size)
        sol = solve_pedal(params, start, a0, target, frontier.pedal[parent])
        counts["car_steps"] += sol.evaluations
        counts["untracked"] = 1
        err = np.where(sol.violated, np.inf, np.abs(sol.error))
        ok = err <= err.min() + ACCEPT_TOLERANCE
    cand = np.flatnonzero(ok)
    keep = cand[_best_per_key(bucket_keys(grid, _cars(sol.state, cand), dwell), sol.state.S[itg.FUEL, cand])]
    rate, pedal = a0[win][keep], sol.pedal[keep]
    record = _Stage(parent[win][keep], np.stack([rate, pedal], axis=1))
    return record, Frontier(_cars(sol.state, keep), pedal, rate), counts


def run_dp(
    params: EnvParams,
    grid: Grid,
    progress: Callable[[int, int], None] | None = None,
    screen_tolerance: float = SCREEN_TOLERANCE,
) -> dict[str, Any]:
    """Forward DP from the env's reset over the whole episode (module docstring); the best path.

    ``screen_tolerance`` is the screening pass's (:func:`stage`); at :data:`SPEED_TOLERANCE` every
    decision competes on its fully solved fuel.

    Returns a dict with the actions ``(T, 2)`` float32, the fuel (g), the end state of the path,
    and counters (nodes, decisions, car-steps, stages where no decision tracked the trace).
    """
    state, _, _ = reset_batch(params, [np.random.default_rng(0)])
    n_steps = int(round(state.S[kn.S_HORIZON, 0] / params.dt))
    v_target = targets(params, state, n_steps)
    fuel0 = float(state.S[itg.FUEL, 0])
    frontier = Frontier(state, np.zeros(1, dtype=np.float32), np.zeros(1, dtype=np.float32))
    v_before = np.concatenate([[state.S[itg.SPEED, 0]] * 2, v_target])  # v_before[t + 1]: at step t's start
    stages: list[_Stage] = []
    node_counts = np.empty(n_steps, dtype=np.int64)
    totals = {"car_steps": 0, "candidates": 0, "untracked": 0}
    for t in range(n_steps):
        v = float(v_target[t])
        dv_change = v - 2.0 * v_before[t + 1] + v_before[t]
        record, frontier, counts = stage(params, grid, frontier, v, dv_change, screen_tolerance)
        stages.append(record)
        for key, value in counts.items():
            totals[key] += value
        node_counts[t] = frontier.state.n
        if progress is not None:
            progress(t + 1, n_steps)
    state = frontier.state
    best = int(np.argmin(state.S[itg.FUEL]))
    actions = np.empty((n_steps, 2), dtype=np.float32)
    node = best
    for t in range(n_steps - 1, -1, -1):
        actions[t] = stages[t].actions[node]
        node = int(stages[t].parent[node])
    return {
        "actions": actions,
        "fuel_g": (float(state.S[itg.FUEL, best]) - fuel0) * 1000.0,
        "end_state": EnvState(state.S[:, [best]], state.G[:, [best]]),
        "nodes_mean": float(node_counts.mean()),
        "nodes_max": int(node_counts.max()),
        "car_steps": totals["car_steps"],
        "candidates": totals["candidates"],
        "untracked_stages": totals["untracked"],
        "n_steps": n_steps,
    }


ASSUMPTIONS = (
    "stages of one env step (dt), the cycle's trace imposed at every step end (pedal solved to 1e-5 m/s)",
    "stage model: the env's own compiled step (the kernel of cvpst_gym.envs.state.step_batch), float32 "
    "actions as a replay sends them",
    "DP state: step-up gear x variator ratio grid x shift dwell (running or passed); the dwell clock "
    "itself is carried exactly in each node's state and enforced by the env",
    "each node carries the actual env state of its best path (not snapped to the grid); rates are aimed "
    "from it at grid points, so the value is the fuel of a real env trajectory",
    "decisions: constant ratio rate per step to a grid point within rc_rate_max*dt, in the same gear "
    "or through the env's automatic shift at a variator stop once the dwell has passed; moves of "
    "0-3 grid points, then a geometric ladder (5, 8, 12, 20 at 101 points)",
    "screening: every decision's pedal solved to 1e-3 m/s and its fuel extrapolated to the trace "
    "decides each node's winner; only winners are solved to 1e-5 m/s",
    "pedal not optimised: the one that follows the trace (throttle, or brake when even a closed "
    "throttle is too much)",
    "constraints from the env's monitor: engine <= redline inside every step, belt torque <= "
    "capacity; throttle <= 1",
    "standstill and launch from rest: ratio rate 0 (the ratio cannot move at rest), the env's clutch launch",
    "not optimised: anything off the trace (no speed deviation within the band), the start state (env reset)",
    "lower_bound is the DP's value on its grid (up to screening); being the fuel of an actual env "
    "trajectory it bounds the true optimum from above, not below",
)
"""What the DP imposes and what it leaves out (also in the result's ``assumptions``)."""


def optimize_cycle(
    cycle: str,
    *,
    env_kwargs: dict[str, Any] | None = None,
    n_ratio: int = 101,
    progress: Callable[[int, int], None] | None = None,
) -> dict[str, Any]:
    """The fuel optimum of ``cvpst_gym/Cycle-v0`` on ``cycle`` by DP (module docstring).

    Args:
        cycle: The cycle (a shipped name or a CSV path), as the env's ``cycle`` keyword.
        env_kwargs: Further env keywords (``window_s``, ``payload_kg``, ...), as for ``gym.make``.
        n_ratio: Variator ratio grid points (rc_min … rc_max, both step-up gears).
        progress: Called as ``progress(stage, n_stages)`` after each stage.

    Returns:
        ``actions`` ``(T, 2)`` float32 (replay them from reset with
        :func:`agents.optimize.replay.replay`), ``lower_bound`` (the DP's fuel, g), ``fuel_g``
        (the same), ``assumptions``, ``grid``, ``timings`` (wall and CPU seconds over all threads;
        the CPU time is what other work on a shared machine does not inflate) and DP counters.
    """
    kwargs = {"cycle": cycle, **(env_kwargs or {})}
    kwargs.pop("render_mode", None)
    if kwargs.setdefault("task", "cycle") != "cycle":
        raise ValueError(f"optimize_cycle needs task='cycle' (Cycle-v0), got task={kwargs['task']!r}")
    params = make_params(**kwargs)
    grid = Grid.build(params, n_ratio)
    t0, c0 = time.perf_counter(), time.process_time()
    out = run_dp(params, grid, progress)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    end = out.pop("end_state")
    return {
        "actions": out.pop("actions"),
        "lower_bound": out["fuel_g"],
        **out,
        "distance_m": float(end.S[itg.DISTANCE, 0]),
        "assumptions": list(ASSUMPTIONS),
        "grid": {
            "n_ratio": int(grid.ratios.size),
            "rc_min": float(grid.ratios[0]),
            "rc_max": float(grid.ratios[-1]),
            "n_gears": int(params.powertrain.n_gears),
            "moves": grid.moves.tolist(),
            "dwell_buckets": grid.n_buckets,
            "dt_s": params.dt,
        },
        "timings": {"dp_s": wall, "dp_cpu_s": cpu},
    }
