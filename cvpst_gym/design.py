"""CVPST system design: thesis section 4.3 and the design sub-routines of appendix A.

Given the CVPST ratio span (rt_max … rt_min), the variator span (rc_max … rc_min) and, optionally,
a belt torque capacity ``Tbmax``, a belt torque percentage ``Tb%`` and a crossover coefficient
``c0``, :func:`design_cvpst` finds the planetary ratio ``rg``, the counter-shaft/control gear ratio
``rcg`` and the two step-up gear ratios ``rst1``, ``rst2``, exactly as the thesis's Visual Basic
program (``cvpstdesignSub`` and ``designsubSub``) does, then sizes the gears (table 6-3).

Design case numbering (appendix A, variable ``case1`` and its ``Select Case``; "Unlimited" or
"Unknown" in the program means *not given*, ``None`` here):

====  ===========  ===========  ===========  ================================================
case  Tbmax        Tb%          c0           rcm = rcg/rg from
====  ===========  ===========  ===========  ================================================
0     –            –            –            rt_max, rt_min directly (eq. 4-23, 4-24)
1     given        –            –            Tbmax (eq. 4-26 with T_CVT = Tbmax)
2     –            given        –            Tb% (eq. 4-26)
3     –            –            given        c0 (eq. 4-20)
4     given        given        –            the smaller belt torque of Tbmax, Tb%·Temax
5     given        –            given        c0, capped by Tbmax
6     –            given        given        the smaller rcm of Tb% and c0
7     given        given        given        the smallest of all three
====  ===========  ===========  ===========  ================================================

In cases 1 … 7 rt_min is an output (eq. 4-25, rt_max kept); the ``rt_min`` input is only used in
case 0. The program's message boxes are carried verbatim in :attr:`DesignResult.messages`; notes
this project adds start with ``"Note:"``.

Everything is SI except the gear pitch diameters, which are in inches as in table 6-3 (the
diametral pitch is teeth per inch of pitch diameter).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any

from cvpst_gym.physics.cvpst import (
    belt_power_share,
    crossover_variator_ratio,
    cvpst_ratio,
)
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


# ---------------------------------------------------------------------------------------------
# Design equations (batch-friendly: plain arithmetic, so floats and NumPy arrays both work)
# ---------------------------------------------------------------------------------------------


def gear_ratios_from_spans(rt_max, rt_min, rc_max, rc_min):
    """Planetary and counter-shaft gear ratios from the ratio spans (eq. 4-23, 4-24).

    Args:
        rt_max: CVPST ratio wanted at ``rc = rc_max``.
        rt_min: CVPST ratio wanted at ``rc = rc_min``.
        rc_max: largest variator ratio.
        rc_min: smallest variator ratio.

    Returns:
        ``(rg, rcg)``. Not checked: a zero denominator raises ``ZeroDivisionError`` for floats and
        gives ``inf`` for arrays; :func:`design_cvpst` checks the result.
    """
    # eq. 4-23
    rg = (rt_max * rc_min - rc_max * rt_min) / (
        rt_max * rc_min * (rt_min - 1.0) - rt_min * rc_max * (rt_max - 1.0)
    )
    # eq. 4-24
    rcg = (
        rc_max
        * rc_min
        * (rt_max - rt_min)
        / (rt_min * rc_max * (rt_max - 1.0) - rt_max * rc_min * (rt_min - 1.0))
    )
    return rg, rcg


def rt_min_for_crossover(rcm, rt_max, rc_max, rc_min):
    """Smallest CVPST ratio for crossover ratio ``rcm`` with ``rt_max`` kept (eq. 4-25).

    ``rt_min = (rc_min / rc_max) · (rcm + rc_max) / (rcm + rc_min) · rt_max``.
    """
    return rc_min / rc_max * (rcm + rc_max) / (rcm + rc_min) * rt_max  # eq. 4-25


def crossover_ratio_for_belt_share(belt_share, rc_max):
    """Crossover ratio ``rcm = rcg / rg`` for a belt torque share at ``rc = rc_max`` (eq. 4-26).

    ``rcm = rc_max · T_CVT / T_PGT`` with ``T_CVT = share · T_in``, ``T_PGT = T_in − T_CVT``.
    """
    return rc_max * belt_share / (1.0 - belt_share)  # eq. 4-26


def crossover_coefficient(rcm, rc_max, rc_min):
    """Crossover coefficient ``c0 = (rcm − rc_min) / (rc_max − rc_min)`` (inverse of eq. 4-20)."""
    return (rcm - rc_min) / (rc_max - rc_min)


def peak_efficiency_ratio(rg, rcg):
    """CVPST ratio at ``rc = 1``, where its efficiency peaks: ``rth = (1 + rg)/(rg + rcg)``."""
    return cvpst_ratio(1.0, rg, rcg)  # eq. 4-4 at rc = 1 (text before eq. 4-31)


def first_step_up_ratio(rto_max, rt_max):
    """First step-up gear ratio ``rst1 = rto_max / rt_max`` (eq. 4-29)."""
    return rto_max / rt_max


def min_second_step_up_ratio(rst1, rt_min, rt_max):
    """Lower bound on the second step-up ratio for a continuous ratio (eq. 4-30).

    ``rst2 ≥ rst1 · rt_min / rt_max``.
    """
    return rst1 * rt_min / rt_max  # eq. 4-30


def cruise_step_up_ratio(rg, rcg, engine_max_speed, wheel_radius, max_speed, final_drive):
    """Second step-up ratio that puts the variator at ``rc = 1`` at ``max_speed`` (eq. 4-31).

    ``rst2 = ωemax r (rg + rcg) / (Vmax rf (1 + rg))``: the thesis's form has ``3.6`` because it
    takes Vmax in km/h; here every argument is SI.

    Args:
        rg: sun/ring radius ratio.
        rcg: counter-shaft/control gear ratio.
        engine_max_speed: engine maximum operating speed ωemax, rad/s.
        wheel_radius: wheel radius r, m.
        max_speed: target vehicle speed Vmax, m/s.
        final_drive: final drive ratio rf.
    """
    return (
        engine_max_speed * wheel_radius / (max_speed * final_drive) / (peak_efficiency_ratio(rg, rcg))
    )  # eq. 4-31


def overdrive_step_up_ratio(rto_min, rg, rcg):
    """Second step-up ratio from the smallest overall ratio, ``rst2 = rto_min / rth`` (eq. 4-32)."""
    return rto_min / peak_efficiency_ratio(rg, rcg)  # eq. 4-32


def continuity_rt_min(rst1, rst2, rt_max):
    """CVPST ratio span end that makes eq. 4-30 an equality: ``rt_min = rst2 rt_max / rst1``.

    The thesis's remedy (4.3.3) when the second step-up ratio is too small.
    """
    return rst2 * rt_max / rst1


# ---------------------------------------------------------------------------------------------
# Gear sizing (table 6-3)
# ---------------------------------------------------------------------------------------------


def _round_half_up(x: float) -> int:
    return math.floor(x + 0.5)


def teeth_for_pitch_diameter(pitch_diameter_in: float, diametral_pitch: float) -> int:
    """Number of teeth for a pitch diameter: ``N = pd · d`` (table 6-3), rounded to an integer.

    Args:
        pitch_diameter_in: pitch diameter, inches.
        diametral_pitch: teeth per inch of pitch diameter.

    Raises:
        ValueError: if the diameter is not (to 0.05 tooth) a whole number of teeth at this pitch.
    """
    _check_positive_finite("pitch_diameter_in", pitch_diameter_in)
    _check_positive_finite("diametral_pitch", diametral_pitch)
    exact = pitch_diameter_in * diametral_pitch
    teeth = _round_half_up(exact)
    if teeth < 1 or abs(exact - teeth) > 0.05:
        raise ValueError(
            "pitch_diameter_in times diametral_pitch must be a whole number of teeth, got "
            f"pitch_diameter_in={pitch_diameter_in}, diametral_pitch={diametral_pitch} "
            f"({exact:.3f} teeth)"
        )
    return teeth


@dataclass(frozen=True, slots=True)
class Gear:
    """One gear: teeth and diametral pitch; pitch diameter ``d = N / pd`` (table 6-3)."""

    name: str
    """Gear name, in table 6-3's words."""
    teeth: int
    """Number of teeth."""
    diametral_pitch: float
    """Diametral pitch pd, teeth per inch of pitch diameter."""

    @property
    def pitch_diameter_in(self) -> float:
        """Pitch diameter, inches (``teeth / diametral_pitch``)."""
        return self.teeth / self.diametral_pitch

    @property
    def pitch_diameter(self) -> float:
        """Pitch diameter, m."""
        return self.pitch_diameter_in * 0.0254

    def to_dict(self) -> dict[str, Any]:
        """JSON-able dict: name, teeth, diametral pitch and pitch diameter (in)."""
        return {
            "name": self.name,
            "teeth": self.teeth,
            "diametral_pitch": self.diametral_pitch,
            "pitch_diameter_in": self.pitch_diameter_in,
        }


