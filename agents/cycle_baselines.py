"""Baseline driver for ``cvpst_gym/Cycle-v0``: PI + feedforward on the pedal, E-line on the ratio.

A PI speed tracker with feedforward drives the pedal and the best-efficiency operating line sets the
ratio, acting through SB3's ``predict``.

:class:`CycleTracker` reads only the observation (unscaled with the env's published observation
table, :func:`cvpst_gym.envs.params.observation_table`) and the env's public parameters (the car's
data sheet: mass, drag, wheel radius, engine curves). Per step, for each car:

1. **Demand.** The previewed target acceleration ``a_ff = Vt(+1 s) − Vt(now)`` (the traces are
   linear between 1 Hz samples) plus PI on the speed error ``e = Vt − V``:
   ``a* = a_ff + kp e + ki ∫e dt``. The wheel force that gives it is
   ``F = m_eff a* + R(V, grade)`` (road load at the configured wind and payload; ``m_eff`` with the
   rotating inertias at the current ratio, physics/vehicle.py).
2. **Ratio.** The engine power ``P = F V / η`` sets the engine speed on the best-efficiency line
   (:func:`cvpst_gym.physics.engine.best_efficiency_line`); the total ratio that puts the engine
   there, ``rtf* = ω*(P) r / V``, gives the variator ratio in the current step-up gear and the rate
   action that reaches it in one step (as :class:`cvpst_gym.envs.baselines.EngineSpeedTracker`).
   The step-up gearbox shifts by itself at the variator stops; a 3 % hysteresis on ``rtf*`` keeps
   the controller from hunting across the narrow overlap of the two gears. While the launch clutch
   slips the variator goes to its largest ratio.
3. **Pedal.** The engine torque for ``F`` through the current ratio and efficiency (plus the
   ratio-change inertia term of the rate just chosen) maps to throttle between the motoring and
   the WOT torque; where even the closed-throttle engine braking pushes too hard the pedal is the
   friction brake for the difference (as a fraction of the env's full-pedal force). At a standstill
   target the brake holds the car.

**Controller state.** The PI integral is kept per environment. It is SB3's ``state``: ``predict``
returns it and takes it back (``evaluate_policy`` does this), and rows with ``episode_start``
True restart from 0. Called without ``state``, the tracker keeps it itself (one row per env of the
batch it sees); call :meth:`reset` at the start of each episode in that case. The integral is
frozen while the pedal saturates or the car stands, and clamped to ±``integral_limit``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from cvpst_gym.envs import kernel as kn
from cvpst_gym.envs import state as state_mod
from cvpst_gym.envs.observation import KIND_COUNT, KIND_FLAG, info_kinds
from cvpst_gym.envs.params import EnvParams
from cvpst_gym.envs.policy import ObservationPolicy
from cvpst_gym.envs.tasks import FollowCycle
from cvpst_gym.physics import engine as eng
from cvpst_gym.physics.cvpst import C_RC_MAX, C_RC_MIN, C_RCG, C_RG, cvpst_ratio_derivative_k
from cvpst_gym.physics.engine import friction_torque_k, wot_torque_k
from cvpst_gym.physics.jit import njit, njit_inline, unmanaged
from cvpst_gym.physics.vehicle import V_RADIUS, V_RF, effective_mass_k, road_load_k
from cvpst_gym.powertrain import (
    P_CLUTCH_SPEED,
    P_N_GEARS,
    gear_ratio_k,
    transmission_efficiency_k,
    transmission_ratio_k,
    variator_ratio_for_total_k,
)  # fmt: skip

_NAMES = {
    "speed": "speed",
    "rc": "variator_ratio",
    "gear": "step_up_gear",
    "target": "target_speed",
    "grade": "grade",
    "target_1s": "target_speed_1s",
}
"""Observation entries the tracker reads (the order of its column vector)."""
X_SPEED, X_RC, X_GEAR, X_TARGET, X_GRADE, X_TARGET_1S = range(6)

# The tracker's parameter vector (built once by CycleTracker; layout T_*).
T_KP, T_KI, T_LIMIT, T_HYSTERESIS, T_AIM_LOW, T_AIM_HIGH, T_DT, T_RATE_MAX = range(8)
T_RATE_STEP, T_MASS, T_WIND, T_FULL_BRAKE, T_INPUT_INERTIA, T_SLIP_SPEED, T_HYSTERESIS_UP = range(8, 15)
N_T = 15


class CycleTracker(ObservationPolicy):
    """PI + feedforward speed tracker on the pedal, best-efficiency line on the ratio.

    The control law runs compiled, one car at a time (:func:`tracker_k`), on the physics kernels
    the env steps with (ratios, efficiency, effective mass, road load, engine torques): one
    implementation of every formula, and no per-call NumPy work on one-element arrays. SB3's
    ``predict`` is :class:`~cvpst_gym.envs.policy.ObservationPolicy`'s; the kernel unscales the
    observation entries it reads with the same :attr:`scaling`.
    """

    name = "cycle-tracker"

    def __init__(
        self,
        params: EnvParams,
        kp: float = 1.5,
        ki: float = 0.3,
        integral_limit: float = 2.0,
        shift_hysteresis: float = 0.03,
        idle_margin: float = 0.08,
    ) -> None:
        """Drive the env described by ``params`` (``env.unwrapped.params``; a drive-cycle task).

        Args:
            params: The env's parameters (car data and observation table; nothing of its state).
            kp: Proportional gain on the speed error, 1/s (time constant 1/kp).
            ki: Integral gain, 1/s².
            integral_limit: Bound on the integral of the speed error, m.
            shift_hysteresis: Relative margin on the target ratio before asking for a shift.
            idle_margin: Least engine speed aimed at, relative margin above the clutch's lock-up
                (idle) speed. It must clear the overrun fuel cut's threshold (1.02 × idle: at or
                below it the engine burns idle fuel with the throttle closed). Whole cycles, L/100 km
                (``cvpst evaluate``): 0.02 → 0.08 took UDDS 4.99 → 4.68, HWFET 4.23 → 4.18, US06
                6.13 → 6.03, WLTC 3b 5.26 → 5.04; 0.05–0.12 is a plateau on UDDS (4.70–4.68).
        """
        if not isinstance(params.task, FollowCycle):
            raise ValueError(f"CycleTracker needs a drive-cycle env (task='cycle'), got {params.task.name!r}")
        for name, value in (("kp", kp), ("ki", ki), ("integral_limit", integral_limit)):
            if not (np.isfinite(value) and value >= 0):
                raise ValueError(f"{name} must be a finite number >= 0, got {name}={value}")
        super().__init__(params)
        self.kp, self.ki, self.integral_limit = kp, ki, integral_limit
        self.shift_hysteresis = shift_hysteresis
        self.idle_margin = idle_margin
        names = [e.name for e in self.observation_entries]
        self._cols = np.array([names.index(v) for v in _NAMES.values()], dtype=np.int64)
        self.line = eng.best_efficiency_line(params.powertrain.engine)
        self._P = params.powertrain.packed
        self._T = self._vector()
        self._integral: np.ndarray | None = None

    def _vector(self) -> np.ndarray:
        """The tracker's gains and the car's constants as :func:`tracker_k` reads them (``T_*``)."""
        p = self.params
        pt = p.powertrain
        v_p, e_p = pt.vehicle, pt.engine
        mass = v_p.total_mass + p.payload
        t = np.zeros(N_T)
        t[T_KP], t[T_KI], t[T_LIMIT] = self.kp, self.ki, self.integral_limit
        t[T_HYSTERESIS] = t[T_HYSTERESIS_UP] = self.shift_hysteresis
        # The line sits at idle (= the clutch's lock-up speed) below ~10 kW; aim a margin above it so
        # that the locked clutch is never read as slipping (which asked for rc_max on every other
        # step: the ratio and pedal hunted 0.7 ↔ 1.1 and 0.9 ↔ 0 at 0.1 s on HWFET's cruise), and a
        # margin below the redline, which ratio transients otherwise cross.
        t[T_AIM_LOW] = pt.clutch_speed * (1.0 + self.idle_margin)
        t[T_AIM_HIGH] = 0.97 * e_p.max_speed
        t[T_DT], t[T_RATE_MAX], t[T_RATE_STEP] = p.dt, p.rc_rate_max, p.rc_rate_max * p.dt
        t[T_MASS], t[T_WIND] = mass, p.wind
        t[T_FULL_BRAKE] = p.task.max_brake_decel * mass
        t[T_INPUT_INERTIA] = e_p.inertia + v_p.transmission_inertia
        t[T_SLIP_SPEED] = pt.clutch_speed * (1.0 - 1e-6)
        return t

    def reset(self) -> None:
        """Forget the internal PI state (for callers that do not pass ``state``)."""
        self._integral = None

    def batch_predict(
        self, observation: np.ndarray, state: Any, episode_start: np.ndarray | None, deterministic: bool
    ) -> tuple[np.ndarray, Any]:
        """Actions for a batch ``(n, 18)``; the state is the PI integral, ``(integral,)`` one row per env."""
        o = observation
        n = o.shape[0]
        integral = state[0] if isinstance(state, tuple) else (state if state is not None else self._integral)
        if integral is None or np.shape(integral) != (n,):
            integral = np.zeros(n)
        integral = np.array(integral, dtype=np.float64)  # a copy: the caller's state is not written
        if episode_start is not None:
            integral[np.asarray(episode_start, dtype=bool).reshape(-1)] = 0.0
        a = np.empty((n, 2), dtype=np.float32)
        line, sc = self.line, self.scaling
        x = np.empty(self._cols.size)
        tracker_k(self._P, self._T, line.power, line.speed, self._cols, sc.half, sc.centre, o, integral, a, x)
        self._integral = integral
        return a, (integral,)

    def closed_loop(self, env: Any, obs: np.ndarray, keys: Sequence[str], trace: np.ndarray) -> np.ndarray:
        """Drive every car of the native vector env ``env`` to the end of its episode in one compiled loop.

        What :func:`agents.runner.run_episodes` does with :meth:`predict` and ``env.step``, with no
        Python per step (:func:`closed_loop_k`): the same control law and the same env step, so the
        same episodes to the last bit (``tests/test_cycle_tracker.py``). ``obs`` are the cars'
        observations after ``reset``; ``trace[i, j, t]`` receives ``info[keys[j]]`` of car ``i``
        after step ``t``, converted as ``info`` does (:func:`~cvpst_gym.envs.observation.info_kinds`).
        Returns the number of rows of each car's episode, its reset's included. ``env`` has to be
        reset before it is stepped again.
        """
        n = obs.shape[0]
        k, state = env.params.kernel, env.kernel_state()
        rows = np.array([k.info_keys.index(key) for key in keys], dtype=np.int64)
        buf = state_mod.step_buffers(env.params, n)
        buf.bad[:] = -1  # cars that are not stepped keep it
        length = np.ones(n, dtype=np.int64)
        line, sc = self.line, self.scaling
        o = np.array(obs, dtype=np.float32)
        code = closed_loop_k(
            self._P, self._T, line.power, line.speed, self._cols, sc.half, sc.centre, k.env, state.S,
            state.G, k.times, k.speeds, k.lengths, o, buf.reward, buf.ends, buf.info, buf.bad, np.zeros(n),
            rows, info_kinds(keys), trace, length, env.max_episode_steps or 0,
        )  # fmt: skip
        if code == LOOP_BAD_ACTION:
            raise ValueError("the tracker's actions must be finite (a non-finite observation reached it)")
        if code == LOOP_BAD_STATE:
            state_mod.raise_non_finite(buf.bad)
        return length


# ---------------------------------------------------------------------------------------------
# The control law, compiled: one car, plain floats (steps 1-3 of the module docstring). Same
# operations in the same order as the NumPy version it replaced, so the actions are bit-identical
# (tests/test_cycle_tracker.py); the sign of a zero may differ, and nothing here divides by one.
# ---------------------------------------------------------------------------------------------


@njit_inline
def _maximum_k(a: float, b: float) -> float:
    """``np.maximum(a, b)``: the larger, NaN if either is (the sign of a zero tie aside)."""
    return a if (a >= b or a != a) else b


@njit_inline
def _clip_k(x: float, lo: float, hi: float) -> float:
    """``np.clip(x, lo, hi)`` for ``lo <= hi``: NaN stays NaN (the sign of a zero tie aside)."""
    y = x if (x != x or x > lo) else lo
    return y if (y != y or y < hi) else hi


@njit_inline
def _interp_k(xp: np.ndarray, fp: np.ndarray, x: float) -> float:
    """``np.interp(x, xp, fp)`` exactly: held at the ends, ``fp[j]`` on a knot, NumPy's slope form."""
    n = xp.size
    if x != x:
        return x
    if x < xp[0]:
        return fp[0]
    if x > xp[n - 1]:
        return fp[n - 1]
    lo, hi = 0, n  # j = last index with xp[j] <= x (NumPy's binary search)
    while lo < hi:
        mid = (lo + hi) // 2
        if x >= xp[mid]:
            lo = mid + 1
        else:
            hi = mid
    j = lo - 1
    if j == n - 1 or xp[j] == x:
        return fp[j]
    slope = (fp[j + 1] - fp[j]) / (xp[j + 1] - xp[j])
    y = slope * (x - xp[j]) + fp[j]
    if y != y:
        y = slope * (x - xp[j + 1]) + fp[j + 1]
        if y != y and fp[j] == fp[j + 1]:
            y = fp[j]
    return y


