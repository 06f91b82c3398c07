"""CVPST kinematics, power split, belt loading and efficiency (thesis chapter 4 and eq. 5-17).

The Continuously Variable Power Split Transmission is an input-coupled power split: the input
shaft drives the sun gear and the primary pulley; the secondary pulley drives the counter-shaft
gear, which drives the control gear on the ring; the carrier is the output. Symbols (eq. 4-1):

* ``rg  = rs / rri``  sun-to-ring radius ratio of the planetary gear train,
* ``rcg = ro / rro``  counter-shaft-to-control gear ratio,
* ``rc  = rpo / rps`` variator (belt CVT) ratio, secondary over primary pitch radius.

The ratio and split formulas are plain arithmetic: called from Python they take floats or arrays,
and the same source is compiled for the per-car kernels (``cvpst_ratio_k = njit_inline(cvpst_ratio)``, …).
:func:`cvpst_efficiency_k` reads the flat parameter vector of :func:`pack` (layout ``C_*``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import lru_cache, partial
from typing import cast

import numpy as np
import numpy.typing as npt

from cvpst_gym.physics.jit import njit_inline
from cvpst_gym.physics.layout import C0, Tail, assemble
from cvpst_gym.physics.vectorize import FloatOrArray, call
from cvpst_gym.rules import (
    EFFICIENCY,
    FINITE,
    POSITIVE,
    Names,
    check,
    choice,
    param,
    python_kernel,
    show,
    tuple_of,
)


@dataclass(frozen=True, slots=True)
class CVPSTParams:
    """Parameters of the CVPST and its two-ratio step-up gearbox.

    The defaults are the thesis's *overdrive redesign* (section 4.3.3): rg 0.19, rcg 0.71,
    variator 2.5 … 0.5, step-up ratios 1.55 and 0.46. That is the only set in the thesis whose
    numbers are mutually consistent (CVPST ratio 2.51 … 0.74, the "2.5 ~ 0.75" of table 6-1, and
    step-up continuity 0.46 · 2.51 ≥ 1.55 · 0.74). The table 6-3 gear set (rg 0.28, rcg 0.571)
    is shipped as ``cvpst_gym/configs/cvpst_table63.yml``; see ``docs/thesis-differences.md``.
    """

    rg: float = param(0.19, POSITIVE)
    """Sun/ring radius ratio rg (eq. 4-1); thesis 4.3.3 overdrive redesign."""
    rcg: float = param(0.71, POSITIVE)
    """Counter-shaft/control gear ratio rcg (eq. 4-1); thesis 4.3.3 overdrive redesign."""
    rc_max: float = param(2.5, POSITIVE)
    """Largest variator ratio (thesis table 6-1)."""
    rc_min: float = param(0.5, POSITIVE)
    """Smallest variator ratio (thesis 4.3.3, fig. 5-2)."""
    step_up_ratios: tuple[float, float] = param((1.55, 0.46), tuple_of(POSITIVE, 2))
    """Step-up gearbox ratios rst1, rst2 (thesis table 6-1, eq. 4-28 and 4-32)."""
    step_up_efficiency: float = param(0.9912, EFFICIENCY)
    """Efficiency of the step-up gear mesh: the thesis's program uses its one gear efficiency
    ``eitagear`` here too, so it takes the value fitted on the five-speed (docs/calibration.md)."""
    efficiency_low: tuple[float, float, float] = param((-36.091, 69.84, 59.47), tuple_of(FINITE, 3))
    """Quadratic (percent) of CVPST efficiency for 0.5 <= rc <= 1.0 (eq. 5-17)."""
    efficiency_high: tuple[float, float, float] = param((-4.2592, 7.9364, 89.54), tuple_of(FINITE, 3))
    """Quadratic (percent) of CVPST efficiency for 1.0 <= rc <= 2.0 (eq. 5-17)."""
    efficiency_outside: str = param("extrapolate", choice("extrapolate", "clamp"))
    """Outside the fitted 0.5 … 2.0: ``"extrapolate"`` the quadratics (what the thesis's program
    does up to rc = 2.5, giving 82.8 %) or ``"clamp"`` rc to the fitted range first."""
    belt_torque_capacity: float = param(150.0, POSITIVE)
    """Belt torque capacity at the primary pulley, N·m. The thesis designs with it but gives no
    number for the simulated car; 150 N·m is a small-car metal V-belt rating (assumed)."""
    rc_rate_max: float = param(4.0, POSITIVE)
    """Largest variator ratio rate |d rc/dt|, 1/s: the full 2.5 → 0.5 span in 0.5 s, the fast end
    of hydraulic pulley actuation in production metal-belt CVTs (assumed, documented in docs)."""

    def __post_init__(self) -> None:
        """Check every field against the rule it declares, then the spans, continuity and efficiency."""
        check(self, "cvpst", _cross_cvpst)


def cvpst_ratio(rc: FloatOrArray, rg: FloatOrArray, rcg: FloatOrArray) -> FloatOrArray:
    """CVPST speed ratio ``rt = ω_in / ω_out = rc (1 + rg) / (rc rg + rcg)`` (eq. 4-4)."""
    return rc * (1.0 + rg) / (rc * rg + rcg)


def cvpst_ratio_derivative(rc: FloatOrArray, rg: FloatOrArray, rcg: FloatOrArray) -> FloatOrArray:
    """``d rt / d rc = (1 + rg) rcg / (rc rg + rcg)^2`` (from eq. 4-4); always positive."""
    den = rc * rg + rcg
    return (1.0 + rg) * rcg / (den * den)


def variator_ratio_for(rt: FloatOrArray, rg: FloatOrArray, rcg: FloatOrArray) -> FloatOrArray:
    """Variator ratio that gives CVPST ratio ``rt``: ``rc = rcg rt / (1 + rg − rg rt)`` (inverse of 4-4)."""
    return rcg * rt / (1.0 + rg * (1.0 - rt))


def circulating_power_ratio(rc: FloatOrArray, rg: FloatOrArray, rcg: FloatOrArray) -> FloatOrArray:
    """Circulating power ratio ``γ = −rcg / (rc rg + rcg)`` (eq. 4-8); negative: power splits."""
    return -rcg / (rc * rg + rcg)


def belt_power_share(rc: FloatOrArray, rg: FloatOrArray, rcg: FloatOrArray) -> FloatOrArray:
    """Fraction of input power (and torque) through the belt, ``P_CVT/P_in = rcg/(rc rg + rcg)`` (4-9)."""
    return rcg / (rc * rg + rcg)


def gear_power_share(rc: FloatOrArray, rg: FloatOrArray, rcg: FloatOrArray) -> FloatOrArray:
    """Fraction of input power through the gears, ``P_PGT/P_in = rc rg/(rc rg + rcg)`` (4-10)."""
    return rc * rg / (rc * rg + rcg)


def belt_torque(
    input_torque: FloatOrArray, rc: FloatOrArray, rg: FloatOrArray, rcg: FloatOrArray
) -> FloatOrArray:
    """Torque on the primary pulley ``T_CVT = T_in rcg / (rc rg + rcg)`` (eq. 4-11), N·m."""
    return input_torque * belt_power_share(rc, rg, rcg)


def output_torque(
    input_torque: FloatOrArray, rc: FloatOrArray, rg: FloatOrArray, rcg: FloatOrArray
) -> FloatOrArray:
    """Loss-free output torque ``T_out = T_in · rt`` (eq. 4-12, 4-13), N·m."""
    return input_torque * cvpst_ratio(rc, rg, rcg)


def belt_tension(belt_torque_nm: FloatOrArray, primary_radius: FloatOrArray) -> FloatOrArray:
    """Belt tension ``F_belt = T_CVT / rps`` (eq. 4-17), N, for primary pitch radius ``rps`` (m)."""
    return belt_torque_nm / primary_radius


def crossover_variator_ratio(c0: FloatOrArray, rc_max: FloatOrArray, rc_min: FloatOrArray) -> FloatOrArray:
    """Crossover variator ratio ``rcm = c0 (rcmax − rcmin) + rcmin`` (eq. 4-20)."""
    return c0 * (rc_max - rc_min) + rc_min


def min_second_step_up_ratio(rst1: FloatOrArray, rt_min: FloatOrArray, rt_max: FloatOrArray) -> FloatOrArray:
    """Lower bound on the second step-up ratio for a continuous ratio (eq. 4-30).

    ``rst2 ≥ rst1 · rt_min / rt_max``.
    """
    return rst1 * rt_min / rt_max  # eq. 4-30


# The CVPST block of the parameter vector (:mod:`cvpst_gym.physics.layout`); the step-up
# ratios are a table, starting at the offset held in C_RATIOS_AT.
C_RG, C_RCG, C_RC_MAX, C_RC_MIN, C_ETA_STEP, C_BELT_CAPACITY, C_RATE_MAX, C_OUTSIDE = range(C0, C0 + 8)
C_LO0, C_LO1, C_LO2, C_HI0, C_HI1, C_HI2, C_N_GEARS, C_RATIOS_AT = range(C0 + 8, C0 + 16)


def fill(params: CVPSTParams, head: np.ndarray, tail: Tail) -> None:
    """Write the CVPST's block (layout ``C_*``) of the parameter vector, its step-up ratios to the tail."""
    head[C_RG], head[C_RCG] = params.rg, params.rcg
    head[C_RC_MAX], head[C_RC_MIN] = params.rc_max, params.rc_min
    head[C_ETA_STEP] = params.step_up_efficiency
    head[C_BELT_CAPACITY] = params.belt_torque_capacity
    head[C_RATE_MAX] = params.rc_rate_max
    head[C_OUTSIDE] = 1.0 if params.efficiency_outside == "clamp" else 0.0
    head[C_LO0], head[C_LO1], head[C_LO2] = params.efficiency_low
    head[C_HI0], head[C_HI1], head[C_HI2] = params.efficiency_high
    head[C_N_GEARS] = len(params.step_up_ratios)
    head[C_RATIOS_AT] = tail.add(params.step_up_ratios)


