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

from typing import Any

import numpy as np

from cvpst_gym.envs.params import EnvParams, observation_table
from cvpst_gym.envs.tasks import FollowCycle
from cvpst_gym.physics import cvpst as cv
from cvpst_gym.physics import engine as eng
from cvpst_gym.physics import vehicle as veh

_NAMES = {
    "speed": "speed",
    "accel": "acceleration",
    "engine_speed": "engine_speed",
    "rc": "variator_ratio",
    "gear": "step_up_gear",
    "rtf": "total_ratio",
    "target": "target_speed",
    "grade": "grade",
    "target_1s": "target_speed_1s",
}


class CycleTracker:
    """PI + feedforward speed tracker on the pedal, best-efficiency line on the ratio."""

    def __init__(
        self,
        params: EnvParams,
        kp: float = 1.5,
        ki: float = 0.3,
        integral_limit: float = 2.0,
        shift_hysteresis: float = 0.03,
        idle_margin: float = 0.02,
    ) -> None:
        """Drive the env described by ``params`` (``env.unwrapped.params``; a drive-cycle task).

        Args:
            params: The env's parameters (car data and observation table; nothing of its state).
            kp: Proportional gain on the speed error, 1/s (time constant 1/kp).
            ki: Integral gain, 1/s².
            integral_limit: Bound on the integral of the speed error, m.
            shift_hysteresis: Relative margin on the target ratio before asking for a shift.
            idle_margin: Least engine speed aimed at, relative margin above the clutch's lock-up
                (idle) speed.
        """
        if not isinstance(params.task, FollowCycle):
            raise ValueError(f"CycleTracker needs a drive-cycle env (task='cycle'), got {params.task.name!r}")
        for name, value in (("kp", kp), ("ki", ki), ("integral_limit", integral_limit)):
            if not (np.isfinite(value) and value >= 0):
                raise ValueError(f"{name} must be a finite number >= 0, got {name}={value}")
        self.params = params
        self.kp, self.ki, self.integral_limit = kp, ki, integral_limit
        self.shift_hysteresis = shift_hysteresis
        self.idle_margin = idle_margin
        table = observation_table(params)
        names = [e.name for e in table]
        self._col = {k: names.index(v) for k, v in _NAMES.items()}
        lo = np.array([e.low for e in table])
        hi = np.array([e.high for e in table])
        self._centre, self._half = 0.5 * (lo + hi), 0.5 * (hi - lo)
        self.line = eng.best_efficiency_line(params.powertrain.engine)
        self._integral: np.ndarray | None = None

    def reset(self) -> None:
        """Forget the internal PI state (for callers that do not pass ``state``)."""
        self._integral = None

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = False,
    ) -> tuple[np.ndarray, Any]:
        """Actions for one observation ``(18,)`` or a batch ``(n, 18)``; the state is the PI integral."""
        single = np.ndim(observation) == 1
        o = np.atleast_2d(np.asarray(observation, dtype=np.float64))
        n = o.shape[0]
        x = o * self._half + self._centre
        integral = state[0] if isinstance(state, tuple) else (state if state is not None else self._integral)
        if integral is None or np.shape(integral) != (n,):
            integral = np.zeros(n)
        integral = np.array(integral, dtype=float)
        if episode_start is not None:
            integral[np.asarray(episode_start, dtype=bool).reshape(-1)] = 0.0
        a, integral = self._act(x, integral)
        self._integral = integral
        return (a[0] if single else a), (integral,)

    def _act(self, x: np.ndarray, integral: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        p = self.params
        pt = p.powertrain
        v_p, e_p, c = pt.vehicle, pt.engine, pt.cvpst
        task = p.task
        col = self._col
        dt = p.dt
        speed = np.maximum(x[:, col["speed"]], 0.0)
        target = np.maximum(x[:, col["target"]], 0.0)
        target_1s = np.maximum(x[:, col["target_1s"]], 0.0)
        rc = x[:, col["rc"]]
        gear = np.clip(np.rint(x[:, col["gear"]]), 0, pt.n_gears - 1).astype(np.int64)
        grade = x[:, col["grade"]]
        r = v_p.wheel_radius
        mass = v_p.total_mass + p.payload

        # 1. demand: feedforward acceleration of the trace + PI on the speed error
        error = target - speed
        a_ff = target_1s - target
        a_cmd = a_ff + self.kp * error + self.ki * integral
        rtf = pt.transmission_ratio(rc, gear) * v_p.final_drive_ratio
        eta = pt.transmission_efficiency(rc, gear)
        i_in = e_p.inertia + v_p.transmission_inertia
        m_eff = veh.effective_mass(rtf, eta, i_in, v_p, mass)
        load = veh.road_load(speed, v_p, grade, p.wind, mass)
        force = m_eff * a_cmd + load

        # 2. ratio on the best-efficiency line
        power = np.maximum(force * speed / eta, 0.0)
        # The line sits at idle (= the clutch's lock-up speed) below ~10 kW; aim a margin above it so
        # that the locked clutch is never read as slipping (which asked for rc_max on every other
        # step: the ratio and pedal hunted 0.7 ↔ 1.1 and 0.9 ↔ 0 at 0.1 s on HWFET's cruise).
        w_best = np.clip(
            self.line.speed_for(power), pt.clutch_speed * (1.0 + self.idle_margin), 0.97 * e_p.max_speed
        )  # and a margin below the redline, which ratio transients otherwise cross
        rtf_want = w_best * r / np.maximum(speed, 0.1)
        g_ratio = pt.gear_ratio(gear)
        rtf_lo = pt.transmission_ratio(c.rc_min, gear) * v_p.final_drive_ratio
        rtf_hi = pt.transmission_ratio(c.rc_max, gear) * v_p.final_drive_ratio
        h = self.shift_hysteresis
        up_ok = (gear < pt.n_gears - 1) & (rtf_want < rtf_lo * (1.0 - h))
        down_ok = (gear > 0) & (rtf_want > rtf_hi * (1.0 + h))
        rtf_goal = np.where(up_ok | down_ok, rtf_want, np.clip(rtf_want, rtf_lo, rtf_hi))
        rc_goal = pt.variator_ratio_for_total(rtf_goal, gear)
        input_speed = rtf * speed / r
        slipping = input_speed < pt.clutch_speed * (1.0 - 1e-6)
        rc_goal = np.where(slipping, c.rc_max, rc_goal)
        a0 = np.clip((rc_goal - rc) / (p.rc_rate_max * dt), -1.0, 1.0)
        # A shift is asked by running into the stop; the gearbox then resets rc so that the total
        # ratio is unchanged and rc keeps moving at the same rate in the new gear. The rate covers
        # both distances, to the stop in this gear and on to the goal in the next (a full-rate push
        # overshot: after a downshift at 67 km/h on US06 the engine reached 4600 rpm).
        shift = (up_ok | down_ok) & ~slipping
        if np.any(shift):
            new_gear = np.clip(np.where(up_ok, gear + 1, gear - 1), 0, pt.n_gears - 1)
            rtf_stop = np.where(up_ok, rtf_lo, rtf_hi)
            rc_jump = np.clip(pt.variator_ratio_for_total(rtf_stop, new_gear), c.rc_min, c.rc_max)
            rc_new = np.clip(pt.variator_ratio_for_total(rtf_want, new_gear), c.rc_min, c.rc_max)
            dist = np.where(
                up_ok,
                np.maximum(rc - c.rc_min, 0.0) + np.maximum(rc_jump - rc_new, 1e-3),
                np.maximum(c.rc_max - rc, 0.0) + np.maximum(rc_new - rc_jump, 1e-3),
            )
            rate = np.clip(dist / (p.rc_rate_max * dt), 0.0, 1.0)
            a0 = np.where(shift, np.where(up_ok, -rate, rate), a0)
        into_stop = ((rc >= c.rc_max - 1e-6) & (gear == 0) & (a0 > 0)) | (
            (rc <= c.rc_min + 1e-6) & (gear == pt.n_gears - 1) & (a0 < 0)
        )
        a0 = np.where(into_stop, 0.0, a0)

        # 3. pedal: engine torque for the force (with the ratio-change term), else the brake
        rc_rate = a0 * p.rc_rate_max
        rc_rate = np.where(
            ((rc <= c.rc_min) & (rc_rate < 0)) | ((rc >= c.rc_max) & (rc_rate > 0)), 0.0, rc_rate
        )
        rt_per_rc = cv.cvpst_ratio_derivative(rc, c.rg, c.rcg)
        rtf_rate = rt_per_rc * g_ratio * v_p.final_drive_ratio * rc_rate
        ratio_force = eta * i_in * speed * rtf_rate * rtf / (r * r)
        w_eng = np.maximum(input_speed, pt.clutch_speed)
        t_wot = eng.wot_torque(w_eng, e_p)
        t_f = eng.friction_torque(w_eng, e_p)
        need = force + ratio_force
        torque = need * r / (rtf * eta)
        torque_overrun = need * r * eta / rtf  # wheels drive the engine: 1/η the other way
        torque = np.where(need >= 0, torque, torque_overrun)
        throttle = np.where(torque > -t_f, (torque + t_f) / (t_wot + t_f), 0.0)
        # closed throttle: the engine brakes with −Tf while the clutch is locked, nothing while it slips
        engine_brake = np.where(slipping, 0.0, -t_f * rtf / (r * eta))
        brake_force = np.maximum(engine_brake - need, 0.0)
        brake_force = np.where(throttle > 0, 0.0, brake_force)
        full = task.max_brake_decel * mass
        brake = np.where(full > 0, brake_force / np.where(full > 0, full, 1.0), 0.0)
        stand = (target < 0.05) & (target_1s < 0.05) & (speed < 0.5)
        throttle = np.where(stand, 0.0, throttle)
        brake = np.where(stand, np.maximum(brake, 0.2), brake)
        pedal = np.where(throttle > 0, np.clip(throttle, 0.0, 1.0), -np.clip(brake, 0.0, 1.0))

        # PI integral: frozen at saturation and at standstill (anti-windup)
        saturated = ((pedal >= 1.0) & (error > 0)) | ((pedal <= -1.0) & (error < 0))
        frozen = saturated | stand
        integral = np.where(frozen, integral, integral + error * dt)
        integral = np.clip(integral, -self.integral_limit, self.integral_limit)
        a = np.stack([a0, pedal], axis=1).astype(np.float32)
        return a, integral


def run_cycles(
    names: tuple[str, ...] = ("udds", "hwfet", "us06", "wltc_3b"), **env_kwargs: Any
) -> dict[str, dict[str, float]]:
    """Drive each cycle once with :class:`CycleTracker` and return each cycle's episode metrics.

    All cycles run in one native vector env (one car per cycle); the metrics are ``info`` at each
    car's last step.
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
    results: dict[str, dict[str, float]] = {}
    state, start = None, np.ones(n, dtype=bool)
    while len(results) < n:
        action, state = policy.predict(obs, state, start)
        start[:] = False
        obs, _, terminated, truncated, info = venv.step(action)
        for i in np.flatnonzero(terminated | truncated):
            results.setdefault(names[i], {k: float(info[k][i]) for k in keys})
    venv.close()
    return {name: results[name] for name in names}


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
