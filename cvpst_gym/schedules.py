"""The thesis's acceleration schedules, as data for the compiled simulator (:mod:`cvpst_gym.simulator`).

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

A schedule is data, not callbacks: :meth:`Schedule.spec` packs it into a float vector (layout
``S_*``) and three compiled kernels read it, the control law of a mode (:func:`controls_k`), the
event function of a mode (:func:`event_k`; the event fires when it goes from negative to ≥ 0) and
the transition when it fires (:func:`transition_k`). Modes are the ints ``M_*``, named in
:data:`MODE_NAMES`; the simulator's whole loop is compiled around them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from cvpst_gym import integrate as itg
from cvpst_gym.physics.cvpst import C_RC_MIN
from cvpst_gym.physics.engine import E_MAX
from cvpst_gym.physics.jit import njit_inline
from cvpst_gym.physics.vectorize import FloatOrArray, call
from cvpst_gym.physics.vehicle import V_RADIUS
from cvpst_gym.powertrain import P_N_GEARS, REV_CUT_FROM_SPEED, Powertrain, pack, variator_ratio_for_total_k
from cvpst_gym.units import RAD_S_PER_RPM

M_GEAR, M_SHIFTING, M_STAGE_I, M_STAGE_II, M_STAGE_III = range(5)
"""Modes: a step-box gear engaged; a shift's torque interruption; the CVPST's stages I, II, III."""
MODE_NAMES = ("gear", "shifting", "stage I", "stage II", "stage III")
"""The modes' names, as the simulator's event list gives them (index: ``M_*``)."""

S_CVPST, S_LINE_C, S_LINE_TOP, S_LINE_RPM, S_UPSHIFT_SPEED, S_SHIFT_TIME, S_STEP_UP = range(7)
"""Layout of a schedule's spec: CVPST stages (1) or step box (0); the BFEA torque line (NaN: wide-open
throttle); the step box's upshift engine speed, rad/s; the shift's torque interruption, s; whether the
CVPST shifts its step-up gear at rc_min (1) or stays in its first gear (0)."""
N_SPEC = 7


def throttle_for_torque(pt: Powertrain, engine_speed: npt.ArrayLike, torque: npt.ArrayLike) -> FloatOrArray:
    """Throttle in [0, 1] that makes the engine deliver ``torque`` (N·m) at ``engine_speed``."""
    return call(itg.throttle_for_torque_k, pack(pt), engine_speed, torque)


@dataclass(frozen=True)
class TorqueLine:
    """A straight BFEA torque line ``Te = c + slope · N`` (N·m, N in rpm), thesis 6.2.2."""

    c: float = 82.0
    top: float = 148.0
    top_rpm: float = 3500.0

    def __call__(self, engine_speed: npt.ArrayLike) -> FloatOrArray:
        """Torque (N·m) at engine speed (rad/s)."""
        return call(itg.line_torque_k, None, self.c, self.top, self.top_rpm, engine_speed)

    @property
    def controls(self) -> tuple[float, float, float]:
        """The line ``(c, top, top_rpm)`` as the control row takes it (``integrate.U_LINE_*``)."""
        return (self.c, self.top, self.top_rpm)

    def throttle(self, pt: Powertrain, y: npt.ArrayLike, gear: npt.ArrayLike) -> float:
        """Throttle that puts the engine of the (one-car) state ``y`` on this line."""
        yy = np.ascontiguousarray(np.asarray(y, dtype=float).reshape(itg.N_STATE, -1)[:, 0])
        g = int(np.asarray(gear).reshape(-1)[0])
        return float(itg.line_throttle_k(pack(pt), yy, g, self.c, self.top, self.top_rpm))


class Schedule:
    """A controller for the simulator: its start, and its modes' laws, events and transitions as data."""

    name: str
    shift_time: float
    line: TorqueLine | None

    def start(self, pt: Powertrain) -> tuple[int, int, float]:
        """Initial (mode ``M_*``, gear, variator ratio)."""
        raise NotImplementedError

    def spec(self, pt: Powertrain) -> np.ndarray:
        """The schedule as the kernels read it (layout ``S_*``)."""
        s = np.zeros(N_SPEC)
        s[S_LINE_C : S_LINE_RPM + 1] = np.nan if self.line is None else self.line.controls
        s[S_SHIFT_TIME] = self.shift_time
        return s


@dataclass
class _StepBox(Schedule):
    shift_time: float = 0.0
    line: TorqueLine | None = None

    def start(self, pt: Powertrain) -> tuple[int, int, float]:
        if pt.transmission != "step":
            raise ValueError(f"{self.name} needs transmission='step', got {pt.transmission!r}")
        return M_GEAR, 0, np.nan

    def _upshift_speed(self, pt: Powertrain) -> float:
        return pt.engine.max_speed

    def spec(self, pt: Powertrain) -> np.ndarray:
        s = super().spec(pt)
        s[S_UPSHIFT_SPEED] = self._upshift_speed(pt)
        return s


@dataclass
class StepTorqueLimited(_StepBox):
    """Five-speed manual, torque-limited acceleration: WOT, shift when the engine reaches redline."""

    name: str = "tla"


@dataclass
class StepBestFuel(_StepBox):
    """Five-speed automatic, best fuel economy (assumed torque lines and shift speed; see module)."""

    name: str = "bfea"
    line: TorqueLine | None = TorqueLine()
    upshift_rpm: float = 2000.0

    def _upshift_speed(self, pt: Powertrain) -> float:
        return self.upshift_rpm * RAD_S_PER_RPM