@dataclass(frozen=True, slots=True)
class GearSizing:
    """Gear sizes of a CVPST with its two-set step-up gearbox (table 6-3, plus the planets).

    Ratios follow the thesis: ``rg = sun / ring``, ``rcg = counter-shaft / control`` (eq. 4-1),
    step-up ``rst = driven / drive`` (input over output speed: table 6-3's 28/18 = 1.556 and
    15/31 = 0.484).
    """

    sun: Gear
    planet: Gear
    ring: Gear
    counter_shaft: Gear
    control: Gear
    step_up_1_drive: Gear
    step_up_1_driven: Gear
    step_up_2_drive: Gear
    step_up_2_driven: Gear

    @property
    def rg(self) -> float:
        """Sun/ring ratio given by the integer teeth."""
        return self.sun.teeth / self.ring.teeth

    @property
    def rcg(self) -> float:
        """Counter-shaft/control ratio given by the integer teeth."""
        return self.counter_shaft.teeth / self.control.teeth

    @property
    def rst1(self) -> float:
        """First step-up ratio (driven/drive) given by the integer teeth."""
        return self.step_up_1_driven.teeth / self.step_up_1_drive.teeth

    @property
    def rst2(self) -> float:
        """Second step-up ratio (driven/drive) given by the integer teeth."""
        return self.step_up_2_driven.teeth / self.step_up_2_drive.teeth

    def gears(self) -> tuple[Gear, ...]:
        """All gears in table 6-3's order (the planet, not in the table, after the ring)."""
        return (
            self.sun,
            self.ring,
            self.planet,
            self.counter_shaft,
            self.control,
            self.step_up_1_drive,
            self.step_up_1_driven,
            self.step_up_2_drive,
            self.step_up_2_driven,
        )

    def to_dict(self) -> dict[str, Any]:
        """JSON-able dict of every gear and the ratios the integer teeth give."""
        keys = (
            "sun",
            "ring",
            "planet",
            "counter_shaft",
            "control",
            "step_up_1_drive",
            "step_up_1_driven",
            "step_up_2_drive",
            "step_up_2_driven",
        )
        out: dict[str, Any] = {k: g.to_dict() for k, g in zip(keys, self.gears(), strict=True)}
        out["ratios"] = {"rg": self.rg, "rcg": self.rcg, "rst1": self.rst1, "rst2": self.rst2}
        return out