@njit_inline
def _demand_k(
    P, T, speed: float, target: float, target_1s: float, rc: float, gear: int, grade: float, integral: float
) -> tuple[float, float, float, float]:
    """Step 1: the wheel force for ``a* = a_ff + kp e + ki ∫e``; returns ``(e, rtf, η, F)``."""
    error = target - speed
    a_ff = target_1s - target
    a_cmd = a_ff + T[T_KP] * error + T[T_KI] * integral
    rtf = transmission_ratio_k(P, gear, rc) * P[V_RF]
    eta = transmission_efficiency_k(P, gear, rc)
    m_eff = effective_mass_k(P, rtf, eta, T[T_INPUT_INERTIA], T[T_MASS])
    load = road_load_k(P, speed, grade, T[T_WIND], T[T_MASS])
    return error, rtf, eta, m_eff * a_cmd + load


@njit_inline
def _shift_rate_k(
    P, T, rc: float, gear: int, up: bool, rtf_lo: float, rtf_hi: float, rtf_want: float
) -> float:
    """Step 2, through a shift: the rate covers the distance to the stop and on in the new gear.

    A shift is asked by running into the stop; the gearbox then resets rc so that the total ratio
    is unchanged and rc keeps moving at the same rate in the new gear (a full-rate push overshot:
    after a downshift at 67 km/h on US06 the engine reached 4600 rpm).
    """
    rc_min, rc_max = P[C_RC_MIN], P[C_RC_MAX]
    new_gear = min(max(gear + 1 if up else gear - 1, 0), int(P[P_N_GEARS]) - 1)
    rtf_stop = rtf_lo if up else rtf_hi
    rc_jump = _clip_k(variator_ratio_for_total_k(P, new_gear, rtf_stop), rc_min, rc_max)
    rc_new = _clip_k(variator_ratio_for_total_k(P, new_gear, rtf_want), rc_min, rc_max)
    if up:
        dist = _maximum_k(rc - rc_min, 0.0) + _maximum_k(rc_jump - rc_new, 1e-3)
    else:
        dist = _maximum_k(rc_max - rc, 0.0) + _maximum_k(rc_new - rc_jump, 1e-3)
    rate = _clip_k(dist / T[T_RATE_STEP], 0.0, 1.0)
    return -rate if up else rate


