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
from cvpst_gym.design.gears import Gear, GearSizing, size_gears, teeth_for_pitch_diameter
from cvpst_gym.design.procedure import (
    CASE_DESCRIPTIONS,
    CONTINUITY_REMEDIES,
    MSG_BASED_ON_CROSSOVER,
    MSG_BASED_ON_PERCENTAGE,
    MSG_BELT_WEAK_CASE4,
    MSG_BELT_WEAK_CASE5,
    MSG_CHECK_BELT,
    STEP_UP_MODES,
    DesignInput,
    DesignResult,
    design_cvpst,
)

__all__ = [
    "CASE_DESCRIPTIONS",
    "CONTINUITY_REMEDIES",
    "MSG_BASED_ON_CROSSOVER",
    "MSG_BASED_ON_PERCENTAGE",
    "MSG_BELT_WEAK_CASE4",
    "MSG_BELT_WEAK_CASE5",
    "MSG_CHECK_BELT",
    "STEP_UP_MODES",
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
