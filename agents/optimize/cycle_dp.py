"""Cycle-v0's fuel optimum over a whole drive cycle, by dynamic programming on the env's own step.

The speed trace is imposed: at every 0.1 s stage the car must end on the trace. What is left to
choose is the variator ratio (and with it the step-up gear): the DP state is

    step-up gear × variator ratio on a grid (``n_ratio`` points, rc_min … rc_max) × shift-dwell bucket,

and a stage's decision is a constant ratio rate (the env's action ``a₀``) that ends the step on a
grid point of the same gear, or, through a step-up shift at a variator stop, of the other gear
(the env shifts by itself at the stops once the dwell has passed: eq. 5-13 resets the ratio so
that the total ratio is continuous, and the rate carries on in the new gear). For each (state,
rate) the pedal ``a₁`` that ends the step on the trace is solved (a safeguarded Newton/secant
iteration on a batch, :func:`solve_pedal`). The stage cost is the fuel of the step.

**The stage model is the env's own compiled step** (:func:`cvpst_gym.envs.state.step_batch`, on
a batch of :class:`~cvpst_gym.envs.state.EnvState` cars), so clutch lock-up, shifts, the idle
floor, the overrun fuel cut and every located event are the env's. And the DP never snaps a
state onto its grid: each grid node carries the **actual** env state of the best path that
reached it (ratio, dwell clock, clutch, rev limiter, distance, fuel), and the next stage's rates
are computed from that actual ratio to the grid targets. Nodes are only the bins in which paths
compete. Hence the DP's value is the fuel of a real trajectory of the env under float32 actions
(the replay's precision): replaying the returned actions from reset reproduces it to round-off
(the pitfall of the earlier study, a stage model that errs on steps straddling clutch lock-up or
a shift, cannot occur). The price is that two paths in one bin are not quite the same state (a
ratio off the grid after a shift, a dwell clock inside its 0.1 s bucket); the one with less fuel
so far wins, as in any DP on a grid.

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

import numpy as np

from cvpst_gym import integrate as itg
from cvpst_gym.envs import kernel as kn
from cvpst_gym.envs.params import EnvParams, make_params
from cvpst_gym.envs.state import EnvState, reset_batch, step_batch
from cvpst_gym.physics.cvpst import C_RC_MAX, C_RC_MIN
from cvpst_gym.physics.engine import E_INERTIA, friction_torque_k, wot_torque_k
from cvpst_gym.physics.jit import njit
from cvpst_gym.physics.vehicle import V_IT, V_RADIUS, V_RF, effective_mass_k
from cvpst_gym.powertrain import (
    P_CLUTCH_SPEED,
    P_N_GEARS,
    transmission_efficiency_k,
    transmission_ratio_k,
    variator_ratio_for_total_k,
)

SPEED_TOLERANCE = 1e-6
"""End-of-step speed error (m/s) at which the pedal iteration stops (3.6e-6 km/h)."""
ACCEPT_TOLERANCE = 1e-4
"""Largest end-of-step speed error (m/s) a stage may keep (when float32 pedals cannot do better)."""
MAX_PEDAL_ITERATIONS = 10
"""Env steps per (state, rate) at most in the pedal iteration."""


@dataclass(frozen=True, slots=True)
class Grid:
    """The DP's grid: variator ratios, dwell buckets and the ratio the shifts land on."""

    ratios: np.ndarray
    """Variator ratio grid points, rc_min … rc_max (the same in every step-up gear)."""
    n_buckets: int
    """Dwell buckets: ``k`` = ``k`` whole steps since the last shift, the last one = the dwell passed."""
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
        return cls(
            ratios=np.linspace(rc_min, rc_max, int(n_ratio)),
            n_buckets=int(math.ceil(params.min_dwell / params.dt - 1e-9)) + 1,
            rate_step=params.rc_rate_max * params.dt,
            jump_up=up,
            jump_down=down,
        )

    @property
    def spacing(self) -> float:
        """Distance between grid points."""
        return float(self.ratios[1] - self.ratios[0])


@njit
def _jump_k(P: np.ndarray, gear: int, new_gear: int, rc: float) -> float:
    """The variator ratio in ``new_gear`` with the total ratio of ``rc`` in ``gear`` (eq. 5-13)."""
    total = transmission_ratio_k(P, gear, rc) * P[V_RF]
    return min(max(variator_ratio_for_total_k(P, new_gear, total), P[C_RC_MIN]), P[C_RC_MAX])