@njit_inline
def _ratio_action_k(
    P,
    T,
    line_power: np.ndarray,
    line_speed: np.ndarray,
    speed: float,
    rc: float,
    gear: int,
    rtf: float,
    eta: float,
    force: float,
) -> tuple[float, float, bool]:
    """Step 2: the ratio-rate action toward the best-efficiency line; returns ``(a₀, ω_in, slipping)``."""
    power = _maximum_k(force * speed / eta, 0.0)
    w_best = _clip_k(_interp_k(line_power, line_speed, power), T[T_AIM_LOW], T[T_AIM_HIGH])
    return ratio_toward_k(P, T, speed, rc, gear, rtf, w_best * P[V_RADIUS] / _maximum_k(speed, 0.1))


@njit_inline
def ratio_toward_k(
    P, T, speed: float, rc: float, gear: int, rtf: float, rtf_want: float
) -> tuple[float, float, bool]:
    """The ratio-rate action toward the total ratio ``rtf_want``; returns ``(a₀, ω_in, slipping)``.

    Inside the current step-up gear's span the rate reaches it in one step; beyond the span by more
    than the hysteresis ``T[T_HYSTERESIS]`` it runs into the stop and shifts
    (:func:`_shift_rate_k`); while the launch clutch slips the variator goes to its largest ratio.
    Reads ``T[T_HYSTERESIS_UP]`` (the upshift's), ``T[T_HYSTERESIS]`` (the downshift's),
    ``T[T_RATE_STEP]`` and ``T[T_SLIP_SPEED]`` only (also the engine-speed action of
    :mod:`agents.setpoint`, which builds its own ``T``).
    """
    r, rf = P[V_RADIUS], P[V_RF]
    rc_min, rc_max = P[C_RC_MIN], P[C_RC_MAX]
    n_gears = int(P[P_N_GEARS])
    rtf_lo = transmission_ratio_k(P, gear, rc_min) * rf
    rtf_hi = transmission_ratio_k(P, gear, rc_max) * rf
    up_ok = gear < n_gears - 1 and rtf_want < rtf_lo * (1.0 - T[T_HYSTERESIS_UP])
    down_ok = gear > 0 and rtf_want > rtf_hi * (1.0 + T[T_HYSTERESIS])
    rtf_goal = rtf_want if (up_ok or down_ok) else _clip_k(rtf_want, rtf_lo, rtf_hi)
    rc_goal = variator_ratio_for_total_k(P, gear, rtf_goal)
    input_speed = rtf * speed / r
    slipping = input_speed < T[T_SLIP_SPEED]
    if slipping:
        rc_goal = rc_max
    a0 = _clip_k((rc_goal - rc) / T[T_RATE_STEP], -1.0, 1.0)
    if (up_ok or down_ok) and not slipping:
        a0 = _shift_rate_k(P, T, rc, gear, up_ok, rtf_lo, rtf_hi, rtf_want)
    if (rc >= rc_max - 1e-6 and gear == 0 and a0 > 0) or (
        rc <= rc_min + 1e-6 and gear == n_gears - 1 and a0 < 0
    ):
        a0 = 0.0  # never into a stop the gearbox cannot shift out of
    return a0, input_speed, slipping


