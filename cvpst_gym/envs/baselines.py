"""Baseline controllers for the environments, with SB3's ``predict`` signature.

:class:`EngineSpeedTracker` reads only the observation: it unscales speed, acceleration, variator
ratio and gear, and picks the ratio-rate action that brings the engine to a target speed at the
end of the step (dead-beat on the kinematics ``ωe = rtf V / r``, thesis eq. 3-5), with a fixed
throttle. At 3450 rpm and full throttle it is the thesis's torque-limited schedule (stages I–III)
in discrete time; at a lower speed and part throttle, an economy schedule.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from cvpst_gym.envs.params import EnvParams
from cvpst_gym.envs.policy import ObservationPolicy
from cvpst_gym.units import RAD_S_PER_RPM


class EngineSpeedTracker(ObservationPolicy):
    """Hold the engine at ``engine_speed_rpm`` through the variator, throttle fixed."""

    name = "engine-speed-tracker"

    def __init__(self, params: EnvParams, engine_speed_rpm: float = 3450.0, throttle: float = 1.0) -> None:
        """Track ``engine_speed_rpm`` at ``throttle`` ∈ [0, 1] on the env described by ``params``."""
        if not 0.0 <= throttle <= 1.0:
            raise ValueError(f"throttle must be in [0, 1], got throttle={throttle}")
        super().__init__(params)
        self.engine_speed = engine_speed_rpm * RAD_S_PER_RPM
        self.throttle = throttle

    def batch_predict(
        self, observation: np.ndarray, state: Any, episode_start: np.ndarray | None, deterministic: bool
    ) -> tuple[np.ndarray, Any]:
        """Actions for a batch ``(n, 12)``: the dead-beat ratio rate, the fixed throttle."""
        x = self.physical(observation)
        p = self.params
        pt = p.powertrain
        v_next = x[:, 0] + x[:, 1] * p.dt
        rc, gear = x[:, 3], np.rint(x[:, 4]).astype(np.int64)
        r = pt.vehicle.wheel_radius
        input_speed = x[:, 5] * x[:, 0] / r
        rtf = self.engine_speed * r / np.maximum(v_next, 1e-3)
        rc_target = pt.variator_ratio_for_total(rtf, gear)
        a0 = np.clip((rc_target - rc) / (p.rc_rate_max * p.dt), -1.0, 1.0)
        a0 = np.where((v_next > 0.1) & (input_speed >= pt.clutch_speed), a0, 0.0)
        c = pt.cvpst
        into_stop = ((rc >= c.rc_max - 1e-6) & (gear == 0) & (a0 > 0)) | (
            (rc <= c.rc_min + 1e-6) & (gear == pt.n_gears - 1) & (a0 < 0)
        )
        a0 = np.where(into_stop, 0.0, a0)  # never push the variator into a stop
        return np.stack([a0, np.full_like(a0, 2.0 * self.throttle - 1.0)], axis=1), state