@njit
def candidates_k(
    grid: np.ndarray,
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
    """Every node's ratio-rate decisions into ``parent`` and ``a₀`` (float32); returns how many.

    From a node at ratio ``rc`` (its actual ratio) in gear ``g``: each grid point of gear ``g``
    within one step's reach (``|Δrc| ≤ rc_rate_max dt``), and, where the dwell has passed by the
    time the rate reaches the stop, each grid point of the neighbouring gear beyond the ratio the
    shift lands on that the same rate reaches by the end of the step. A car at rest has one
    decision, ``a₀ = 0`` (the ratio cannot move at standstill).
    """
    n_grid = grid.size
    rc_min, rc_max = grid[0], grid[n_grid - 1]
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
        for j in range(n_grid):
            d = grid[j] - r0
            if abs(d) <= reach:
                parent[k] = i
                a0[k] = min(max(d / rate_step, -1.0), 1.0)
                k += 1
        if g < top:  # upshift at rc_min, then on down the new gear's ratios
            to_stop = r0 - rc_min
            for j in range(n_grid):
                after = jump_up[g] - grid[j]
                dist = to_stop + after
                if after > 0.0 and dist <= reach and since_shift[i] + dt * to_stop / dist >= dwell:
                    parent[k] = i
                    a0[k] = -min(dist / rate_step, 1.0)
                    k += 1
        if g > 0:  # downshift at rc_max, then on up the new gear's ratios
            to_stop = rc_max - r0
            for j in range(n_grid):
                after = grid[j] - jump_down[g]
                dist = to_stop + after
                if after > 0.0 and dist <= reach and since_shift[i] + dt * to_stop / dist >= dwell:
                    parent[k] = i
                    a0[k] = min(dist / rate_step, 1.0)
                    k += 1
    return k


def max_candidates(n_nodes: int, n_ratio: int) -> int:
    """An upper bound on :func:`candidates_k`'s count for ``n_nodes`` nodes."""
    return n_nodes * (3 * n_ratio + 1)


@njit
def pedal_slopes_k(
    P: np.ndarray, E: np.ndarray, S: np.ndarray, G: np.ndarray, s_throttle: np.ndarray, s_brake: np.ndarray
) -> None:
    """Estimates of ``∂V_end/∂a₁`` (m/s per unit pedal) of each car: throttle side, brake side.

    The full-throttle torque span (WOT plus friction) through the car's ratio and efficiency over
    its effective mass, and the full-pedal brake force over the effective mass, each times ``dt``:
    only the Newton steps of :func:`solve_pedal` before it has a bracket use them.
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


def _newton(a: np.ndarray, f: np.ndarray, s_t: np.ndarray, s_b: np.ndarray) -> np.ndarray:
    """Newton on the piecewise-linear model ``V(a₁)`` (slope ``s_t`` above 0, ``s_b`` below)."""
    dv = -f  # speed still to gain (> 0: more pedal)
    out = np.empty_like(a)
    up = dv > 0
    # Going up from a brake pedal: first the brake side up to 0, then the throttle side.
    room_b = np.where(a < 0, -a * s_b, 0.0)
    out[up] = np.where(
        dv[up] <= room_b[up], a[up] + dv[up] / s_b[up], np.maximum(a[up], 0.0) + (dv[up] - room_b[up]) / s_t[up]
    )
    dn = ~up
    room_t = np.where(a > 0, a * s_t, 0.0)
    out[dn] = np.where(
        -dv[dn] <= room_t[dn], a[dn] + dv[dn] / s_t[dn], np.minimum(a[dn], 0.0) + (dv[dn] + room_t[dn]) / s_b[dn]
    )
    return out


def solve_pedal(
    params: EnvParams,
    start: EnvState,
    a0: np.ndarray,
    target: float,
    guess: np.ndarray,
) -> PedalSolution:
    """The pedal ``a₁`` that ends each car's step at ``target`` (m/s) under its ratio rate ``a₀``.

    Every trial is one env step of the cars still iterating (float32 actions, as a replay sends
    them). Before a bracket is known, Newton on the piecewise-linear model of
    :func:`pedal_slopes_k`, from ``guess``; then the secant through the last two trials when it
    falls inside the bracket, else bisection. A car stops when its end speed is within
    :data:`SPEED_TOLERANCE` (at a stop, ``target`` 0: at or below it), when its pedal is pinned at
    ±1 and still short (infeasible), or when float32 cannot split its bracket further.
    """
    n = start.n
    k = params.kernel
    s_t = np.empty(n)
    s_b = np.empty(n)
    pedal_slopes_k(k.powertrain, k.env, start.S, start.G, s_t, s_b)
    a = np.clip(guess, -1.0, 1.0).astype(np.float32)
    lo = np.full(n, -np.inf)  # largest pedal known short of the target
    hi = np.full(n, np.inf)  # smallest pedal known past it
    prev_a = np.full(n, np.nan)
    prev_f = np.full(n, np.nan)
    end_S = np.empty_like(start.S)
    end_G = np.empty_like(start.G)
    keys = params.info_keys()
    over_row, slip_row = keys.index("constraint_overspeed"), keys.index("belt_slip")
    violated = np.zeros(n, dtype=bool)
    error = np.full(n, np.inf)
    pedal = a.copy()
    active = np.arange(n)
    a0_32 = np.asarray(a0, dtype=np.float32)
    evaluations = 0
    for _ in range(MAX_PEDAL_ITERATIONS):
        if active.size == 0:
            break
        trial = EnvState(start.S[:, active], start.G[:, active])
        act = np.stack([a0_32[active], a[active]], axis=1)
        rows = step_batch(params, trial, act)[5]
        evaluations += active.size
        f = trial.S[itg.SPEED] - target
        end_S[:, active] = trial.S
        end_G[:, active] = trial.G
        error[active] = f
        pedal[active] = a[active]
        violated[active] = (rows[over_row] > 0.0) | (rows[slip_row] != 0.0)
        done = (np.abs(f) <= SPEED_TOLERANCE) | ((target <= 0.0) & (f <= SPEED_TOLERANCE))
        ai = a[active].astype(np.float64)
        short = f < 0
        lo_i = np.where(short, np.maximum(lo[active], ai), lo[active])
        hi_i = np.where(short, hi[active], np.minimum(hi[active], ai))
        lo[active], hi[active] = lo_i, hi_i
        pinned = (short & (ai >= 1.0)) | (~short & (ai <= -1.0))
        bracket = np.isfinite(lo_i) & np.isfinite(hi_i)
        nxt = _newton(ai, f, s_t[active], s_b[active])
        pa, pf = prev_a[active], prev_f[active]
        with np.errstate(divide="ignore", invalid="ignore"):
            sec = ai - f * (ai - pa) / (f - pf)
        inside = bracket & np.isfinite(sec) & (sec > lo_i) & (sec < hi_i)
        mid = 0.5 * (lo_i + hi_i)
        nxt = np.where(bracket, np.where(inside, sec, mid), nxt)
        nxt32 = np.clip(nxt, -1.0, 1.0).astype(np.float32)
        stalled = nxt32 == a[active]
        prev_a[active], prev_f[active] = ai, f
        a[active] = nxt32
        active = active[~(done | pinned | stalled)]
    return PedalSolution(pedal, EnvState(end_S, end_G), violated, error, evaluations)


@dataclass(slots=True)
class _Stage:
    """The nodes kept after one stage: where each came from and the action that brought it."""

    parent: np.ndarray
    actions: np.ndarray


def bucket_keys(grid: Grid, state: EnvState, dt: float) -> np.ndarray:
    """The DP node of each car: ``(gear, nearest grid ratio, dwell bucket)`` as one integer."""
    n_ratio = grid.ratios.size
    idx = np.clip(np.rint((state.S[itg.VARIATOR_RATIO] - grid.ratios[0]) / grid.spacing), 0, n_ratio - 1)
    since = state.S[kn.S_SINCE_SHIFT]
    last = grid.n_buckets - 1
    bucket = np.where(np.isfinite(since), np.minimum(np.floor(since / dt + 1e-6), last), last)
    return ((state.G[kn.G_GEAR] * n_ratio + idx.astype(np.int64)) * grid.n_buckets + bucket).astype(np.int64)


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


def run_dp(
    params: EnvParams,
    grid: Grid,
    progress: Callable[[int, int], None] | None = None,
) -> dict[str, Any]:
    """Forward DP from the env's reset over the whole episode (module docstring); the best path.

    Returns a dict with the actions ``(T, 2)`` float32, the fuel (g), the end speed errors of the
    path, and counters (nodes, car-steps, stages where no decision tracked the trace).
    """
    state, _, _ = reset_batch(params, [np.random.default_rng(0)])
    n_steps = int(round(state.S[kn.S_HORIZON, 0] / params.dt))
    v_target = targets(params, state, n_steps)
    fuel0 = float(state.S[itg.FUEL, 0])
    pedal = np.zeros(1, dtype=np.float32)
    stages: list[_Stage] = []
    node_counts = np.empty(n_steps, dtype=np.int64)
    car_steps = 0
    untracked = 0
    dwell, dt = params.min_dwell, params.dt
    for t in range(n_steps):
        n_nodes = state.n
        parent = np.empty(max_candidates(n_nodes, grid.ratios.size), dtype=np.int64)
        a0 = np.empty(parent.size, dtype=np.float32)
        m = candidates_k(
            grid.ratios, grid.jump_up, grid.jump_down, grid.rate_step, dwell, dt,
            state.S[itg.VARIATOR_RATIO], state.G[kn.G_GEAR], state.S[kn.S_SINCE_SHIFT],
            state.S[itg.SPEED], parent, a0,
        )  # fmt: skip
        parent, a0 = parent[:m], a0[:m]
        start = EnvState(state.S[:, parent], state.G[:, parent])
        sol = solve_pedal(params, start, a0, float(v_target[t]), pedal[parent])
        car_steps += sol.evaluations
        ok = ~sol.violated & (np.abs(sol.error) <= ACCEPT_TOLERANCE)
        if not ok.any():  # nothing tracks: keep the closest within the constraints (counted)
            untracked += 1
            err = np.where(sol.violated, np.inf, np.abs(sol.error))
            ok = err <= err.min() + ACCEPT_TOLERANCE
        cand = np.flatnonzero(ok)
        end = EnvState(sol.state.S[:, cand], sol.state.G[:, cand])
        keep = cand[_best_per_key(bucket_keys(grid, end, dt), end.S[itg.FUEL])]
        actions = np.stack([a0[keep], sol.pedal[keep]], axis=1)
        stages.append(_Stage(parent[keep], actions))
        state = EnvState(sol.state.S[:, keep], sol.state.G[:, keep])
        pedal = sol.pedal[keep]
        node_counts[t] = keep.size
        if progress is not None:
            progress(t + 1, n_steps)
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
        "car_steps": int(car_steps),
        "untracked_stages": int(untracked),
        "n_steps": n_steps,
    }


ASSUMPTIONS = (
    "stages of one env step (dt), the cycle's trace imposed at every step end (pedal solved, |error| <= 1e-4 m/s)",
    "stage model: the env's own compiled step (cvpst_gym.envs.state.step_batch), float32 actions as replayed",
    "DP state: step-up gear x variator ratio grid x shift-dwell bucket (whole steps since the last shift)",
    "each node carries the actual env state of its best path (not snapped to the grid); rates are aimed "
    "from it at grid points, so the value is the fuel of a real env trajectory",
    "decisions: constant ratio rate per step to a grid point within rc_rate_max*dt, in the same gear "
    "or through the env's automatic shift at a variator stop once the dwell has passed",
    "pedal not optimised: the one that follows the trace (throttle, or brake when even a closed "
    "throttle is too much)",
    "constraints from the env's monitor: engine <= redline inside every step, belt torque <= capacity, throttle <= 1",
    "standstill and launch from rest: ratio rate 0 (the ratio cannot move at rest), the env's clutch launch",
    "not optimised: anything off the trace (no speed deviation within the band), the start state (env reset)",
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
        (the same), ``assumptions``, ``grid``, ``timings`` and DP counters.
    """
    kwargs = {"cycle": cycle, **(env_kwargs or {})}
    kwargs.pop("render_mode", None)
    params = make_params(task="cycle", **kwargs)
    grid = Grid.build(params, n_ratio)
    t0 = time.perf_counter()
    out = run_dp(params, grid, progress)
    wall = time.perf_counter() - t0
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
            "dwell_buckets": grid.n_buckets,
            "dt_s": params.dt,
        },
        "timings": {"dp_s": wall},
    }