@njit_inline
def _pedal_k(
    P,
    T,
    speed: float,
    target: float,
    target_1s: float,
    rc: float,
    gear: int,
    rtf: float,
    eta: float,
    force: float,
    a0: float,
    input_speed: float,
    slipping: bool,
) -> tuple[float, bool]:
    """Step 3: the engine torque for the force (with the ratio-change term), else the brake.

    Returns ``(pedal, standing)``.
    """
    r, rf = P[V_RADIUS], P[V_RF]
    rc_min, rc_max = P[C_RC_MIN], P[C_RC_MAX]
    rc_rate = a0 * T[T_RATE_MAX]
    if (rc <= rc_min and rc_rate < 0) or (rc >= rc_max and rc_rate > 0):
        rc_rate = 0.0
    rt_per_rc = cvpst_ratio_derivative_k(rc, P[C_RG], P[C_RCG])
    rtf_rate = rt_per_rc * gear_ratio_k(P, gear) * rf * rc_rate
    ratio_force = eta * T[T_INPUT_INERTIA] * speed * rtf_rate * rtf / (r * r)
    w_eng = _maximum_k(input_speed, P[P_CLUTCH_SPEED])
    t_wot = wot_torque_k(P, w_eng)
    t_f = friction_torque_k(P, w_eng)
    need = force + ratio_force
    if need >= 0:
        torque = need * r / (rtf * eta)
    else:
        torque = need * r * eta / rtf  # wheels drive the engine: 1/η the other way
    throttle = (torque + t_f) / (t_wot + t_f) if torque > -t_f else 0.0
    # closed throttle: the engine brakes with −Tf while the clutch is locked, nothing while it slips
    engine_brake = 0.0 if slipping else -t_f * rtf / (r * eta)
    brake_force = 0.0 if throttle > 0 else _maximum_k(engine_brake - need, 0.0)
    full = T[T_FULL_BRAKE]
    brake = brake_force / full if full > 0 else 0.0
    stand = target < 0.05 and target_1s < 0.05 and speed < 0.5
    if stand:
        throttle = 0.0
        brake = _maximum_k(brake, 0.2)
    pedal = _clip_k(throttle, 0.0, 1.0) if throttle > 0 else -_clip_k(brake, 0.0, 1.0)
    return pedal, stand


