"""Constraint monitor: how far each operating limit is violated, as a degree 0 (fine) … 1 (violated).

Three limits of the CVPST car are watched (the reward and the termination read the degrees, the
dynamics never do; the physics already cuts fuel above the redline, see
:func:`cvpst_gym.physics.engine.engine_torque`):

* **overspeed** — engine speed above the redline ωemax: ``clip((ωe − ωemax) / (m ωemax), 0, 1)``
  with ``m = overspeed_margin`` (1 once the engine is ``m`` × redline above it);
* **belt** — torque on the primary pulley against its capacity Tb,max:
  ``clip((|T_CVT| / Tb,max − onset) / (1 − onset), 0, 1)``; at 1 the belt slips
  (:attr:`Degrees.belt_slip`), which ends the episode if it lasts ``belt_slip_time`` seconds;
* **stop** — the variator driven into one of its stops: ``|a₀|`` when rc sits at a stop and the
  ratio-rate action pushes into it (the command is wasted), else 0. Reaching ``rc_min`` in the
  first step-up gear is not a stop (the gearbox shifts up there).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cvpst_gym.physics.jit import njit_inline

STOP_TOLERANCE = 1e-9
"""How close rc must be to a stop to count as sitting on it (same order as the integrator's)."""


@dataclass(frozen=True, slots=True)
class ConstraintParams:
    """Where each constraint degree starts to rise and when a violation ends the episode."""

    overspeed_margin: float = 0.05
    """Fraction of the redline above it at which the overspeed degree reaches 1 (5 % = 175 rpm)."""
    belt_onset: float = 0.9
    """Fraction of the belt torque capacity where the belt degree starts to rise."""
    belt_slip_time: float = 0.5
    """Seconds of belt torque over capacity (slip) after which the episode terminates."""

    def __post_init__(self) -> None:
        """Check the ranges."""
        if not (0.0 < self.overspeed_margin <= 1.0):
            raise ValueError(
                f"overspeed_margin must be in (0, 1], got overspeed_margin={self.overspeed_margin}"
            )
        if not (0.0 <= self.belt_onset < 1.0):
            raise ValueError(f"belt_onset must be in [0, 1), got belt_onset={self.belt_onset}")
        if not (self.belt_slip_time >= 0.0 and np.isfinite(self.belt_slip_time)):
            raise ValueError(f"belt_slip_time must be a finite number >= 0 s, got {self.belt_slip_time}")


@njit_inline
def degrees_k(
    max_speed: float,
    overspeed_margin: float,
    belt_capacity: float,
    belt_onset: float,
    rc_min: float,
    rc_max: float,
    top_gear: int,
    engine_speed: float,
    belt_torque: float,
    rc: float,
    gear: int,
    ratio_action: float,
    out: np.ndarray,
) -> None:
    """The degrees of one car (module docstring) into ``out``: overspeed, belt, stop, belt slip (0/1)."""
    out[0] = min(max((engine_speed - max_speed) / (overspeed_margin * max_speed), 0.0), 1.0)
    load = abs(belt_torque) / belt_capacity
    out[1] = min(max((load - belt_onset) / (1.0 - belt_onset), 0.0), 1.0)
    at_min = rc <= rc_min + STOP_TOLERANCE and ratio_action < 0.0 and gear >= top_gear
    at_max = rc >= rc_max - STOP_TOLERANCE and ratio_action > 0.0 and gear <= 0
    out[2] = abs(ratio_action) if (at_min or at_max) else 0.0
    out[3] = 1.0 if load > 1.0 else 0.0