def _step_up_pair(ratio: float, pinion_teeth: int, pitch: float, label: str) -> tuple[Gear, Gear]:
    """Drive and driven gear for ``ratio = driven / drive``; the smaller gear has ``pinion_teeth``."""
    if ratio >= 1.0:
        drive, driven = pinion_teeth, _round_half_up(ratio * pinion_teeth)
    else:
        drive, driven = _round_half_up(pinion_teeth / ratio), pinion_teeth
    return Gear(f"{label} drive", drive, pitch), Gear(f"{label} driven", driven, pitch)


def size_gears(
    rg: float,
    rcg: float,
    rst1: float,
    rst2: float,
    *,
    ring_teeth: int = 100,
    control_teeth: int = 56,
    step_up_pinion_teeth: tuple[int, int] = (18, 15),
    planetary_diametral_pitch: float = 4.0,
    step_up_diametral_pitch: float = 3.0,
) -> GearSizing:
    """Integer teeth and pitch diameters for the designed ratios (table 6-3).

    Rounding rule: the gear whose size is given keeps it and its mate gets the nearest whole
    number of teeth to the exact ratio (halves round up), except the sun, which is the nearest
    tooth count of the same parity as the ring (ties go to the smaller sun) so that the planet,
    ``(ring − sun) / 2`` teeth, is a whole gear. For each step-up set the *pinion* (the smaller
    gear: the drive gear when ``rst ≥ 1``, the driven gear when ``rst < 1``) is given. The
    defaults are table 6-3's sizes: ring 100, control 56, step-up pinions 18 and 15, pd 4 and 3.
    ``size_gears(0.28, 0.571, 1.556, 0.484)`` reproduces table 6-3.

    Args:
        rg: sun/ring ratio.
        rcg: counter-shaft/control ratio.
        rst1: first step-up ratio (driven/drive).
        rst2: second step-up ratio (driven/drive).
        ring_teeth: ring gear teeth.
        control_teeth: control gear teeth (the gear on the ring carrier side).
        step_up_pinion_teeth: teeth of the smaller gear of step-up sets 1 and 2.
        planetary_diametral_pitch: pd of the planetary train and the counter-shaft/control pair,
            teeth per inch.
        step_up_diametral_pitch: pd of the step-up sets, teeth per inch.

    Raises:
        ValueError: if a ratio or size is not positive and finite, or a gear would get fewer than
            one tooth (or the sun would not fit inside the ring).
    """
    for name, value in (("rg", rg), ("rcg", rcg), ("rst1", rst1), ("rst2", rst2)):
        _check_positive_finite(name, value)
    _check_teeth("ring_teeth", ring_teeth)
    _check_teeth("control_teeth", control_teeth)
    if len(step_up_pinion_teeth) != 2:
        raise ValueError(f"step_up_pinion_teeth must hold two tooth counts, got {step_up_pinion_teeth!r}")
    for teeth in step_up_pinion_teeth:
        _check_teeth("step_up_pinion_teeth", teeth)
    _check_positive_finite("planetary_diametral_pitch", planetary_diametral_pitch)
    _check_positive_finite("step_up_diametral_pitch", step_up_diametral_pitch)

    pd_p, pd_s = planetary_diametral_pitch, step_up_diametral_pitch
    target = rg * ring_teeth
    # Nearest count with the ring's parity: candidates one parity step either side of floor.
    low = math.floor(target)
    if (ring_teeth - low) % 2:
        low -= 1
    sun = low if target - low <= low + 2 - target else low + 2
    planet = (ring_teeth - sun) // 2
    if sun < 1 or planet < 1:
        raise ValueError(
            f"rg={rg} with ring_teeth={ring_teeth} gives sun={sun}, planet={planet} teeth; "
            "both need at least one tooth (rg must be well inside 0 … 1)"
        )
    counter_shaft = _round_half_up(rcg * control_teeth)
    if counter_shaft < 1:
        raise ValueError(
            f"rcg={rcg} with control_teeth={control_teeth} gives a counter-shaft gear with "
            f"{counter_shaft} teeth; it needs at least one"
        )
    s1 = _step_up_pair(rst1, step_up_pinion_teeth[0], pd_s, "step-up set 1")
    s2 = _step_up_pair(rst2, step_up_pinion_teeth[1], pd_s, "step-up set 2")
    return GearSizing(
        sun=Gear("sun", sun, pd_p),
        planet=Gear("planet", planet, pd_p),
        ring=Gear("ring", ring_teeth, pd_p),
        counter_shaft=Gear("counter-shaft", counter_shaft, pd_p),
        control=Gear("control", control_teeth, pd_p),
        step_up_1_drive=s1[0],
        step_up_1_driven=s1[1],
        step_up_2_drive=s2[0],
        step_up_2_driven=s2[1],
    )