@njit_inline
def tracker_car_k(
    P, T, line_power: np.ndarray, line_speed: np.ndarray, x: np.ndarray, integral: float
) -> tuple[float, float, float]:
    """One car: ``(a₀, pedal, new integral)`` from its unscaled observation entries ``x`` (``X_*``)."""
    speed = _maximum_k(x[X_SPEED], 0.0)
    target = _maximum_k(x[X_TARGET], 0.0)
    target_1s = _maximum_k(x[X_TARGET_1S], 0.0)
    rc, grade = x[X_RC], x[X_GRADE]
    gear = int(_clip_k(np.rint(x[X_GEAR]), 0.0, P[P_N_GEARS] - 1.0))
    error, rtf, eta, force = _demand_k(P, T, speed, target, target_1s, rc, gear, grade, integral)
    a0, input_speed, slipping = _ratio_action_k(
        P, T, line_power, line_speed, speed, rc, gear, rtf, eta, force
    )
    pedal, stand = _pedal_k(
        P, T, speed, target, target_1s, rc, gear, rtf, eta, force, a0, input_speed, slipping
    )
    # PI integral: frozen at saturation and at standstill (anti-windup)
    saturated = (pedal >= 1.0 and error > 0) or (pedal <= -1.0 and error < 0)
    if not (saturated or stand):
        integral = integral + error * T[T_DT]
    return a0, pedal, _clip_k(integral, -T[T_LIMIT], T[T_LIMIT])


