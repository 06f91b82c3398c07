"""The thesis's acceleration schedules, as controllers for :func:`cvpst_gym.simulator.simulate`.

* :class:`StepTorqueLimited` — five-speed manual, wide-open throttle, shift at the redline
  (thesis 6.2.1, table 6-2).
* :class:`StepBestFuel` — five-speed automatic, best-fuel-economy acceleration (BFEA). The thesis's
  five torque lines (fig. 6-11) are lost; only the first gear's survives in the text (82 → 148 N·m).
  **Assumed here:** the same line in every gear and an upshift at ``upshift_rpm`` (2000 rpm by
  default), an economy shift point that keeps the engine near the bottom of its BSFC bowl. The
  automatic's torque converter is not modelled. Results of this schedule are approximate.
* :class:`CVPSTTorqueLimited` — the three stages of thesis 5.2: I the variator held at rc_max
  until the engine reaches the redline, II the engine held at the redline while the ratio falls,
  III after the step-up shift at rc = rc_min (ratio reset, total ratio continuous), held again.
* :class:`CVPSTBestFuel` — the same stages under the thesis's BFEA torque line,
  ``Te = 82 + (148 − 82) · N / 3500`` N·m (N in rpm), i.e. 148 N·m once held at 3500 rpm.

Each schedule may interrupt the torque during a shift for ``shift_time`` seconds (default 0: the
thesis's instantaneous shifts, 6.1.3).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cvpst_gym import integrate as itg
from cvpst_gym.physics.vectorize import call
from cvpst_gym.powertrain import Powertrain, pack
from cvpst_gym.units import RAD_S_PER_RPM


def throttle_for_torque(pt: Powertrain, engine_speed, torque):
    """Throttle in [0, 1] that makes the engine deliver ``torque`` (N·m) at ``engine_speed``."""
    return call(itg.throttle_for_torque_k, pack(pt), engine_speed, torque)


@dataclass(frozen=True)
class TorqueLine:
    """A straight BFEA torque line ``Te = c + slope · N`` (N·m, N in rpm), thesis 6.2.2."""

    c: float = 82.0
    top: float = 148.0
    top_rpm: float = 3500.0

    def __call__(self, engine_speed):
        """Torque (N·m) at engine speed (rad/s)."""
        return call(itg.line_torque_k, None, self.c, self.top, self.top_rpm, engine_speed)

    @property
    def controls(self) -> tuple[float, float, float]:
        """The line as :class:`~cvpst_gym.integrate.Controls` take it (``torque_line``)."""
        return (self.c, self.top, self.top_rpm)

    def throttle(self, pt: Powertrain, y, gear) -> float:
        """Throttle that puts the engine of the (one-car) state ``y`` on this line."""
        yy = np.ascontiguousarray(np.asarray(y, dtype=float).reshape(itg.N_STATE, -1)[:, 0])
        g = int(np.asarray(gear).reshape(-1)[0])
        return float(itg.line_throttle_k(pack(pt), yy, g, self.c, self.top, self.top_rpm))


def _engine_speed(pt: Powertrain, y, gear):
    """Kinematic engine speed (rad/s) of the state, clutch-held speed respected."""
    yy = np.ascontiguousarray(np.asarray(y, dtype=float).reshape(itg.N_STATE, -1)[:, 0])
    return float(itg.engine_speed_k(pack(pt), yy, int(np.asarray(gear).reshape(-1)[0])))


@dataclass
class _StepBox:
    shift_time: float = 0.0
    _t_end: float = 0.0

    def start(self, pt: Powertrain):
        if pt.transmission != "step":
            raise ValueError(f"{self.name} needs transmission='step', got {pt.transmission!r}")
        return "gear", 0, np.nan

    def _controls(self) -> itg.Controls:
        return itg.Controls(0.0, 1.0)

    def _upshift_speed(self, pt: Powertrain) -> float:
        return pt.engine.max_speed

    def law(self, pt: Powertrain, mode: str) -> itg.Controls:
        if mode == "shifting":
            return itg.Controls(0.0, 0.0, None, True)
        return self._controls()

    def events(self, pt, mode, t, y, gear):
        if mode == "shifting":
            return np.array([t - self._t_end])
        if gear >= pt.n_gears - 1:
            return np.array([-1.0])
        return np.array([_engine_speed(pt, y, gear) - self._upshift_speed(pt)])

    def transition(self, pt, mode, event, t, y, gear):
        if mode == "shifting":
            return "gear", gear, y
        if self.shift_time > 0:
            self._t_end = t + self.shift_time
            return "shifting", gear + 1, y
        return "gear", gear + 1, y


@dataclass
class StepTorqueLimited(_StepBox):
    """Five-speed manual, torque-limited acceleration: WOT, shift when the engine reaches redline."""

    name: str = "tla"


@dataclass
class StepBestFuel(_StepBox):
    """Five-speed automatic, best fuel economy (assumed torque lines and shift speed; see module)."""

    name: str = "bfea"
    line: TorqueLine = TorqueLine()
    upshift_rpm: float = 2000.0

    def _upshift_speed(self, pt: Powertrain) -> float:
        return self.upshift_rpm * RAD_S_PER_RPM

    def _controls(self) -> itg.Controls:
        return itg.Controls(0.0, 0.0, torque_line=self.line.controls)


@dataclass
class _CVPSTStages:
    shift_time: float = 0.0
    _t_end: float = 0.0

    def start(self, pt: Powertrain):
        if pt.transmission != "cvpst":
            raise ValueError(f"{self.name} needs transmission='cvpst', got {pt.transmission!r}")
        return "stage I", 0, pt.cvpst.rc_max

    line: TorqueLine | None = None

    def law(self, pt: Powertrain, mode: str) -> itg.Controls:
        if mode == "shifting":
            return itg.Controls(0.0, 0.0, None, True)
        line = None if self.line is None else self.line.controls
        hold = None if mode == "stage I" else pt.engine.max_speed
        return itg.Controls(0.0, 1.0, hold, torque_line=line)

    def events(self, pt, mode, t, y, gear):
        if mode == "shifting":
            return np.array([t - self._t_end])
        if mode == "stage I":
            return np.array([_engine_speed(pt, y, gear) - pt.engine.max_speed])
        if gear >= pt.n_gears - 1:
            return np.array([-1.0])
        v = max(float(y[itg.SPEED, 0]), 1e-9)
        rtf = pt.engine.max_speed * pt.vehicle.wheel_radius / v
        rc_hold = float(np.asarray(pt.variator_ratio_for_total(rtf, gear)))
        return np.array([pt.cvpst.rc_min - rc_hold])

    def transition(self, pt, mode, event, t, y, gear):
        if mode == "stage I":
            return "stage II", gear, y
        if mode == "shifting":
            return "stage III", gear, y
        y = y.copy()
        state = itg.DriveState(y, np.array([gear]), np.zeros(1), np.zeros(1), np.ones(1, bool))
        y[itg.VARIATOR_RATIO] = pt.cvpst.rc_min
        itg.step_up_shift(pt, state, np.array([True]), np.array([gear + 1]))
        if self.shift_time > 0:
            self._t_end = t + self.shift_time
            return "shifting", gear + 1, state.y
        return "stage III", gear + 1, state.y


@dataclass
class CVPSTTorqueLimited(_CVPSTStages):
    """CVPST torque-limited acceleration: the thesis's three stages at wide-open throttle."""

    name: str = "tla"


@dataclass
class CVPSTBestFuel(_CVPSTStages):
    """CVPST best-fuel-economy acceleration on the thesis's 82 → 148 N·m torque line."""

    name: str = "bfea"
    line: TorqueLine | None = TorqueLine()


def schedule_for(transmission: str, schedule: str, shift_time: float = 0.0):
    """The schedule object for a CLI-style (transmission, schedule) pair."""
    table = {
        ("manual5", "tla"): StepTorqueLimited,
        ("automatic5", "tla"): StepTorqueLimited,
        ("manual5", "bfea"): StepBestFuel,
        ("automatic5", "bfea"): StepBestFuel,
        ("cvpst", "tla"): CVPSTTorqueLimited,
        ("cvpst", "bfea"): CVPSTBestFuel,
    }
    try:
        cls = table[(transmission, schedule)]
    except KeyError:
        raise ValueError(
            f"transmission/schedule must be one of {sorted(table)}, got ({transmission!r}, {schedule!r})"
        ) from None
    if not (shift_time >= 0 and np.isfinite(shift_time)):
        raise ValueError(f"shift_time must be a finite number >= 0 s, got shift_time={shift_time}")
    return cls(shift_time=shift_time)
