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
from typing import NamedTuple

import numpy as np

from cvpst_gym.powertrain import Outputs, Powertrain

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


class Degrees(NamedTuple):
    """Constraint degrees per car (0 fine … 1 violated) and the belt-slip flag."""

    overspeed: np.ndarray
    belt: np.ndarray
    stop: np.ndarray
    belt_slip: np.ndarray


def degrees(
    pt: Powertrain, params: ConstraintParams, out: Outputs, gear: np.ndarray, ratio_action: np.ndarray
) -> Degrees:
    """Constraint degrees of each car from the powertrain outputs and the ratio-rate action ``a₀``."""
    w_max = pt.engine.max_speed
    overspeed = np.clip((out.engine_speed - w_max) / (params.overspeed_margin * w_max), 0.0, 1.0)
    c = pt.cvpst
    load = np.abs(out.belt_torque) / c.belt_torque_capacity
    belt = np.clip((load - params.belt_onset) / (1.0 - params.belt_onset), 0.0, 1.0)
    rc = out.variator_ratio
    at_min = (rc <= c.rc_min + STOP_TOLERANCE) & (ratio_action < 0.0) & (gear >= pt.n_gears - 1)
    at_max = (rc >= c.rc_max - STOP_TOLERANCE) & (ratio_action > 0.0) & (gear <= 0)
    stop = np.where(at_min | at_max, np.abs(ratio_action), 0.0)
    return Degrees(overspeed, belt, stop, load > 1.0)