@njit_inline
def tracker_row_k(
    P, T, line_power: np.ndarray, line_speed: np.ndarray, cols: np.ndarray, half: np.ndarray,
    centre: np.ndarray, obs: np.ndarray, i: int, integral: np.ndarray, x: np.ndarray,
) -> tuple[float, float]:  # fmt: skip
    """Car ``i``: ``(a₀, pedal)`` from observation row ``obs[i]``; its integral updated in place.

    ``cols`` are the observation columns of the ``X_*`` entries; ``half`` and ``centre`` unscale
    the observation (``x = o · half + centre``, into the scratch ``x`` of ``cols.size`` entries).
    """
    for k in range(cols.size):
        c = cols[k]
        x[k] = obs[i, c] * half[c] + centre[c]
    a0, pedal, integral[i] = tracker_car_k(P, T, line_power, line_speed, x, integral[i])
    return a0, pedal


@njit
def tracker_k(P, T, line_power, line_speed, cols, half, centre, obs, integral, actions, x) -> None:
    """Every car of ``obs`` ``(n, n_obs)`` (:func:`tracker_row_k`): actions into ``actions``, in place."""
    for i in range(obs.shape[0]):
        actions[i, 0], actions[i, 1] = tracker_row_k(
            P, T, line_power, line_speed, cols, half, centre, obs, i, integral, x
        )  # fmt: skip