@dataclass
class _CVPSTStages(Schedule):
    """The thesis's stages.

    ``initial_stage="stage II"`` with ``initial_rc`` starts at the redline hold (the closed forms of
    eq. 5-23 … 5-27); ``step_up=False`` stays in the first step-up gear.
    """

    shift_time: float = 0.0
    line: TorqueLine | None = None
    initial_stage: str = "stage I"
    initial_rc: float | None = None
    step_up: bool = True

    def start(self, pt: Powertrain) -> tuple[int, int, float]:
        if pt.transmission != "cvpst":
            raise ValueError(f"{self.name} needs transmission='cvpst', got {pt.transmission!r}")
        if self.initial_stage not in ("stage I", "stage II"):
            raise ValueError(f"initial_stage must be 'stage I' or 'stage II', got {self.initial_stage!r}")
        rc = pt.cvpst.rc_max if self.initial_rc is None else self.initial_rc
        return MODE_NAMES.index(self.initial_stage), 0, rc

    def spec(self, pt: Powertrain) -> np.ndarray:
        s = super().spec(pt)
        s[S_CVPST] = 1.0
        s[S_STEP_UP] = float(self.step_up)
        return s


@dataclass
class CVPSTTorqueLimited(_CVPSTStages):
    """CVPST torque-limited acceleration: the thesis's three stages at wide-open throttle."""

    name: str = "tla"


@dataclass
class CVPSTBestFuel(_CVPSTStages):
    """CVPST best-fuel-economy acceleration on the thesis's 82 → 148 N·m torque line."""

    name: str = "bfea"
    line: TorqueLine | None = TorqueLine()


def schedule_for(transmission: str, schedule: str, shift_time: float = 0.0) -> Schedule:
    """The schedule object for a CLI-style (transmission, schedule) pair."""
    table: dict[tuple[str, str], type[Schedule]] = {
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
    return cls(shift_time=shift_time)  # type: ignore[call-arg]


# ---------------------------------------------------------------------------------------------
# Kernels: a mode's law, event function and transition (read by cvpst_gym.simulator.simulate_k)
# ---------------------------------------------------------------------------------------------


@njit_inline
def controls_k(P: np.ndarray, S: np.ndarray, mode: int, u: np.ndarray) -> None:
    """The control row (layout :data:`cvpst_gym.integrate.U_RATE` …) of ``mode`` into ``u``."""
    u[itg.U_RATE] = 0.0
    u[itg.U_HOLD] = math.nan
    u[itg.U_BRAKE] = 0.0
    u[itg.U_REV_CUT] = REV_CUT_FROM_SPEED
    if mode == M_SHIFTING:  # the torque interrupted, no torque line
        u[itg.U_THROTTLE] = 0.0
        u[itg.U_DISENGAGED] = 1.0
        u[itg.U_LINE_C] = math.nan
        u[itg.U_LINE_TOP] = math.nan
        u[itg.U_LINE_RPM] = math.nan
        return
    line = not math.isnan(S[S_LINE_C])
    u[itg.U_THROTTLE] = 0.0 if (line and S[S_CVPST] == 0.0) else 1.0  # ignored under a line
    u[itg.U_DISENGAGED] = 0.0
    u[itg.U_LINE_C] = S[S_LINE_C]
    u[itg.U_LINE_TOP] = S[S_LINE_TOP]
    u[itg.U_LINE_RPM] = S[S_LINE_RPM]
    if mode == M_STAGE_II or mode == M_STAGE_III:
        u[itg.U_HOLD] = P[E_MAX]


@njit_inline
def event_k(
    P: np.ndarray, S: np.ndarray, mode: int, t: float, t_end: float, y: np.ndarray, gear: int
) -> float:
    """The event function of ``mode`` at ``(t, y, gear)``; ``t_end``: when the running shift ends."""
    if mode == M_SHIFTING:
        return t - t_end
    if mode == M_STAGE_I:
        return itg.engine_speed_k(P, y, gear) - P[E_MAX]
    if gear >= int(P[P_N_GEARS]) - 1 or (S[S_CVPST] != 0.0 and S[S_STEP_UP] == 0.0):
        return -1.0
    if mode == M_GEAR:
        return itg.engine_speed_k(P, y, gear) - S[S_UPSHIFT_SPEED]
    v = max(y[itg.SPEED], 1e-9)  # stages II and III: the held ratio reaches rc_min
    rc_hold = variator_ratio_for_total_k(P, gear, P[E_MAX] * P[V_RADIUS] / v)
    return P[C_RC_MIN] - rc_hold


@njit_inline
def transition_k(
    P: np.ndarray, S: np.ndarray, mode: int, t: float, y: np.ndarray, gear: int
) -> tuple[int, int, float]:
    """New (mode, gear, shift end time) after ``mode``'s event fired at ``t``; ``y`` is changed in place.

    The shift end time is NaN unless the new mode is ``M_SHIFTING`` (the only mode that reads it).
    """
    shift = S[S_SHIFT_TIME] > 0.0
    t_end = t + S[S_SHIFT_TIME] if shift else math.nan
    if S[S_CVPST] == 0.0:
        if mode == M_SHIFTING:
            return M_GEAR, gear, math.nan
        return (M_SHIFTING if shift else M_GEAR), gear + 1, t_end
    if mode == M_STAGE_I:
        return M_STAGE_II, gear, math.nan
    if mode == M_SHIFTING:
        return M_STAGE_III, gear, math.nan
    y[itg.VARIATOR_RATIO] = P[C_RC_MIN]  # the step-up shift at rc_min, total ratio kept (eq. 5-13)
    itg.shift_k(P, y, gear, gear + 1)
    return (M_SHIFTING if shift else M_STAGE_III), gear + 1, t_end
