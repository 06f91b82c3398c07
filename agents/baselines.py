"""The thesis's baselines and the E-line controller, acting only through the env's action interface.

Every controller implements stable-baselines3's ``predict(observation, state=None,
episode_start=None, deterministic=False)`` on one observation ``(12,)`` or a batch ``(n, 12)``, so
they go through the same evaluation path as PPO. They are built from the env's parameters (the
car and the task definition, ``env.unwrapped.params``) and read nothing but the observation at run
time. None keeps state between calls: what each needs beyond the observation it derives from the
observation on every call (``state`` is passed through unchanged):

* the physical values are the observation unscaled (speed V, acceleration a, engine speed ωe,
  variator ratio rc, step-up gear, total ratio rtf, last throttle, target, time left, grade);
* the *stage* (I: variator at its stop below the redline, II/III: engine held) is implicit in the
  ratio law: the dead-beat ratio target of
  :class:`~cvpst_gym.envs.baselines.EngineSpeedTracker` asks for more than rc_max until the engine
  reaches the held speed, and the step-up shift happens in the env when rc reaches rc_min;
* the engine speed at the middle of the next step (for the torque lines) is predicted from the
  kinematics ``ωe = rtf V / r`` with ``V + a Δt/2``, capped at the held speed and floored at the
  clutch's launch speed.

Controllers:

:class:`RedlineHold` (thesis 5.2, torque-limited, TLA)
    full throttle; variator held at rc_max until the engine reaches the redline, then the ratio
    rate holds the engine at the redline: feedforward from the kinematics (the tracker's dead-beat
    ratio for the predicted speed ``V + a Δt``) plus proportional feedback on the measured engine
    speed error, through the step-up shift.
:class:`ThesisBestFuel` (thesis 6.2.2, BFEA)
    the same ratio stages, throttle set so that the engine follows the thesis's torque line
    ``Te = 82 + (148 − 82) N / 3500`` N·m (:class:`cvpst_gym.schedules.TorqueLine`).
:class:`OptimalOperatingLine` (the CVT "E-line")
    for the engine power the task asks for, the engine speed and torque of least fuel on the fuel
    map's best-efficiency line (:func:`cvpst_gym.physics.engine.best_efficiency_line`): the ratio
    tracks the line's speed, the throttle delivers the power at the current engine speed. Accel asks
    for the maximum power (the line ends at the redline at WOT). A budgeted task (EcoAccel) asks,
    on every step, for the constant wheel power that reaches the target ``margin_s`` before the
    budget runs out — ``M (Vt² − V²) / (2 τ) + R(V̄) V̄`` with τ the time left less the margin,
    V̄ = (V + Vt)/2 and the nominal road load R at the observed grade — divided by the
    transmission efficiency at the current ratio. Payload and wind are not observed; recomputing the
    demand each step from the remaining gap and time (a shrinking horizon) is the feedback that
    corrects for them.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from agents.cycle_baselines import CycleTracker
from cvpst_gym.envs.baselines import EngineSpeedTracker
from cvpst_gym.envs.params import EnvParams
from cvpst_gym.envs.policy import ObservationPolicy
from cvpst_gym.envs.tasks import FollowCycle
from cvpst_gym.physics import engine as eng
from cvpst_gym.physics import vehicle as veh
from cvpst_gym.schedules import TorqueLine, throttle_for_torque
from cvpst_gym.units import RAD_S_PER_RPM

REDLINE_MARGIN_RPM = 5.0
"""Margin under the redline at which the controllers hold the engine, rpm (a discrete-time hold at
the redline itself crosses it by < 1 rpm, which counts as a violation)."""


class _ObservationController(ObservationPolicy):
    """Shared pieces of the reach-speed baselines: the tracker's ratio law for a per-car speed.

    SB3's ``predict`` and the unscaling are :class:`~cvpst_gym.envs.policy.ObservationPolicy`'s; a
    subclass writes ``_act(x, observation)``, its stateless law on the physical values ``x`` and
    the scaled observation, both ``(n, 12)``.
    """

    name = "controller"

    def __init__(self, params: EnvParams) -> None:
        if isinstance(params.task, FollowCycle):
            raise ValueError(
                f"{self.name} drives a reach-speed env (Accel, EcoAccel), got the drive-cycle task; "
                f"use one of {sorted(CYCLE_BASELINES)}"
            )
        super().__init__(params)
        self._tracker = EngineSpeedTracker(params, params.powertrain.engine.max_speed / RAD_S_PER_RPM, 1.0)

    def ratio_action(self, observation: np.ndarray, engine_speed: np.ndarray) -> np.ndarray:
        """Ratio-rate action a₀ that brings the engine to ``engine_speed`` (rad/s, per car).

        The tracker's dead-beat law predicts the next speed as ``V + a Δt`` with the observed
        acceleration. On the step where the engine reaches the held speed from stage I that
        underestimates it: once held, the engine's inertia no longer loads the car (physics/vehicle.py,
        ``rtf a + ṙtf V = 0``), so the car accelerates faster by the mass ratio
        ``(M' + η I_in rtf²/r²) / M'`` (M' the nominal mass with the wheel-side inertia). The
        observation handed to the tracker carries the acceleration that accounts for it.
        """
        obs = np.array(np.atleast_2d(observation), dtype=np.float64)
        x = self.physical(obs)
        pt = self.params.powertrain
        v, c = pt.vehicle, pt.cvpst
        dt = self.params.dt
        speed, accel, w, rtf = np.maximum(x[:, 0], 0.0), x[:, 1], x[:, 2], x[:, 5]
        gear = np.rint(x[:, 4]).astype(np.int64)
        locked = (rtf * speed / v.wheel_radius >= pt.clutch_speed) & (accel > 0)
        stage_one = locked & (x[:, 3] >= c.rc_max - 1e-4) & (gear == 0) & (w < engine_speed)
        w_end = rtf * (speed + accel * dt) / v.wheel_radius
        crossing = stage_one & (w_end > engine_speed)
        a_eff = accel
        if np.any(crossing):
            m = v.total_mass + v.wheel_side_inertia / v.wheel_radius**2
            eta = pt.transmission_efficiency(np.clip(x[:, 3], c.rc_min, c.rc_max), gear)
            i_in = pt.engine.inertia + v.transmission_inertia
            k = (m + eta * i_in * rtf**2 / v.wheel_radius**2) / m
            v_cross = engine_speed * v.wheel_radius / np.maximum(rtf, 1e-9)
            t_cross = np.clip((v_cross - speed) / np.maximum(accel, 1e-9), 0.0, dt)
            v_next = v_cross + k * accel * (dt - t_cross)
            a_eff = np.where(crossing, (v_next - speed) / dt, accel)
            s = self.scaling
            obs[:, 1] = (a_eff - s.centre[1]) / s.half[1]  # unclipped: the tracker unscales it
        self._tracker.engine_speed = engine_speed  # the tracker's law is array-safe in its target
        a, _ = self._tracker.predict(obs)  # float32, as the env would receive it
        a0 = a[:, 0].astype(np.float64)
        # Through the step-up shift: rc runs down to rc_min, the gearbox shifts (rc jumps so that the
        # total ratio is continuous, eq. 5-13) and rc keeps falling at the same rate in the new gear,
        # where a unit of rc moves the total ratio far less. The rate that ends the step on target
        # covers both distances: (rc − rc_min) in the old gear, (rc' − rc_target') in the new one.
        if pt.n_gears > 1:
            v_next = np.maximum(speed + a_eff * dt, 1e-3)
            rtf_target = engine_speed * v.wheel_radius / v_next
            up = np.minimum(gear + 1, pt.n_gears - 1)
            rc_old = pt.variator_ratio_for_total(rtf_target, gear)
            shifting = locked & (gear < pt.n_gears - 1) & (rc_old < c.rc_min)
            if np.any(shifting):
                rtf_at_min = pt.transmission_ratio(c.rc_min, gear) * v.final_drive_ratio
                rc_jump = pt.variator_ratio_for_total(rtf_at_min, up)
                rc_new = np.clip(pt.variator_ratio_for_total(rtf_target, up), c.rc_min, c.rc_max)
                dist = np.maximum(x[:, 3] - c.rc_min, 0.0) + np.maximum(rc_jump - rc_new, 0.0)
                a0 = np.where(shifting, -np.clip(dist / (self.params.rc_rate_max * dt), 0.0, 1.0), a0)
        at_max = (x[:, 3] >= c.rc_max - 1e-4) & (gear == 0) & (a0 > 0)
        at_min = (x[:, 3] <= c.rc_min + 1e-4) & (gear == pt.n_gears - 1) & (a0 < 0)
        return np.where(at_max | at_min, 0.0, a0)  # never push the variator into a stop

    def mid_step_engine_speed(self, x: np.ndarray, cap: np.ndarray | float) -> np.ndarray:
        """Predicted engine speed at the middle of the next step (module docstring), rad/s."""
        pt = self.params.powertrain
        v_mid = np.maximum(x[:, 0] + 0.5 * x[:, 1] * self.params.dt, 0.0)
        w = x[:, 5] * v_mid / pt.vehicle.wheel_radius
        return np.clip(w, pt.clutch_speed, cap)

    def _act(self, x: np.ndarray, observation: np.ndarray) -> np.ndarray:
        """The controller's law: actions ``(n, 2)`` from physical values and observations ``(n, 12)``."""
        raise NotImplementedError

    def batch_predict(
        self, observation: np.ndarray, state: Any, episode_start: np.ndarray | None, deterministic: bool
    ) -> tuple[np.ndarray, Any]:
        """Actions for a batch ``(n, 12)``; no controller state (``state`` is passed through)."""
        return self._act(self.physical(observation), observation), state


class RedlineHold(_ObservationController):
    """Thesis torque-limited schedule: WOT, rc_max until the redline, then the engine held there.

    Args:
        params: The env's parameters.
        engine_speed_rpm: Held engine speed (default: 5 rpm under the redline, 3495 rpm: the
            discrete-time hold then never crosses the redline; at 3500 it does by < 1 rpm).
        feedback_gain: Proportional gain on the measured engine-speed error (rad/s per rad/s),
            added to the held speed of the feedforward law.
        feedback_limit_rpm: Largest correction of the feedforward target, rpm.
        dump_time_s: End-of-run energy dump: once the target is less than this far ahead at the
            observed acceleration, the ratio falls at the full rate; the engine and shafts slow
            down and hand their kinetic energy to the car (0: hold to the end, as the thesis).
    """

    name = "redline"

    def __init__(
        self,
        params: EnvParams,
        engine_speed_rpm: float | None = None,
        feedback_gain: float = 0.5,
        feedback_limit_rpm: float = 50.0,
        dump_time_s: float = 0.4,
    ) -> None:
        """Build the controller for the env described by ``params``."""
        super().__init__(params)
        e = params.powertrain.engine
        rpm = (
            e.max_speed / RAD_S_PER_RPM - REDLINE_MARGIN_RPM if engine_speed_rpm is None else engine_speed_rpm
        )
        self.hold_speed = rpm * RAD_S_PER_RPM
        if not e.idle_speed < self.hold_speed <= e.max_speed * (1 + 1e-9):
            raise ValueError(
                f"engine_speed_rpm must be in (idle, redline] = ({e.idle_speed / RAD_S_PER_RPM:g}, "
                f"{e.max_speed / RAD_S_PER_RPM:g}], got engine_speed_rpm={engine_speed_rpm}"
            )
        if not feedback_gain >= 0:
            raise ValueError(f"feedback_gain must be >= 0, got feedback_gain={feedback_gain}")
        self.feedback_gain = feedback_gain
        self.feedback_limit = feedback_limit_rpm * RAD_S_PER_RPM
        if not dump_time_s >= 0:
            raise ValueError(f"dump_time_s must be >= 0, got dump_time_s={dump_time_s}")
        self.dump_time = dump_time_s

    def hold_target(self, x: np.ndarray) -> np.ndarray:
        """Feedforward target of the ratio law: the held speed corrected by the measured error."""
        w = x[:, 2]
        err = self.hold_speed - w
        c = self.params.powertrain.cvpst
        held = (x[:, 3] < c.rc_max - 1e-4) | (np.rint(x[:, 4]) > 0)
        # Feedback only once the engine is held: on the approach (error > half the limit) it would
        # add to a target the feedforward already reaches, and overshoot the redline (3515 rpm).
        near = held & (np.abs(err) < 0.5 * self.feedback_limit)
        corr = np.clip(self.feedback_gain * err, -self.feedback_limit, self.feedback_limit)
        return self.hold_speed + np.where(near, corr, 0.0)

    def throttle(self, x: np.ndarray) -> np.ndarray:
        """Throttle in [0, 1]: wide open."""
        return np.ones(x.shape[0])

    def _act(self, x: np.ndarray, observation: np.ndarray) -> np.ndarray:
        a0 = self.ratio_action(observation, self.hold_target(x))
        if self.dump_time > 0:
            speed, accel, target = x[:, 0], x[:, 1], x[:, 7]
            near = (target - speed) < self.dump_time * np.maximum(accel, 0.1)
            a0 = np.where(near, -1.0, a0)
        return np.stack([a0, 2.0 * self.throttle(x) - 1.0], axis=1)


class ThesisBestFuel(RedlineHold):
    """Thesis best-fuel-economy acceleration: the redline stages on the 82 → 148 N·m torque line."""

    name = "thesis-bfe"

    def __init__(self, params: EnvParams, line: TorqueLine | None = None, **kwargs: Any) -> None:
        """Build the controller; ``kwargs`` as :class:`RedlineHold` (no end-of-run dump: the thesis's)."""
        kwargs.setdefault("dump_time_s", 0.0)
        super().__init__(params, **kwargs)
        self.line = TorqueLine() if line is None else line

    def throttle(self, x: np.ndarray) -> np.ndarray:
        """Throttle that puts the engine on the torque line at the predicted mid-step speed."""
        pt = self.params.powertrain
        w = self.mid_step_engine_speed(x, self.hold_speed)
        return np.asarray(throttle_for_torque(pt, w, self.line(w)), dtype=np.float64)


class OptimalOperatingLine(_ObservationController):
    """The E-line controller: least-fuel engine speed and torque for the power the task asks for.

    Args:
        params: The env's parameters.
        margin_s: Budgeted tasks: aim to reach the target this long before the budget ends, s.
        min_horizon_s: Below this remaining horizon the demand is the maximum power, s.
    """

    name = "ool"

    def __init__(self, params: EnvParams, margin_s: float = 1.0, min_horizon_s: float = 0.5) -> None:
        """Build the controller for the env described by ``params``."""
        super().__init__(params)
        pt = params.powertrain
        self.line = eng.best_efficiency_line(pt.engine)
        self.max_power = float(self.line.power[-1])
        self.margin = margin_s
        self.min_horizon = min_horizon_s
        v = pt.vehicle
        # Nominal translational + wheel-side inertia (the engine is on the line, ~constant speed).
        self.mass = v.total_mass + v.wheel_side_inertia / v.wheel_radius**2

    def power_demand(self, x: np.ndarray) -> np.ndarray:
        """Engine power the task asks for, W (class docstring)."""
        n = x.shape[0]
        if not self.params.task.budgeted:
            return np.full(n, self.max_power)
        pt = self.params.powertrain
        speed, target, time_left, grade = x[:, 0], x[:, 7], x[:, 9], x[:, 11]
        speed = np.maximum(speed, 0.0)
        horizon = time_left - self.margin
        v_bar = 0.5 * (speed + target)
        load = veh.road_load(v_bar, pt.vehicle, grade_percent=grade)
        wheel = self.mass * (target**2 - speed**2) / (2.0 * np.maximum(horizon, 1e-3)) + load * v_bar
        gear = np.rint(x[:, 4]).astype(np.int64)
        eta = pt.transmission_efficiency(np.clip(x[:, 3], pt.cvpst.rc_min, pt.cvpst.rc_max), gear)
        power = wheel / eta
        return np.where(horizon > self.min_horizon, np.clip(power, 0.0, self.max_power), self.max_power)

    def _act(self, x: np.ndarray, observation: np.ndarray) -> np.ndarray:
        pt = self.params.powertrain
        power = self.power_demand(x)
        cap = pt.engine.max_speed - REDLINE_MARGIN_RPM * RAD_S_PER_RPM  # the line ends at the redline
        w_line = np.clip(self.line.speed_for(power), pt.engine.idle_speed, cap)
        a0 = self.ratio_action(observation, w_line)
        w = self.mid_step_engine_speed(x, pt.engine.max_speed)
        torque = power / np.maximum(w, 1e-6)
        throttle = np.asarray(throttle_for_torque(pt, w, torque), dtype=np.float64)
        return np.stack([a0, 2.0 * throttle - 1.0], axis=1)


BASELINES: dict[str, type[_ObservationController]] = {
    "redline": RedlineHold,
    "thesis-bfe": ThesisBestFuel,
    "ool": OptimalOperatingLine,
}
"""Reach-speed baselines (Accel, EcoAccel): name (as on the ``cvpst evaluate --agents`` list) → class."""

CYCLE_BASELINES: dict[str, type[CycleTracker]] = {
    "cycle-tracker": CycleTracker,
}
"""Drive-cycle baselines (Cycle-v0, :mod:`agents.cycle_baselines`): name → class."""

AGENTS: dict[str, type[ObservationPolicy]] = {**BASELINES, **CYCLE_BASELINES}
"""Every baseline name ``cvpst evaluate --agents`` and the residual PPO (:mod:`agents.residual`) accept."""


def make_baseline(name: str, params: EnvParams, **kwargs: Any) -> ObservationPolicy:
    """The baseline called ``name`` (a key of :data:`AGENTS`) for the env described by ``params``."""
    if name not in AGENTS:
        raise ValueError(f"baseline must be one of {sorted(AGENTS)}, got {name!r}")
    return AGENTS[name](params, **kwargs)