LOOP_DONE, LOOP_BAD_ACTION, LOOP_BAD_STATE = 0, 1, 2
""":func:`closed_loop_k`'s outcome: every episode ended (or the trace is full); a non-finite action; a
non-finite state (its car and quantity in ``bad``, as the env's step reports them)."""


@njit
def closed_loop_k(
    P, T, line_power, line_speed, cols, half, centre, E, S, G, times, speeds, lengths, obs, reward, ends,
    info, bad, integral, rows, kinds, trace, length, max_steps,
) -> int:  # fmt: skip
    """The tracker and the env step, car by car, until every car's episode ends (``LOOP_*``).

    Per step and car still running: the tracker's law (:func:`tracker_row_k`, as :func:`tracker_k`
    runs it) on its observation row, its action rounded to float32 as ``predict`` returns it; one
    env step (:func:`cvpst_gym.envs.kernel.step_car_k`, inlined as in ``step_range_k``: a call per
    car and step cost 6 % of the loop; one work buffer for the whole loop); the
    info rows ``rows`` into ``trace[i, :, t]``, ``length[i] += 1``; the car stops at its
    termination, its truncation, or at ``max_steps`` (> 0) steps, as the vector env's are.
    """
    n = obs.shape[0]
    return _closed_loop_k(
        P, T, line_power, line_speed, cols, half, centre, E, S, G, times, speeds, lengths, obs, reward,
        ends, info, bad, integral, rows, kinds, trace, length, max_steps, np.empty((n, 2)),
        np.zeros(n, dtype=np.bool_), np.empty(cols.size), kn.work_k(E),
    )  # fmt: skip


@njit
def _closed_loop_k(
    P, T, line_power, line_speed, cols, half, centre, E, S, G, times, speeds, lengths, obs, reward, ends,
    info, bad, integral, rows, kinds, trace, length, max_steps, actions, done, x, work,
) -> int:  # fmt: skip
    """:func:`closed_loop_k` with its scratch (``actions``, ``done``, ``x``, ``work``) allocated.

    Every array is used through its :func:`~cvpst_gym.physics.jit.unmanaged` view (as in
    :func:`cvpst_gym.envs.kernel.step_range_k`): the caller keeps them alive.
    """
    P, T, line_power, line_speed = unmanaged(P), unmanaged(T), unmanaged(line_power), unmanaged(line_speed)
    cols, half, centre = unmanaged(cols), unmanaged(half), unmanaged(centre)
    E, S, G = unmanaged(E), unmanaged(S), unmanaged(G)
    times, speeds, lengths, obs = unmanaged(times), unmanaged(speeds), unmanaged(lengths), unmanaged(obs)
    reward, ends, info = unmanaged(reward), unmanaged(ends), unmanaged(info)
    bad, integral = unmanaged(bad), unmanaged(integral)
    rows, kinds, trace, length = unmanaged(rows), unmanaged(kinds), unmanaged(trace), unmanaged(length)
    actions, done, x, work = unmanaged(actions), unmanaged(done), unmanaged(x), unmanaged(work)
    n = obs.shape[0]
    for t in range(1, trace.shape[2]):
        for i in range(n):
            if done[i]:
                continue
            a0, pedal = tracker_row_k(P, T, line_power, line_speed, cols, half, centre, obs, i, integral, x)
            actions[i, 0] = np.float32(a0)  # as predict returns it
            actions[i, 1] = np.float32(pedal)
            if not (math.isfinite(actions[i, 0]) and math.isfinite(actions[i, 1])):
                return LOOP_BAD_ACTION
            bad[i] = kn.step_car_k(
                P, E, S, G, i, actions, times, speeds, lengths, obs, reward, ends, info, work
            )  # fmt: skip
            if bad[i] >= 0:
                return LOOP_BAD_STATE
            for j in range(rows.size):
                v = info[rows[j], i]
                if kinds[j] == KIND_FLAG:
                    v = 1.0 if v != 0.0 else 0.0
                elif kinds[j] == KIND_COUNT:
                    v = float(int(v))
                trace[i, j, t] = v
            length[i] += 1
            if ends[0, i] or ends[1, i] or (max_steps > 0 and t >= max_steps):
                done[i] = True
        if done.all():
            break
    return LOOP_DONE