# ---------------------------------------------------------------------------------------------
# Input, result, design
# ---------------------------------------------------------------------------------------------


def _check_finite(name: str, value: Any, unit: str = "") -> None:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"{name} must be a number, got {name}={value!r}")
    if not math.isfinite(value):
        raise ValueError(f"{name} must be finite, got {name}={value}{unit}")


def _check_positive_finite(name: str, value: Any, unit: str = "") -> None:
    _check_finite(name, value, unit)
    if value <= 0:
        raise ValueError(f"{name} must be positive, got {name}={value}{unit}")


def _check_teeth(name: str, value: Any) -> None:
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise ValueError(f"{name} must be a whole number of teeth >= 1, got {name}={value!r}")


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
    rt_max, rc_max, rc_min = inp.rt_max, inp.rc_max, inp.rc_min
    temax = inp.engine_torque
    case = inp.case
    messages: list[str] = []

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

    if rcm is None:
        rt_min = inp.rt_min
        why = "given"
    else:
        rt_min = rt_min_for_crossover(rcm, rt_max, rc_max, rc_min)  # eq. 4-25
        why = "from eq. 4-25"
    rg, rcg = _rg_rcg(rt_max, rt_min, rc_max, rc_min, why)

    # Step-up ratios (designsubSub).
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

    rcm = rcg / rg
    c0 = crossover_coefficient(rcm, rc_max, rc_min)
    rth = float(peak_efficiency_ratio(rg, rcg))
    share_max = float(belt_power_share(rc_max, rg, rcg))  # eq. 4-9 / 4-11 at rc_max
    share_min = float(belt_power_share(rc_min, rg, rcg))

    # Project notes (not in the program).
    if not 0.0 < c0 < 1.0:
        messages.append(
            f"Note: the power crossover rcm = {rcm:.4g} lies outside rc_min … rc_max "
            f"(c0 = {c0:.4g}); the thesis wants 0 < c0 < 1 (eq. 4-20)."
        )
    if remedy == "lower_rt_min":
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

    gears = size_gears(
        rg,
        rcg,
        rst1,
        rst2,
        ring_teeth=inp.ring_teeth,
        control_teeth=inp.control_teeth,
        step_up_pinion_teeth=inp.step_up_pinion_teeth,
        planetary_diametral_pitch=inp.planetary_diametral_pitch,
        step_up_diametral_pitch=inp.step_up_diametral_pitch,
    )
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
        rst2_cruise=float(rst2_cruise),
        rst2_overdrive=float(rst2_overdrive),
        rst2_continuity_min=float(bound),
        rto_max=float(rst1 * rt_max),
        rto_at_rc1=float(rst2 * rth),
        rto_min=float(rst2 * rt_min),
        belt_torque_share=share_max,
        belt_power_share_rc_max=share_max,
        belt_power_share_rc_min=share_min,
        belt_torque_rc_max=share_max * temax,
        belt_torque_rc_min=share_min * temax,
        case=case,
        case_description=CASE_DESCRIPTIONS[case],
        step_up_mode=inp.step_up_mode,
        continuity=bool(continuity),
        remedy=remedy,
        messages=tuple(messages),
        gears=gears,
        inputs=inp,
    )


__all__ = [
    "CASE_DESCRIPTIONS",
    "DesignInput",
    "DesignResult",
    "Gear",
    "GearSizing",
    "continuity_rt_min",
    "crossover_coefficient",
    "crossover_ratio_for_belt_share",
    "cruise_step_up_ratio",
    "design_cvpst",
    "first_step_up_ratio",
    "gear_ratios_from_spans",
    "min_second_step_up_ratio",
    "overdrive_step_up_ratio",
    "peak_efficiency_ratio",
    "rt_min_for_crossover",
    "size_gears",
    "teeth_for_pitch_diameter",
]