@lru_cache(maxsize=64)
def pack(params: CVPSTParams) -> np.ndarray:
    """A parameter vector (:mod:`cvpst_gym.physics.layout`) holding this CVPST."""
    return assemble(partial(fill, params))


# The functions of three ratios above, compiled; the kernels call them on floats only.
_Of3Floats = Callable[[float, float, float], float]
cvpst_ratio_k = cast(_Of3Floats, njit_inline(cvpst_ratio))
cvpst_ratio_derivative_k = cast(_Of3Floats, njit_inline(cvpst_ratio_derivative))
variator_ratio_for_k = cast(_Of3Floats, njit_inline(variator_ratio_for))
belt_power_share_k = cast(_Of3Floats, njit_inline(belt_power_share))


@njit_inline
def cvpst_efficiency_k(p: np.ndarray, rc: float) -> float:
    """CVPST efficiency (fraction) vs variator ratio, the two quadratics of eq. 5-17 (see below)."""
    if p[C_OUTSIDE] == 1.0:
        rc = min(max(rc, 0.5), 2.0)
    if rc <= 1.0:
        eta = (p[C_LO0] * rc + p[C_LO1]) * rc + p[C_LO2]
    else:
        eta = (p[C_HI0] * rc + p[C_HI1]) * rc + p[C_HI2]
    return min(max(eta * 0.01, 0.05), 1.0)