def run_cycles(
    names: tuple[str, ...] = ("udds", "hwfet", "us06", "wltc_3b"), **env_kwargs: Any
) -> dict[str, dict[str, float]]:
    """Drive each cycle once with :class:`CycleTracker` and return each cycle's episode metrics.

    All cycles run in one native vector env (one car per cycle), driven by the tracker's compiled
    closed loop (:meth:`CycleTracker.closed_loop`, the same episodes as through ``predict``); the
    metrics are ``info`` at each car's last step.
    """
    import gymnasium as gym

    import cvpst_gym  # noqa: F401  (registers the ids)

    n = len(names)
    venv = gym.make_vec(
        "cvpst_gym/Cycle-v0",
        num_envs=n,
        vectorization_mode="vector_entry_point",
        cycle=list(names),
        **env_kwargs,
    )
    policy = CycleTracker(venv.params)
    venv.reset(seed=0)
    obs = None
    for i, name in enumerate(names):  # car i follows cycle i from its start
        mask = np.arange(n) == i
        obs, _ = venv.reset(options={"reset_mask": mask, "cycle": name})
    keys = ("fuel_l_per_100km", "fuel_mpg", "tracking_rms_kmh", "outside_band_frac", "engine_efficiency",
            "shift_count", "time_s", "distance_m", "fuel_g")  # fmt: skip
    env = venv.unwrapped
    trace = np.zeros((n, len(keys), env.params.max_episode_steps + 2))
    length = policy.closed_loop(env, obs, keys, trace)
    venv.close()
    last = [trace[i, :, length[i] - 1] for i in range(n)]  # each car's last step
    return {name: dict(zip(keys, map(float, last[i]), strict=True)) for i, name in enumerate(names)}


def markdown_table(results: dict[str, dict[str, float]]) -> str:
    """The per-cycle baseline table of ``docs/cycles.md``."""
    lines = [
        "| cycle | L/100 km | mpg (US) | tracking RMS (km/h) | time in ±2 km/h band | engine efficiency | "
        "step-up shifts |",
        "|---|---|---|---|---|---|---|",
    ]
    for name, m in results.items():
        lines.append(
            f"| {name} | {m['fuel_l_per_100km']:.2f} | {m['fuel_mpg']:.1f} | {m['tracking_rms_kmh']:.3f} | "
            f"{100.0 * (1.0 - m['outside_band_frac']):.2f} % | {100.0 * m['engine_efficiency']:.1f} % | "
            f"{m['shift_count']:.0f} |"
        )
    return "\n".join(lines)


if __name__ == "__main__":  # python -m agents.cycle_baselines
    print(markdown_table(run_cycles()))
