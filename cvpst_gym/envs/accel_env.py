"""The scalar Gymnasium environment: a batch of one of :mod:`cvpst_gym.envs.state`."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from cvpst_gym.envs import observation as obs_mod
from cvpst_gym.envs import params as params_mod
from cvpst_gym.envs import state as state_mod


class CVPSTAccelEnv(gym.Env[np.ndarray, np.ndarray]):
    """Accelerate a car with a Continuously Variable Power Split Transmission (Lu 1998).

    ## Description

    The car of Zhijian Lu's 1998 thesis (800 kg, 1.6 L SI engine, 1000–3500 rpm) drives through a
    slipping launch clutch, a CVPST (V-belt variator + planetary gear, power split) and a two-ratio
    step-up gearbox. The agent sets the variator ratio *rate* and the throttle every 0.1 s; the
    physics (:func:`cvpst_gym.powertrain.evaluate`, integrated by :func:`cvpst_gym.integrate.advance_car_k`
    with RK4 and exact ratio-stop and shift events) is the simulator's. The step-up gearbox shifts by
    itself as in the thesis: up when the variator reaches ``rc_min`` and a lower ratio is asked for
    (the variator ratio is reset so that the total ratio is continuous, eq. 5-13), down at ``rc_max``
    (hysteresis: every shift waits ``min_dwell`` = 0.5 s after the last one). The engine never runs
    below idle: the clutch slips until the wheels bring the input shaft up to idle speed.

    The ratio actuator protects the engine as a transmission controller does: no action drives it
    above its mechanical limit, the redline + ``engine_speed_limit_margin`` (10 %: 3850 rpm). At the
    limit with the command pushing it up, the engine is held there, the ratio following the vehicle
    speed, until the command would lower it again; at ``rc_min`` in first the gearbox upshifts
    without waiting for the dwell. Only a road pushing the car past 298 km/h could over-rev it. At
    standstill the ratio stays put (a belt variator cannot shift while its pulleys stand; with the
    car stopped the clutch is open and the variator input stopped) and the gearbox returns to first
    and holds it. ``info`` counts the shifts (``step_up_shifts``), reports the largest engine speed
    inside each step (``engine_speed_max_rpm``, which the overspeed constraint judges) and the
    located time the target was reached (``target_time_s``).

    Two tasks, picked by the ``task`` keyword (one class, several registered ids):

    * ``cvpst_gym/Accel-v0`` (``task="accel"``) — reach the target speed (100 km/h) as fast as possible;
    * ``cvpst_gym/EcoAccel-v0`` (``task="eco_accel"``) — reach it within a time budget (15 s) using as
      little fuel as possible.

    ## Action Space

    ``Box(-1, 1, (2,), float32)``; out-of-range values are clipped, non-finite ones raise ``ValueError``.

    | Num | Action                 | Effect                                                        |
    |-----|------------------------|---------------------------------------------------------------|
    | 0   | variator ratio rate    | ``d rc/dt = a₀ · rc_rate_max`` (4 /s), held at the stops       |
    | 1   | throttle               | throttle ``(a₁ + 1) / 2`` ∈ [0, 1]                            |

    ``rc_rate_max = 4 /s`` sweeps the whole 2.5 → 0.5 span in 0.5 s, the fast end of hydraulic pulley
    actuation in production metal-belt CVTs (``cvpst.rc_rate_max``).

    By keyboard, ``gymnasium.utils.play.play(env)`` (``render_mode="rgb_array"``, pygame installed):
    ↑/↓ pedal, ←/→ variator ratio up/down (:meth:`get_keys_to_action`).

    ## Observation Space

    ``Box(-1, 1, (12,), float32)``: each quantity is mapped affinely from its physical range to
    [-1, 1] and clipped (never NaN/inf). Ranges for the default car and Accel:

    | Num | Observation              | Unit  | Min   | Max  |
    |-----|--------------------------|-------|-------|------|
    | 0   | vehicle speed            | km/h  | 0     | 297.8 |
    | 1   | acceleration             | m/s²  | −20.7 | 22.9 |
    | 2   | engine speed             | rpm   | 0     | 3850 |
    | 3   | variator ratio rc        | —     | 0.5   | 2.5  |
    | 4   | step-up gear (0 = first) | —     | 0     | 1    |
    | 5   | total ratio rtf          | —     | 0     | 15.6 |
    | 6   | last throttle            | —     | 0     | 1    |
    | 7   | target speed             | km/h  | 0     | 200  |
    | 8   | gap to target            | km/h  | −297.8 | 200 |
    | 9   | time left                | s     | 0     | 30   |
    | 10  | belt torque / capacity   | —     | −0.5  | 1.5  |
    | 11  | road grade               | %     | −20   | 20   |

    ## Rewards

    Per step Δt, speed V₀ → V₁, target Vt, start speed Vs, constraint degrees d (0 … 1):

    ``r = w_p (min(V₁,Vt) − min(V₀,Vt))/(Vt − Vs) − w_t Δt − w_f Δm_fuel[g]
    − (w_os d_overspeed + w_b d_belt + w_s d_stop) Δt − w_slip [belt slip ended the episode]
    − w_miss (1 + max(Vt − V₁, 0)/(Vt − Vs)) [budget ran out] − w_shift n_shifts``

    | weight    | Accel | EcoAccel |
    |-----------|-------|----------|
    | w_p       | 1     | 1        |
    | w_t (1/s) | 0.1   | 0        |
    | w_f (1/g) | 0     | 0.02     |
    | w_os, w_b (1/s) | 1 | 1      |
    | w_s (1/s) | 0.05  | 0.05     |
    | w_slip    | 1     | 1        |
    | w_miss    | 0     | 1        |
    | w_shift   | 0.02  | 0.02     |

    Each term is in ``info["reward_<term>"]`` (see :mod:`cvpst_gym.envs.reward`). Constraints
    (:mod:`cvpst_gym.envs.constraints`): engine over the redline at any instant of the step (the
    physics cuts the fuel), belt
    torque over its 150 N·m capacity (belt slip), variator driven into a stop.

    ## Starting State

    Standstill (or ``initial_speed_kmh``), variator at ``rc_max`` in the first step-up gear, engine
    at idle with the clutch open, throttle 0, on a level road with a 10 km/h headwind. ``reset``
    options (``initial_speed_kmh``, ``target_speed_kmh``, ``grade_percent``, ``payload_kg``,
    ``wind_kmh``) override the start; ``randomize={key: [low, high]}`` draws them uniformly from
    ``self.np_random`` at each reset. Invalid options raise ``ValueError``.

    ## Episode End

    Terminated when the car reaches the target speed, or when the belt has slipped for 0.5 s.
    Truncated at the time limit (Accel 30 s, EcoAccel: the 15 s budget, with the miss penalty),
    or at ``time_limit_s`` when given, in steps of ``dt``. The spec registers no
    ``max_episode_steps``: the env's own limit follows its keywords.

    ## Arguments

    | Argument            | Default  | Meaning                                                     |
    |---------------------|----------|-------------------------------------------------------------|
    | `task`              | "accel"  | "accel" or "eco_accel"                                      |
    | `powertrain`        | None     | YAML file or {vehicle:, engine:, cvpst:} overrides (config) |
    | `target_speed_kmh`  | 100      | target speed                                                |
    | `initial_speed_kmh` | 0        | speed at reset                                              |
    | `time_limit_s`      | 30 / 15  | time limit / budget                                         |
    | `grade_percent`, `payload_kg`, `wind_kmh` | 0, 0, 10 | road and load                        |
    | `reward`            | preset   | weight overrides (`progress`, `time`, `fuel`, ...)          |
    | `constraints`       | {}       | `overspeed_margin`, `belt_onset`, `belt_slip_time`          |
    | `randomize`         | {}       | option key → [low, high]                                    |
    | `dt`, `n_substeps`  | 0.1, 1   | step (s) and RK4 sub-steps                                  |
    | `rc_rate_max`       | 4.0      | ratio rate at full action, 1/s                              |
    | `min_dwell`         | 0.5      | least time between step-up shifts, s                        |
    | `engine_speed_limit_margin` | 0.1 | engine's mechanical limit above the redline, fraction |
    | `render_mode`       | None     | "rgb_array": a dashboard image                              |

    ## Version History

    * v0: Initial version (physics core of Lu 1998 with the consistent inertia model, clutch launch).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(self, render_mode: str | None = None, **kwargs: Any) -> None:
        """Build the environment from the keyword arguments of :func:`cvpst_gym.envs.params.make_params`."""
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode must be one of {self.metadata['render_modes']}, got {render_mode!r}"
            )
        self.params = params_mod.make_params(**kwargs)
        self.render_mode = render_mode
        lo, hi = params_mod.observation_bounds(self.params)
        self.observation_space = spaces.Box(lo, hi, dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, (2,), dtype=np.float32)
        self._state: state_mod.EnvState | None = None
        self._info: dict[str, Any] | None = None
        self._info_of = obs_mod.InfoScalars(self.params.kernel.info_keys)
        self._buffers = state_mod.step_buffers(self.params, 1)
        self._dashboard: Any = None

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Start an episode (options: see the class docstring)."""
        super().reset(seed=seed)
        self._state, obs, rows = state_mod.reset_batch(self.params, [self.np_random], options)
        self._info = info = self._info_of(rows)
        return obs[0], info

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Advance 0.1 s (``dt``) under ``action``."""
        if self._state is None:
            raise RuntimeError("call reset() before step()")
        step = state_mod.step_batch(self.params, self._state, action, self._buffers)
        _, obs, reward, term, trunc, rows = step
        self._info = info = self._info_of(rows)
        return obs[0], float(reward[0]), bool(term[0]), bool(trunc[0]), info

    def render(self) -> np.ndarray | None:
        """The dashboard as an RGB array (``render_mode="rgb_array"``)."""
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode='rgb_array'")
            return None
        if self._info is None:
            raise RuntimeError("call reset() before render()")
        from cvpst_gym.envs.render import Dashboard

        if self._dashboard is None:
            self._dashboard = Dashboard(self.params)
        return self._dashboard.draw(self._info)

    def get_keys_to_action(self) -> dict[tuple[int, ...], np.ndarray]:
        """Arrow keys → actions for :func:`gymnasium.utils.play.play` (:mod:`cvpst_gym.envs.keys`).

        ``play(gym.make(id, render_mode="rgb_array"))``: ↑/↓ pedal, ←/→ variator ratio up/down.
        """
        from cvpst_gym.envs.keys import keys_to_action

        return keys_to_action()

    def close(self) -> None:
        """Release the dashboard figure."""
        if self._dashboard is not None:
            self._dashboard.close()
            self._dashboard = None

    def __getstate__(self) -> dict[str, Any]:
        """Pickle everything but the dashboard figure (redrawn on demand)."""
        d = self.__dict__.copy()
        d["_dashboard"] = None
        return d

    def __deepcopy__(self, memo: dict[int, Any]) -> CVPSTAccelEnv:
        """Deep copy without the dashboard figure."""
        import copy

        new = self.__class__.__new__(self.__class__)
        memo[id(self)] = new
        for k, v in self.__dict__.items():
            new.__dict__[k] = None if k == "_dashboard" else copy.deepcopy(v, memo)
        return new