def _cross_cvpst(p: CVPSTParams, n: Names) -> None:
    """rc_max > rc_min, step-up ratios decreasing and continuous (eq. 4-30), efficiency in range (5-17).

    The efficiency is the kernel's own eq. 5-17 (:func:`cvpst_efficiency_k`, run as Python) on a
    201-point grid from rc_min to rc_max; it must stay off the kernel's floor (5 %) and cap (100 %),
    which are there only to keep a wild extrapolation finite.
    """
    if not p.rc_max > p.rc_min:
        raise n.error(
            f"{n.key('rc_max')} must exceed {n.key('rc_min')}, "
            f"got rc_max={show(p.rc_max)}, rc_min={show(p.rc_min)}"
        )
    rst1, rst2 = p.step_up_ratios
    if not rst1 > rst2:
        raise n.error(
            f"{n.key('step_up_ratios')} must be decreasing (first step-up gear the lower gear), "
            f"got {show(list(p.step_up_ratios))}"
        )
    rt_max = float(cvpst_ratio(p.rc_max, p.rg, p.rcg))
    rt_min = float(cvpst_ratio(p.rc_min, p.rg, p.rcg))
    need = float(min_second_step_up_ratio(rst1, rt_min, rt_max))
    if rst2 < need * (1.0 - 1e-9):
        raise n.error(
            f"{n.key('step_up_ratios')} must meet step-up continuity rst2 >= rst1·rtmin/rtmax "
            f"(eq. 4-30) = {need:.6g} (rtmin={rt_min:.6g}, rtmax={rt_max:.6g}), got rst2={show(rst2)}; "
            "the thesis program raises rst2 to that value"
        )
    vector = assemble(partial(fill, p))
    efficiency = python_kernel(cvpst_efficiency_k)
    rc = np.linspace(p.rc_min, p.rc_max, 201)
    eta = np.array([efficiency(vector, x) for x in rc.tolist()])
    off = (eta <= 0.05) | (eta >= 1.0)
    if np.any(off):
        k = int(np.argmax(off))
        raise n.error(
            f"{n.key('efficiency_low')}/{n.key('efficiency_high')} must give an efficiency in (5, 100) % "
            f"between rc_min and rc_max (eq. 5-17; the model clamps it there), got "
            f"{'<= 5' if eta[k] <= 0.05 else '>= 100'} % at rc={rc[k]:.4g}"
        )


def cvpst_efficiency(rc: npt.ArrayLike, params: CVPSTParams = CVPSTParams()) -> FloatOrArray:
    """CVPST efficiency (fraction) vs variator ratio, the two quadratics of eq. 5-17.

    The fit covers 0.5 ≤ rc ≤ 2.0 (fig. 5-2). Outside it the quadratics are extrapolated
    (``efficiency_outside="extrapolate"``, the thesis's own practice, 82.8 % at rc = 2.5) or rc is
    clamped to the fitted range first (``"clamp"``). The result is kept within [0.05, 1] so that a
    wild extrapolation can never make a negative or super-unity efficiency.
    """
    return call(cvpst_efficiency_k, pack(params), rc)
