"""The eight-case CVPST design procedure of appendix A (``cvpstdesignSub``, ``designsubSub``).

:class:`DesignInput` in, :func:`design_cvpst` through the thesis's steps, :class:`DesignResult`
out; the cases are in the package docstring (:mod:`cvpst_gym.design`).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any, NamedTuple

from cvpst_gym.design.equations import (
    continuity_rt_min,
    crossover_coefficient,
    crossover_ratio_for_belt_share,
    cruise_step_up_ratio,
    first_step_up_ratio,
    gear_ratios_from_spans,
    min_second_step_up_ratio,
    overdrive_step_up_ratio,
    peak_efficiency_ratio,
    rt_min_for_crossover,
)
from cvpst_gym.design.gears import GearSizing, _check_finite, _check_positive_finite, _check_teeth, size_gears
from cvpst_gym.physics.cvpst import belt_power_share, crossover_variator_ratio, cvpst_ratio
from cvpst_gym.units import kmh_to_ms, rpm_to_rad_s

STEP_UP_MODES = ("overdrive", "cruise")
CONTINUITY_REMEDIES = ("raise_rst2", "lower_rt_min")

CASE_DESCRIPTIONS = {
    0: "no belt torque capacity, belt torque percentage or crossover given: rt_max, rt_min",
    1: "belt torque capacity Tbmax given",
    2: "belt torque percentage Tb% given",
    3: "crossover coefficient c0 given",
    4: "belt torque capacity Tbmax and belt torque percentage Tb% given",
    5: "belt torque capacity Tbmax and crossover coefficient c0 given",
    6: "belt torque percentage Tb% and crossover coefficient c0 given",
    7: "belt torque capacity Tbmax, belt torque percentage Tb% and crossover coefficient c0 given",
}
"""What each appendix-A design case (``case1``) is given."""

# Thesis message boxes (appendix A, cvpstdesignSub), verbatim.
MSG_BELT_WEAK_CASE4 = (
    "The belt does not have enough torque capacity. Design will be based on the maximum belt torque capacity!"
)
MSG_BELT_WEAK_CASE5 = (
    "The belt does not have enough torque capacity. Design is based on the maximum belt torque capacity!"
)
MSG_BASED_ON_PERCENTAGE = "The design is based on the torque percentage of CVT."
MSG_BASED_ON_CROSSOVER = "The design is based on the crossover coefficient."
# Thesis 4.3.3, after the rt_min remedy.
MSG_CHECK_BELT = "The belt capacity should be checked after this modification."


@dataclass(frozen=True, slots=True)
class DesignInput:
    """What the CVPST design needs; the defaults are the thesis's design example (4.3.3).

    Validated on construction: every rule of appendix A's input checks plus positive, finite
    physical values. Errors are ``ValueError`` naming the field, its value and the rule.
    """

    rt_max: float = 2.5
    """Largest CVPST ratio, at rc = rc_max (4.3.3)."""
    rt_min: float = 1.0
    """Smallest CVPST ratio wanted, at rc = rc_min (4.3.3: "about 1.0"); used in case 0 only,
    otherwise found by eq. 4-25."""
    rc_max: float = 2.5
    """Largest variator ratio (4.3.3, a standard CVT)."""
    rc_min: float = 0.5
    """Smallest variator ratio (4.3.3)."""
    crossover: float | None = None
    """Crossover coefficient c0, 0 < c0 < 1 (eq. 4-20); None = "Unknown" (not given)."""
    belt_share: float | None = None
    """Belt torque percentage Tb% as a fraction: belt share of the input torque at rc = rc_max,
    0 < Tb% < 1 (eq. 4-26; 4.3.3 uses 0.4); None = "Unlimited" (not given)."""
    belt_torque: float | None = None
    """Belt torque capacity Tbmax at the primary pulley, N·m; None = "Unlimited"."""
    engine_torque: float = 158.65
    """Engine maximum torque Temax, N·m: eq. 6-1 at 3500 rpm (the thesis prints 158.5)."""
    rto_max: float = 3.875
    """Largest overall ratio rtotalmax (4.3.3: first gear of the five-speed, table 6-1)."""
    rto_min: float = 0.694
    """Smallest overall ratio rtotalmin, used by the overdrive step-up mode (eq. 4-32; 4.3.3,
    fifth gear of table 6-1)."""
    final_drive: float = 4.0
    """Final drive ratio rf (4.3.3, table 6-1)."""
    wheel_radius: float = 0.3
    """Wheel radius r, m (4.3.3 uses 0.3 m; the simulated car of chapter 6 has 0.279 m)."""
    max_speed: float = kmh_to_ms(100.0)
    """Target speed Vmax, m/s (4.3.3: 100 km/h)."""
    engine_max_speed: float = rpm_to_rad_s(3500.0)
    """Engine maximum operating speed ωemax, rad/s (4.3.3: 3500 rpm = 366.5 rad/s)."""
    step_up_efficiency: float = 0.98
    """Step-up gear mesh efficiency, 0 < η ≤ 1 (appendix A checks η ≤ 1; the value only matters
    to the simulation; 0.98 as in :class:`~cvpst_gym.physics.cvpst.CVPSTParams`, assumed)."""
    step_up_mode: str = "overdrive"
    """How rst2 is chosen: ``"overdrive"``, ``rst2 = rto_min / rth`` (eq. 4-32, what appendix A's
    program does and the 0.46 of table 6-1), or ``"cruise"``, rc = 1 at Vmax (eq. 4-31)."""
    continuity_remedy: str = "raise_rst2"
    """What to do when eq. 4-30 fails: ``"raise_rst2"`` to ``rst1 rt_min / rt_max`` (appendix A,
    designsubSub) or ``"lower_rt_min"`` to ``rst2 rt_max / rst1`` and redesign rg, rcg (the
    text's example, 4.3.3)."""
    ring_teeth: int = 100
    """Ring gear teeth for gear sizing (table 6-3)."""
    control_teeth: int = 56
    """Control gear teeth for gear sizing (table 6-3)."""
    step_up_pinion_teeth: tuple[int, int] = (18, 15)
    """Teeth of the smaller gear of step-up sets 1 and 2 (table 6-3: drive 18, driven 15)."""
    planetary_diametral_pitch: float = 4.0
    """Diametral pitch of the planetary and counter-shaft/control gears, teeth/in (table 6-3)."""
    step_up_diametral_pitch: float = 3.0
    """Diametral pitch of the step-up gears, teeth/in (table 6-3)."""

    def __post_init__(self) -> None:
        """Validate; see :meth:`validate`."""
        self.validate()

    def validate(self) -> None:
        """Check every input rule.

        Appendix A: rtotalmax > rtotalmin, rtmax > rtmin, rcmax > rcmin, step-up efficiency ≤ 1,
        0 < c0 < 1, Tbmax > 0, 0 < Tb% < 100. Physics: every number finite and positive, the
        mode and remedy known, tooth counts whole numbers ≥ 1.

        Raises:
            ValueError: naming the field, its value and the rule broken.
        """
        for name, unit in (
            ("rt_max", ""),
            ("rt_min", ""),
            ("rc_max", ""),
            ("rc_min", ""),
            ("engine_torque", " N·m"),
            ("rto_max", ""),
            ("rto_min", ""),
            ("final_drive", ""),
            ("wheel_radius", " m"),
            ("max_speed", " m/s"),
            ("engine_max_speed", " rad/s"),
            ("step_up_efficiency", ""),
            ("planetary_diametral_pitch", " teeth/in"),
            ("step_up_diametral_pitch", " teeth/in"),
        ):
            _check_positive_finite(name, getattr(self, name), unit)
        for hi, lo in (("rto_max", "rto_min"), ("rt_max", "rt_min"), ("rc_max", "rc_min")):
            if getattr(self, hi) <= getattr(self, lo):
                raise ValueError(
                    f"{hi} must exceed {lo}, got {hi}={getattr(self, hi)}, {lo}={getattr(self, lo)}"
                )
        if self.step_up_efficiency > 1.0:
            raise ValueError(
                f"step_up_efficiency must not exceed 1, got step_up_efficiency={self.step_up_efficiency}"
            )
        if self.crossover is not None:
            _check_finite("crossover", self.crossover)
            if not 0.0 < self.crossover < 1.0:
                raise ValueError(
                    f"crossover must be strictly between 0 and 1 (eq. 4-20), got crossover={self.crossover}"
                )
        if self.belt_share is not None:
            _check_finite("belt_share", self.belt_share)
            if not 0.0 < self.belt_share < 1.0:
                raise ValueError(
                    "belt_share must be strictly between 0 and 1 (0 < Tb% < 100), "
                    f"got belt_share={self.belt_share}"
                )
        if self.belt_torque is not None:
            _check_positive_finite("belt_torque", self.belt_torque, " N·m")
        if self.step_up_mode not in STEP_UP_MODES:
            raise ValueError(
                f"step_up_mode must be one of {STEP_UP_MODES}, got step_up_mode={self.step_up_mode!r}"
            )
        if self.continuity_remedy not in CONTINUITY_REMEDIES:
            raise ValueError(
                f"continuity_remedy must be one of {CONTINUITY_REMEDIES}, "
                f"got continuity_remedy={self.continuity_remedy!r}"
            )
        _check_teeth("ring_teeth", self.ring_teeth)
        _check_teeth("control_teeth", self.control_teeth)
        if not isinstance(self.step_up_pinion_teeth, tuple) or len(self.step_up_pinion_teeth) != 2:
            raise ValueError(
                "step_up_pinion_teeth must be a tuple of two tooth counts, "
                f"got step_up_pinion_teeth={self.step_up_pinion_teeth!r}"
            )
        for teeth in self.step_up_pinion_teeth:
            _check_teeth("step_up_pinion_teeth", teeth)

    @property
    def case(self) -> int:
        """Appendix-A design case 0 … 7 from which of Tbmax, Tb%, c0 are given."""
        given = (
            self.belt_torque is not None,
            self.belt_share is not None,
            self.crossover is not None,
        )
        return {
            (False, False, False): 0,
            (True, False, False): 1,
            (False, True, False): 2,
            (False, False, True): 3,
            (True, True, False): 4,
            (True, False, True): 5,
            (False, True, True): 6,
            (True, True, True): 7,
        }[given]


@dataclass(frozen=True, slots=True)
class DesignResult:
    """A CVPST design: gear ratios, step-up ratios, belt loading and gear sizes."""

    rg: float
    """Sun/ring radius ratio (eq. 4-23)."""
    rcg: float
    """Counter-shaft/control gear ratio (eq. 4-24)."""
    rcm: float
    """Crossover variator ratio rcg/rg, where belt and gears carry equal torque (eq. 4-20)."""
    c0: float
    """Crossover coefficient (eq. 4-20)."""
    rt_max: float
    """CVPST ratio at rc = rc_max (eq. 4-21); equals the input rt_max."""
    rt_min: float
    """CVPST ratio at rc = rc_min (eq. 4-22, 4-25, or the lowered one of the text's remedy)."""
    rth: float
    """CVPST ratio at rc = 1, where its efficiency peaks."""
    rc_max: float
    """Largest variator ratio (input)."""
    rc_min: float
    """Smallest variator ratio (input)."""
    rst1: float
    """First step-up gear ratio (eq. 4-29)."""
    rst2: float
    """Second step-up gear ratio, after any continuity remedy."""
    rst2_cruise: float
    """eq. 4-31 for the design before any continuity remedy."""
    rst2_overdrive: float
    """eq. 4-32 for the design before any continuity remedy."""
    rst2_continuity_min: float
    """Lower bound of eq. 4-30 for the final design, ``rst1 rt_min / rt_max``."""
    rto_max: float
    """Overall ratio at the start, ``rst1 · rt_max`` (eq. 4-27)."""
    rto_at_rc1: float
    """Overall ratio in the second set at rc = 1, ``rst2 · rth`` (eq. 4-27)."""
    rto_min: float
    """Smallest overall ratio, second set at rc = rc_min, ``rst2 · rt_min``."""
    belt_torque_share: float
    """Belt share of the input torque at rc = rc_max (the program's final Tbpercent, eq. 4-11)."""
    belt_power_share_rc_max: float
    """Belt share of the input power at rc = rc_max (eq. 4-9); equals belt_torque_share."""
    belt_power_share_rc_min: float
    """Belt share of the input power at rc = rc_min (eq. 4-9), the largest."""
    belt_torque_rc_max: float
    """Belt torque at rc = rc_max with engine_torque in, N·m (eq. 4-11)."""
    belt_torque_rc_min: float
    """Belt torque at rc = rc_min with engine_torque in, N·m (eq. 4-11)."""
    case: int
    """Appendix-A design case 0 … 7 (see the module docstring)."""
    case_description: str
    """What the case is given."""
    step_up_mode: str
    """The step-up mode used (``"overdrive"`` or ``"cruise"``)."""
    continuity: bool
    """Whether eq. 4-30 held before any remedy (True: no remedy was needed)."""
    remedy: str | None
    """The continuity remedy applied (``"raise_rst2"``, ``"lower_rt_min"``) or None."""
    messages: tuple[str, ...]
    """The program's message boxes (verbatim) and this project's notes (``"Note: ..."``)."""
    gears: GearSizing
    """Gear sizes for the designed ratios (table 6-3)."""
    inputs: DesignInput = field(repr=False)
    """The input the design came from."""

    def to_dict(self) -> dict[str, Any]:
        """JSON-able dict of every field; ``gears`` and ``inputs`` nested."""
        out: dict[str, Any] = {}
        for name in DesignResult.__dataclass_fields__:
            value = getattr(self, name)
            if name == "gears":
                value = value.to_dict()
            elif name == "inputs":
                value = asdict(value)
                value["step_up_pinion_teeth"] = list(value["step_up_pinion_teeth"])
            elif name == "messages":
                value = list(value)
            out[name] = value
        return out


def _rg_rcg(rt_max: float, rt_min: float, rc_max: float, rc_min: float, why: str):
    """Solve eq. 4-23 / 4-24 with the result checked: positive, finite, rg below 1."""
    den_rg = rt_max * rc_min * (rt_min - 1.0) - rt_min * rc_max * (rt_max - 1.0)
    if den_rg == 0.0:
        raise ValueError(
            f"the design has no solution: rt_max={rt_max}, rt_min={rt_min} ({why}), "
            f"rc_max={rc_max}, rc_min={rc_min} make the denominator of eq. 4-23 zero"
        )
    rg, rcg = gear_ratios_from_spans(rt_max, rt_min, rc_max, rc_min)
    if not (math.isfinite(rg) and math.isfinite(rcg) and rg > 0.0 and rcg > 0.0 and rg < 1.0):
        raise ValueError(
            f"rt_max={rt_max}, rt_min={rt_min} ({why}) with rc_max={rc_max}, rc_min={rc_min} "
            f"give rg={rg:.6g}, rcg={rcg:.6g}; a CVPST needs 0 < rg < 1 and rcg > 0 "
            "(eq. 4-23, 4-24): the CVPST span rt_max/rt_min must be narrower than the variator "
            "span rc_max/rc_min, and rt_max large enough"
        )
    return rg, rcg


def design_cvpst(inp: DesignInput | None = None) -> DesignResult:
    """Design a CVPST as appendix A's ``cvpstdesignSub`` and ``designsubSub`` do.

    1. Crossover ratio ``rcm`` from the case (module docstring), then ``rt_min`` (eq. 4-25);
       case 0 takes rt_min as given.
    2. ``rg``, ``rcg`` (eq. 4-23, 4-24); ``c0`` (4-20) and the belt torque share at rc_max (4-11).
    3. ``rst1 = rto_max / rt_max`` (4-29); ``rst2`` by eq. 4-32 (overdrive) or 4-31 (cruise).
    4. Continuity (4-30): if ``rst2 rt_max < rst1 rt_min``, raise rst2 to the bound (program) or
       lower rt_min to ``rst2 rt_max / rst1`` and redesign rg, rcg (text, 4.3.3).
    5. Gear sizes (table 6-3) by :func:`size_gears`.

    Args:
        inp: the design input; the thesis's example (:class:`DesignInput` defaults) if None.

    Returns:
        The design.

    Raises:
        ValueError: if the inputs admit no CVPST (rg or rcg non-positive, non-finite, rg ≥ 1), or
            case 1 is given a belt at least as strong as the engine.
    """
    if inp is None:
        inp = DesignInput()
    messages: list[str] = []
    rcm = _crossover_ratio(inp, messages)
    if rcm is None:
        rt_min = inp.rt_min
        why = "given"
    else:
        rt_min = rt_min_for_crossover(rcm, inp.rt_max, inp.rc_max, inp.rc_min)  # eq. 4-25
        why = "from eq. 4-25"
    rg, rcg = _rg_rcg(inp.rt_max, rt_min, inp.rc_max, inp.rc_min, why)
    step = _step_up_ratios(inp, rg, rcg, rt_min, messages)
    _notes(inp, step, messages)
    gears = size_gears(
        step.rg,
        step.rcg,
        step.rst1,
        step.rst2,
        ring_teeth=inp.ring_teeth,
        control_teeth=inp.control_teeth,
        step_up_pinion_teeth=inp.step_up_pinion_teeth,
        planetary_diametral_pitch=inp.planetary_diametral_pitch,
        step_up_diametral_pitch=inp.step_up_diametral_pitch,
    )
    return _result(inp, step, tuple(messages), gears)


def _crossover_ratio(inp: DesignInput, messages: list[str]) -> float | None:
    """Step 1: the crossover ratio ``rcm`` the case asks for (None in case 0); program messages appended."""
    rc_max, rc_min = inp.rc_max, inp.rc_min
    temax = inp.engine_torque
    case = inp.case

    def rcm_from_belt_torque(t_cvt: float) -> float:
        return rc_max * t_cvt / (temax - t_cvt)  # eq. 4-26, T_PGT = Temax − T_CVT

    def given(value: float | None, name: str) -> float:
        # The case number says which of the three inputs are given (DesignInput.case).
        if value is None:  # pragma: no cover - DesignInput.case never picks a missing input
            raise ValueError(f"{name} is needed for design case {case}, got {name}=None")
        return value

    tb = inp.belt_torque
    share = inp.belt_share
    c0_in = inp.crossover
    rcm: float | None
    if case == 0:
        rcm = None
    elif case == 1:
        if given(tb, "belt_torque") >= temax:
            raise ValueError(
                "belt_torque must be below engine_torque when it is the only belt limit given "
                f"(case 1, eq. 4-26 needs T_PGT = Temax - Tbmax > 0), got "
                f"belt_torque={given(tb, 'belt_torque')} N·m, engine_torque={temax} N·m"
            )
        rcm = rcm_from_belt_torque(given(tb, "belt_torque"))
    elif case == 2:
        rcm = crossover_ratio_for_belt_share(given(share, "belt_share"), rc_max)
    elif case == 3:
        rcm = crossover_variator_ratio(given(c0_in, "crossover"), rc_max, rc_min)
    elif case == 4:
        if given(tb, "belt_torque") / temax > given(share, "belt_share"):
            t_cvt = given(share, "belt_share") * temax
        else:
            t_cvt = given(tb, "belt_torque")
            messages.append(MSG_BELT_WEAK_CASE4)
        rcm = rcm_from_belt_torque(t_cvt)
    elif case == 5:
        rcm = float(crossover_variator_ratio(given(c0_in, "crossover"), rc_max, rc_min))
        # The program divides by Temax − Tbmax; a belt at least as strong as the engine never
        # limits the design, so its rcm bound is infinite here.
        rcm1 = (
            rcm_from_belt_torque(given(tb, "belt_torque")) if given(tb, "belt_torque") < temax else math.inf
        )
        if rcm > rcm1:
            rcm = rcm1
            messages.append(MSG_BELT_WEAK_CASE5)
    elif case == 6:
        rcm = crossover_ratio_for_belt_share(given(share, "belt_share"), rc_max)
        rcm1 = crossover_variator_ratio(given(c0_in, "crossover"), rc_max, rc_min)
        if rcm < rcm1:
            messages.append(MSG_BASED_ON_PERCENTAGE)
        else:
            messages.append(MSG_BASED_ON_CROSSOVER)
            rcm = rcm1
    else:  # case 7: no message in the program
        t_cvt = min(given(tb, "belt_torque"), given(share, "belt_share") * temax)
        rcm = rcm_from_belt_torque(t_cvt)
        rcm = min(rcm, crossover_variator_ratio(given(c0_in, "crossover"), rc_max, rc_min))
    return rcm


class _StepUp(NamedTuple):
    """Steps 3 and 4: the step-up ratios, and the spans after any continuity remedy."""

    rg: float
    rcg: float
    rt_min: float
    rst1: float
    rst2: float
    rst2_cruise: float
    rst2_overdrive: float
    bound: float
    continuity: bool
    remedy: str | None


def _step_up_ratios(inp: DesignInput, rg: float, rcg: float, rt_min: float, messages: list[str]) -> _StepUp:
    """Steps 3 and 4 (designsubSub): rst1, rst2 by the mode, then the continuity remedy (eq. 4-30)."""
    rt_max, rc_max, rc_min = inp.rt_max, inp.rc_max, inp.rc_min
    rst1 = first_step_up_ratio(inp.rto_max, rt_max)  # eq. 4-29
    rst2_cruise = cruise_step_up_ratio(
        rg, rcg, inp.engine_max_speed, inp.wheel_radius, inp.max_speed, inp.final_drive
    )  # eq. 4-31
    rst2_overdrive = overdrive_step_up_ratio(inp.rto_min, rg, rcg)  # eq. 4-32
    rst2 = rst2_overdrive if inp.step_up_mode == "overdrive" else rst2_cruise
    target = "rto_min" if inp.step_up_mode == "overdrive" else "rc = 1 at max_speed"
    bound = min_second_step_up_ratio(rst1, rt_min, rt_max)  # eq. 4-30
    continuity = rst2 * rt_max >= rst1 * rt_min
    remedy: str | None = None
    if not continuity:
        remedy = inp.continuity_remedy
        failed = (
            f"Note: the ratio is discontinuous at the step-up shift (eq. 4-30): "
            f"rst2*rt_max = {rst2 * rt_max:.4g} < rst1*rt_min = {rst1 * rt_min:.4g}"
        )
        if remedy == "raise_rst2":
            messages.append(
                f"{failed}; rst2 raised from {rst2:.4g} to rst1*rt_min/rt_max = {bound:.4g} "
                f"(appendix A, designsubSub), so the {inp.step_up_mode} target ({target}) is "
                "no longer met."
            )
            rst2 = bound
        else:
            rt_min_new = continuity_rt_min(rst1, rst2, rt_max)
            messages.append(
                f"{failed}; rt_min lowered from {rt_min:.4g} to rst2*rt_max/rst1 = "
                f"{rt_min_new:.4g} and rg, rcg redesigned (thesis 4.3.3); rst2 = {rst2:.4g} "
                "is kept, so the changed rth moves the overall ratio at rc = 1."
            )
            rt_min = rt_min_new
            rg, rcg = _rg_rcg(rt_max, rt_min, rc_max, rc_min, "lowered for continuity")
            messages.append(MSG_CHECK_BELT)
            bound = min_second_step_up_ratio(rst1, rt_min, rt_max)
    return _StepUp(rg, rcg, rt_min, rst1, rst2, rst2_cruise, rst2_overdrive, bound, continuity, remedy)


def _notes(inp: DesignInput, step: _StepUp, messages: list[str]) -> None:
    """This project's notes on the final design (not in the program): crossover and belt load."""
    rcm = step.rcg / step.rg
    c0 = crossover_coefficient(rcm, inp.rc_max, inp.rc_min)
    share_max = float(belt_power_share(inp.rc_max, step.rg, step.rcg))  # eq. 4-9 / 4-11 at rc_max
    share_min = float(belt_power_share(inp.rc_min, step.rg, step.rcg))
    temax = inp.engine_torque
    if not 0.0 < c0 < 1.0:
        messages.append(
            f"Note: the power crossover rcm = {rcm:.4g} lies outside rc_min … rc_max "
            f"(c0 = {c0:.4g}); the thesis wants 0 < c0 < 1 (eq. 4-20)."
        )
    if step.remedy == "lower_rt_min":
        if inp.belt_share is not None and share_max > inp.belt_share * (1 + 1e-12):
            messages.append(
                f"Note: after the rt_min remedy the belt carries {share_max:.1%} of the input "
                f"torque at rc_max, above belt_share = {inp.belt_share:.1%}."
            )
        if inp.belt_torque is not None and share_max * temax > inp.belt_torque * (1 + 1e-12):
            messages.append(
                f"Note: after the rt_min remedy the belt carries {share_max * temax:.4g} N·m at "
                f"rc_max, above belt_torque = {inp.belt_torque:.4g} N·m."
            )
    if inp.belt_torque is not None and share_min * temax > inp.belt_torque * (1 + 1e-12):
        messages.append(
            f"Note: the belt carries its largest torque at rc_min, {share_min * temax:.4g} N·m, "
            f"above belt_torque = {inp.belt_torque:.4g} N·m; appendix A checks the belt at "
            "rc_max only."
        )


def _result(inp: DesignInput, step: _StepUp, messages: tuple[str, ...], gears: GearSizing) -> DesignResult:
    """The :class:`DesignResult` of the final spans and step-up ratios."""
    rg, rcg, rt_min, rst1, rst2 = step.rg, step.rcg, step.rt_min, step.rst1, step.rst2
    rc_max, rc_min, rt_max, temax = inp.rc_max, inp.rc_min, inp.rt_max, inp.engine_torque
    rcm = rcg / rg
    c0 = crossover_coefficient(rcm, rc_max, rc_min)
    rth = float(peak_efficiency_ratio(rg, rcg))
    share_max = float(belt_power_share(rc_max, rg, rcg))  # eq. 4-9 / 4-11 at rc_max
    share_min = float(belt_power_share(rc_min, rg, rcg))
    return DesignResult(
        rg=float(rg),
        rcg=float(rcg),
        rcm=float(rcm),
        c0=float(c0),
        rt_max=float(cvpst_ratio(rc_max, rg, rcg)),
        rt_min=float(rt_min),
        rth=rth,
        rc_max=float(rc_max),
        rc_min=float(rc_min),
        rst1=float(rst1),
        rst2=float(rst2),
        rst2_cruise=float(step.rst2_cruise),
        rst2_overdrive=float(step.rst2_overdrive),
        rst2_continuity_min=float(step.bound),
        rto_max=float(rst1 * rt_max),
        rto_at_rc1=float(rst2 * rth),
        rto_min=float(rst2 * rt_min),
        belt_torque_share=share_max,
        belt_power_share_rc_max=share_max,
        belt_power_share_rc_min=share_min,
        belt_torque_rc_max=share_max * temax,
        belt_torque_rc_min=share_min * temax,
        case=inp.case,
        case_description=CASE_DESCRIPTIONS[inp.case],
        step_up_mode=inp.step_up_mode,
        continuity=bool(step.continuity),
        remedy=step.remedy,
        messages=messages,
        gears=gears,
        inputs=inp,
    )
