"""Tests of the CVPST design procedure (thesis 4.3.3, appendix A, table 6-3) and `cvpst design`.

Tolerances follow the thesis's printed precision: half a unit in the last printed digit
(0.0015 for three decimals, a little over 0.0005 to cover the thesis's own truncations; 0.005 for
two decimals; 0.05 for one).
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cvpst_gym.cli import main
from cvpst_gym.design import (
    MSG_BASED_ON_CROSSOVER,
    MSG_BASED_ON_PERCENTAGE,
    MSG_BELT_WEAK_CASE4,
    MSG_BELT_WEAK_CASE5,
    MSG_CHECK_BELT,
    DesignInput,
    continuity_rt_min,
    crossover_coefficient,
    crossover_ratio_for_belt_share,
    cruise_step_up_ratio,
    design_cvpst,
    first_step_up_ratio,
    gear_ratios_from_spans,
    min_second_step_up_ratio,
    overdrive_step_up_ratio,
    peak_efficiency_ratio,
    rt_min_for_crossover,
    size_gears,
    teeth_for_pitch_diameter,
)
from cvpst_gym.physics.cvpst import (
    belt_power_share,
    crossover_variator_ratio,
    cvpst_ratio,
    variator_ratio_for,
)
from cvpst_gym.units import kmh_to_ms, rpm_to_rad_s

D3 = 0.0015  # three printed decimals
D2 = 0.005  # two printed decimals
D1 = 0.05  # one printed decimal

OMEGA_E_MAX = rpm_to_rad_s(3500.0)  # 366.5 rad/s in 4.3.3
V_MAX = kmh_to_ms(100.0)


# --- 4.3.3 part 1: rg and rcg ------------------------------------------------------------------


def test_example_basic_spans_case0():
    """Spans rt 2.5 … 1.0, rc 2.5 … 0.5 → rg 0.333, rcg 0.5, rcm 1.5, c0 0.5 (4.3.3 (1))."""
    res = design_cvpst(DesignInput(rt_max=2.5, rt_min=1.0, rc_max=2.5, rc_min=0.5))
    assert res.case == 0
    assert res.rg == pytest.approx(0.333, abs=D3)
    assert res.rcg == pytest.approx(0.5, abs=D3)
    assert res.rcm == pytest.approx(1.5, abs=D3)
    assert res.c0 == pytest.approx(0.5, abs=D3)
    # The program's case-0 formula for rcm agrees with rcg / rg.
    rcm_program = 2.5 * 0.5 * (1.0 - 2.5) / (2.5 * 0.5 - 2.5 * 1.0)
    assert res.rcm == pytest.approx(rcm_program, rel=1e-12)


def test_example_crossover_075():
    """c0 0.75 → rcm 2.0, rtmin 0.9, rg 0.286, rcg 0.572 (4.3.3 (2)).

    The exact rcg is 4/7 = 0.5714; the thesis prints 0.572 (it evidently took 2 × 0.286), which is
    still within half a unit of the third decimal plus its truncation.
    """
    res = design_cvpst(DesignInput(crossover=0.75))
    assert res.case == 3
    assert res.rcm == pytest.approx(2.0, abs=D3)
    assert res.rt_min == pytest.approx(0.9, abs=D3)
    assert res.rg == pytest.approx(0.286, abs=D3)
    assert res.rcg == pytest.approx(0.572, abs=D3)
    assert res.c0 == pytest.approx(0.75, rel=1e-12)
    assert res.rg == pytest.approx(2.0 / 7.0, rel=1e-12)
    assert res.rcg == pytest.approx(4.0 / 7.0, rel=1e-12)


def test_example_belt_share_40_percent():
    """Belt 40 % of input at rc 2.5 → rcm 1.67, rtmin 0.96, rg 0.315, rcg 0.527 (4.3.3 (3))."""
    res = design_cvpst(DesignInput(belt_share=0.4))
    assert res.case == 2
    assert res.rcm == pytest.approx(1.67, abs=D2)
    assert res.rt_min == pytest.approx(0.96, abs=D2)
    assert res.rg == pytest.approx(0.315, abs=D3)
    assert res.rcg == pytest.approx(0.527, abs=D3)
    # The design meets its own constraint exactly.
    assert res.belt_torque_share == pytest.approx(0.4, rel=1e-12)


def test_example_belt_share_with_thesis_rounded_rt_min():
    """The thesis rounds rtmin to 0.96 before eq. 4-23/4-24; with that, its 0.315/0.527 follow."""
    assert crossover_ratio_for_belt_share(0.4, 2.5) == pytest.approx(1.67, abs=D2)
    assert rt_min_for_crossover(1.67, 2.5, 2.5, 0.5) == pytest.approx(0.96, abs=D2)
    rg, rcg = gear_ratios_from_spans(2.5, 0.96, 2.5, 0.5)
    assert rg == pytest.approx(0.315, abs=0.0005)
    assert rcg == pytest.approx(0.527, abs=0.0005)


def test_crossover_ratio_function_agrees_with_physics():
    """Eq. 4-20 and its inverse agree."""
    assert crossover_variator_ratio(0.75, 2.5, 0.5) == pytest.approx(2.0)
    assert crossover_coefficient(2.0, 2.5, 0.5) == pytest.approx(0.75)


# --- 4.3.3 part 2: step-up ratios -----------------------------------------------------------


def test_first_step_up_ratio():
    """rst1 = rto_max / rt_max = 3.875 / 2.5 = 1.55; the thesis writes 15.5 / ((4.0)(2.5))."""
    assert first_step_up_ratio(3.875, 2.5) == pytest.approx(1.55, abs=D2)
    assert 15.5 / (4.0 * 2.5) == pytest.approx(first_step_up_ratio(3.875, 2.5), rel=1e-12)
    assert design_cvpst().rst1 == pytest.approx(1.55, rel=1e-12)


def test_cruise_step_up_ratio_thesis_numbers():
    """With rg 0.28, rcg 0.57: rth 1.5, rst2 0.66 at 3500 rpm, r 0.3 m, 100 km/h, rf 4 (eq. 4-31)."""
    assert peak_efficiency_ratio(0.28, 0.57) == pytest.approx(1.5, abs=D1)
    rst2 = cruise_step_up_ratio(0.28, 0.57, OMEGA_E_MAX, 0.3, V_MAX, 4.0)
    assert rst2 == pytest.approx(0.66, abs=D2)
    # DIGEST's form with V in km/h and ω in rad/s.
    digest = 3.6 * OMEGA_E_MAX * 0.3 * (0.28 + 0.57) / (100.0 * 4.0 * (1 + 0.28))
    assert rst2 == pytest.approx(digest, rel=1e-12)
    # The thesis's own line: 3.6 (366.5)(0.3) / ((100)(4.0)(1.5)).
    assert 3.6 * 366.5 * 0.3 / (100 * 4.0 * 1.5) == pytest.approx(0.66, abs=D2)


def test_cruise_design_c0_075_is_continuous():
    """The 4.3.3 values rg 0.28 / rcg 0.57 are the c0 = 0.75 design rounded (rth is exactly 1.5 there).

    Continuity: rst1 rtmin = (1.55)(0.9) = 1.395 < 1.65 = (0.66)(2.5) = rst2 rtmax.
    """
    res = design_cvpst(DesignInput(crossover=0.75, step_up_mode="cruise"))
    assert res.rth == pytest.approx(1.5, rel=1e-12)
    assert res.rst2 == pytest.approx(0.66, abs=D2)
    assert res.continuity is True
    assert res.remedy is None
    assert res.rst1 * res.rt_min == pytest.approx(1.395, abs=D3)
    assert res.rst2 * res.rt_max == pytest.approx(1.65, abs=D2)
    assert res.messages == ()


def test_overdrive_continuity_fails():
    """rto_min 0.694 → rst2 = 0.694/1.5 = 0.46; 0.46·2.5 = 1.15 < 1.395 (eq. 4-30, 4-32)."""
    assert overdrive_step_up_ratio(0.694, 2.0 / 7.0, 4.0 / 7.0) == pytest.approx(0.46, abs=D2)
    assert 0.46 * 2.5 == pytest.approx(1.15, abs=D2)
    assert 0.46 * 2.5 < 1.55 * 0.9
    res = design_cvpst(DesignInput(crossover=0.75, step_up_mode="overdrive"))
    assert res.rst2_overdrive == pytest.approx(0.46, abs=D2)
    assert res.continuity is False


def test_program_remedy_raises_rst2():
    """Appendix A designsubSub: rst2 = rst1 rtmin / rtmax = 1.55 · 0.9 / 2.5 = 0.558."""
    res = design_cvpst(DesignInput(crossover=0.75, continuity_remedy="raise_rst2"))
    assert res.remedy == "raise_rst2"
    assert res.rst2 == pytest.approx(1.55 * 0.9 / 2.5, rel=1e-12)
    assert res.rst2 == pytest.approx(min_second_step_up_ratio(1.55, 0.9, 2.5), rel=1e-12)
    assert res.rst2 * res.rt_max == pytest.approx(res.rst1 * res.rt_min, rel=1e-12)
    # rg, rcg unchanged by this remedy.
    assert res.rg == pytest.approx(2.0 / 7.0, rel=1e-12)
    assert any("designsubSub" in m for m in res.messages)


def test_text_remedy_with_thesis_rounded_numbers():
    """4.3.3: rtmin = (0.46)(2.5)/1.55 = 0.74 → rg 0.19, rcg 0.71, 60 % of the power via the belt.

    The thesis rounds at each step. The 60 % follows from the *rounded* rg 0.19 / rcg 0.71
    (0.599); the unrounded 0.1935 / 0.7097 give 0.595, i.e. 59 %.
    """
    rt_min = continuity_rt_min(1.55, 0.46, 2.5)
    assert rt_min == pytest.approx(0.74, abs=D2)
    rg, rcg = gear_ratios_from_spans(2.5, 0.74, 2.5, 0.5)
    assert rg == pytest.approx(0.19, abs=D2)
    assert rcg == pytest.approx(0.71, abs=D2)
    assert belt_power_share(2.5, 0.19, 0.71) == pytest.approx(0.60, abs=D2)
    assert belt_power_share(2.5, rg, rcg) == pytest.approx(0.595, abs=0.0005)


def test_text_remedy_end_to_end():
    """The same remedy without intermediate rounding.

    rst2 = 0.694/1.5 = 0.4627 (not 0.46) gives rtmin 0.746: the "2.5 ~ 0.75" of section 6.4.1
    rather than the 0.74 of 4.3.3; rg, rcg then come out 0.198 / 0.704 (thesis 0.19 / 0.71 from
    rtmin 0.74). The arithmetic is tested, the thesis's rounding cascade is explained here.
    """
    res = design_cvpst(DesignInput(crossover=0.75, continuity_remedy="lower_rt_min"))
    assert res.continuity is False
    assert res.remedy == "lower_rt_min"
    assert res.rst2 == pytest.approx(0.46, abs=D2)
    assert res.rst2 == pytest.approx(0.694 / 1.5, rel=1e-12)
    assert res.rt_min == pytest.approx(0.75, abs=D2)
    assert res.rt_min == pytest.approx(0.694 / 1.5 * 2.5 / 1.55, rel=1e-12)
    assert res.rt_max == pytest.approx(2.5, rel=1e-12)
    # eq. 4-30 now holds with equality and the design reproduces its span.
    assert res.rst2 * res.rt_max == pytest.approx(res.rst1 * res.rt_min, rel=1e-12)
    assert cvpst_ratio(0.5, res.rg, res.rcg) == pytest.approx(res.rt_min, rel=1e-12)
    assert res.rg == pytest.approx(0.198, abs=D3)
    assert res.rcg == pytest.approx(0.704, abs=D3)
    assert res.belt_power_share_rc_max == pytest.approx(0.59, abs=D2)
    assert MSG_CHECK_BELT in res.messages
    # The crossover moved outside the variator range (belt carries more everywhere): noted.
    assert res.c0 > 1.0
    assert any("outside rc_min" in m for m in res.messages)


def test_overall_span_of_table_6_1():
    """3.875 ~ 0.694: rst1 · rtmax and rst2 · rth for the c0 = 0.75 design (table 6-1)."""
    res = design_cvpst(DesignInput(crossover=0.75, continuity_remedy="lower_rt_min"))
    assert res.rto_max == pytest.approx(3.875, rel=1e-12)
    assert res.rst2_overdrive * 1.5 == pytest.approx(0.694, rel=1e-12)


def test_table_6_1_design_belt_shares():
    """Gears rg 0.28 / rcg 0.571 (table 6-3 teeth): rt 2.52 … 0.90; belt "about 44 %" … 80 % (fig. 6-23).

    "About 44 percent" is 44.9 % truncated, so it is tested as 0.44 ≤ share < 0.45.
    """
    rg, rcg = 28 / 100, 32 / 56
    assert cvpst_ratio(2.5, rg, rcg) == pytest.approx(2.52, abs=D2)
    assert cvpst_ratio(0.5, rg, rcg) == pytest.approx(0.90, abs=D2)
    assert 0.44 <= belt_power_share(2.5, rg, rcg) < 0.45
    assert belt_power_share(0.5, rg, rcg) == pytest.approx(0.80, abs=D2)


# --- Table 6-3: gear sizes ------------------------------------------------------------------


def test_table_6_3_gear_sizes():
    """Size the c0 = 0.75 design's gears with the table 6-3 defaults."""
    g = size_gears(0.28, 0.571, 1.556, 0.484)
    expected = {
        "sun": (28, 7.0),
        "ring": (100, 25.0),
        "counter_shaft": (32, 8.0),
        "control": (56, 14.0),
        "step_up_1_drive": (18, 6.0),
        "step_up_1_driven": (28, 9.33),
        "step_up_2_drive": (31, 10.33),
        "step_up_2_driven": (15, 5.0),
    }
    for name, (teeth, diameter) in expected.items():
        gear = getattr(g, name)
        assert gear.teeth == teeth, name
        assert gear.pitch_diameter_in == pytest.approx(diameter, abs=D2), name
    assert g.sun.diametral_pitch == 4.0 and g.step_up_1_drive.diametral_pitch == 3.0
    assert g.rg == pytest.approx(0.28, abs=D2)
    assert g.rcg == pytest.approx(0.571, abs=D3)
    assert g.rst1 == pytest.approx(1.556, abs=D3)
    assert g.rst2 == pytest.approx(0.484, abs=D3)
    assert g.planet.teeth == 36  # (100 − 28) / 2, not in the table
    json.dumps(g.to_dict())


def test_table_6_3_from_design_ratios():
    """The designed c0 = 0.75 ratios with the thesis's rounded rst1 give the same planetary set."""
    res = design_cvpst(DesignInput(crossover=0.75, step_up_mode="cruise"))
    g = res.gears
    assert (g.sun.teeth, g.ring.teeth, g.counter_shaft.teeth, g.control.teeth) == (28, 100, 32, 56)
    assert (g.step_up_1_drive.teeth, g.step_up_1_driven.teeth) == (18, 28)


def test_teeth_for_pitch_diameter():
    """Teeth = diametral pitch × pitch diameter (table 6-3)."""
    assert teeth_for_pitch_diameter(25.0, 4.0) == 100
    assert teeth_for_pitch_diameter(9.33, 3.0) == 28
    assert teeth_for_pitch_diameter(10.33, 3.0) == 31
    with pytest.raises(ValueError, match="pitch_diameter_in"):
        teeth_for_pitch_diameter(25.1, 4.0)


def test_sun_keeps_planet_whole():
    """The sun has the ring's parity, so the planet is a whole gear."""
    g = size_gears(0.333, 0.5, 1.55, 0.6)
    assert (g.ring.teeth - g.sun.teeth) % 2 == 0
    assert g.sun.teeth == 34  # 33.3 → nearest even-difference count
    with pytest.raises(ValueError, match="rg"):
        size_gears(0.0, 0.5, 1.55, 0.6)


# --- Appendix A cases and messages -------------------------------------------------------------


def test_case_numbering():
    """Cases 0 … 7 follow appendix A's case1 from which of Tbmax, Tb%, c0 are given."""
    cases = {
        (None, None, None): 0,
        (100.0, None, None): 1,
        (None, 0.4, None): 2,
        (None, None, 0.5): 3,
        (100.0, 0.4, None): 4,
        (100.0, None, 0.5): 5,
        (None, 0.4, 0.5): 6,
        (100.0, 0.4, 0.5): 7,
    }
    for (tb, share, c0), case in cases.items():
        inp = DesignInput(belt_torque=tb, belt_share=share, crossover=c0)
        assert inp.case == case
        assert design_cvpst(inp).case == case


def test_case1_belt_torque_sets_share():
    """Case 1: the belt torque capacity sets the belt share at rc_max."""
    res = design_cvpst(DesignInput(belt_torque=0.4 * 158.65))
    assert res.belt_torque_share == pytest.approx(0.4, rel=1e-12)
    assert res.belt_torque_rc_max == pytest.approx(0.4 * 158.65, rel=1e-12)
    assert res.rcm == pytest.approx(1.67, abs=D2)
    # The belt is most loaded at rc_min, above Tbmax: a project note.
    assert any(m.startswith("Note: the belt carries its largest torque") for m in res.messages)


def test_case1_belt_stronger_than_engine_is_an_error():
    """Case 1 with Tbmax >= Temax has no solution of eq. 4-26."""
    with pytest.raises(ValueError, match="belt_torque"):
        design_cvpst(DesignInput(belt_torque=200.0))


def test_case4_weak_belt_message():
    """Case 4: the program's message when Tbmax is below Tb% of Temax."""
    weak = design_cvpst(DesignInput(belt_torque=30.0, belt_share=0.4))
    assert MSG_BELT_WEAK_CASE4 in weak.messages
    assert weak.belt_torque_rc_max == pytest.approx(30.0, rel=1e-12)
    strong = design_cvpst(DesignInput(belt_torque=100.0, belt_share=0.4))
    assert MSG_BELT_WEAK_CASE4 not in strong.messages
    assert strong.belt_torque_share == pytest.approx(0.4, rel=1e-12)


def test_case5_weak_belt_message():
    """Case 5: the program's message when Tbmax caps the crossover."""
    weak = design_cvpst(DesignInput(belt_torque=30.0, crossover=0.75))
    assert MSG_BELT_WEAK_CASE5 in weak.messages
    assert weak.belt_torque_rc_max == pytest.approx(30.0, rel=1e-12)
    strong = design_cvpst(DesignInput(belt_torque=500.0, crossover=0.75))
    assert MSG_BELT_WEAK_CASE5 not in strong.messages
    assert strong.c0 == pytest.approx(0.75, rel=1e-12)


def test_case6_messages():
    """Case 6: the program reports which of Tb% and c0 decided the design."""
    by_share = design_cvpst(DesignInput(belt_share=0.4, crossover=0.75))
    assert MSG_BASED_ON_PERCENTAGE in by_share.messages
    assert by_share.belt_torque_share == pytest.approx(0.4, rel=1e-12)
    by_c0 = design_cvpst(DesignInput(belt_share=0.6, crossover=0.5))
    assert MSG_BASED_ON_CROSSOVER in by_c0.messages
    assert by_c0.c0 == pytest.approx(0.5, rel=1e-12)


def test_case7_takes_the_tightest_limit():
    """Case 7: the smallest belt limit of the three wins."""
    res = design_cvpst(DesignInput(belt_torque=30.0, belt_share=0.4, crossover=0.75))
    assert res.belt_torque_rc_max == pytest.approx(30.0, rel=1e-12)
    res = design_cvpst(DesignInput(belt_torque=150.0, belt_share=0.6, crossover=0.1))
    assert res.c0 == pytest.approx(0.1, rel=1e-12)


def test_thesis_message_wording():
    """Message boxes keep the thesis wording."""
    assert MSG_BELT_WEAK_CASE4.startswith("The belt does not have enough torque capacity.")
    assert MSG_BELT_WEAK_CASE4.endswith("Design will be based on the maximum belt torque capacity!")
    assert MSG_BELT_WEAK_CASE5.endswith("Design is based on the maximum belt torque capacity!")


# --- Validation ------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        # appendix A rules
        ({"rto_max": 0.6, "rto_min": 0.694}, "rto_max"),
        ({"rt_max": 1.0, "rt_min": 1.0}, "rt_max"),
        ({"rc_max": 0.4, "rc_min": 0.5}, "rc_max"),
        ({"step_up_efficiency": 1.01}, "step_up_efficiency"),
        ({"crossover": 0.0}, "crossover"),
        ({"crossover": 1.0}, "crossover"),
        ({"belt_torque": 0.0}, "belt_torque"),
        ({"belt_torque": -5.0}, "belt_torque"),
        ({"belt_share": 0.0}, "belt_share"),
        ({"belt_share": 1.0}, "belt_share"),
        # physics
        ({"rc_min": 0.0}, "rc_min"),
        ({"rt_min": -1.0}, "rt_min"),
        ({"engine_torque": 0.0}, "engine_torque"),
        ({"wheel_radius": math.nan}, "wheel_radius"),
        ({"max_speed": math.inf}, "max_speed"),
        ({"engine_max_speed": -1.0}, "engine_max_speed"),
        ({"final_drive": 0.0}, "final_drive"),
        ({"step_up_efficiency": 0.0}, "step_up_efficiency"),
        ({"crossover": math.nan}, "crossover"),
        ({"step_up_mode": "sport"}, "step_up_mode"),
        ({"continuity_remedy": "ignore"}, "continuity_remedy"),
        ({"ring_teeth": 0}, "ring_teeth"),
        ({"control_teeth": 2.5}, "control_teeth"),
        ({"step_up_pinion_teeth": (18,)}, "step_up_pinion_teeth"),
        ({"planetary_diametral_pitch": 0.0}, "planetary_diametral_pitch"),
    ],
)
def test_invalid_input_names_the_field(kwargs, field):
    """Every rule of appendix A and of the physics raises ValueError naming the field."""
    with pytest.raises(ValueError, match=field):
        DesignInput(**kwargs)


def test_error_message_has_value_and_rule():
    """The message names field, value and rule (STYLE.md's example)."""
    with pytest.raises(ValueError) as err:
        DesignInput(rc_max=0.4, rc_min=0.5)
    assert str(err.value) == "rc_max must exceed rc_min, got rc_max=0.4, rc_min=0.5"


def test_infeasible_span_is_an_error():
    """CVPST span wider than the variator span → rg ≤ 0 by eq. 4-23."""
    with pytest.raises(ValueError, match="rg="):
        design_cvpst(DesignInput(rt_max=2.5, rt_min=0.4, rc_max=2.5, rc_min=0.5))


def test_result_is_json_able():
    """DesignResult.to_dict survives json round trip."""
    res = design_cvpst(DesignInput(belt_torque=30.0, belt_share=0.4, crossover=0.75))
    data = json.loads(json.dumps(res.to_dict()))
    assert data["case"] == 7
    assert data["gears"]["sun"]["teeth"] == res.gears.sun.teeth
    assert data["inputs"]["belt_torque"] == 30.0


# --- Properties -------------------------------------------------------------------------------

ratio = st.floats(0.05, 10.0, allow_nan=False)


@settings(max_examples=300, deadline=None)
@given(rt_max=ratio, rt_min=ratio, rc_max=ratio, rc_min=ratio)
def test_design_reproduces_its_spans_or_refuses(rt_max, rt_min, rc_max, rc_min):
    """A valid design gives cvpst_ratio(rc_max) = rt_max and cvpst_ratio(rc_min) = rt_min."""
    try:
        res = design_cvpst(DesignInput(rt_max=rt_max, rt_min=rt_min, rc_max=rc_max, rc_min=rc_min))
    except ValueError:
        # Refused: either an input rule, or the physics (0 < rg < 1, rcg > 0, whole gears).
        rg, rcg = (math.nan, math.nan)
        if rt_max > rt_min and rc_max > rc_min:
            try:
                rg, rcg = gear_ratios_from_spans(rt_max, rt_min, rc_max, rc_min)
            except ZeroDivisionError:
                return
            assert not (0.05 < rg < 0.95 and 0.01 < rcg < 100), (rg, rcg)
        return
    assert 0.0 < res.rg < 1.0 and res.rcg > 0.0
    assert cvpst_ratio(rc_max, res.rg, res.rcg) == pytest.approx(rt_max, rel=1e-9)
    assert cvpst_ratio(rc_min, res.rg, res.rcg) == pytest.approx(rt_min, rel=1e-9)
    assert res.rst2 * res.rt_max >= res.rst1 * res.rt_min * (1 - 1e-12)


@settings(max_examples=300, deadline=None)
@given(
    rg=st.floats(0.05, 0.9),
    rcg=st.floats(0.1, 3.0),
    rc_min=st.floats(0.2, 1.0),
    span=st.floats(1.2, 8.0),
)
def test_design_recovers_the_gears_that_made_the_spans(rg, rcg, rc_min, span):
    """Forward kinematics (eq. 4-4) then design (eq. 4-23, 4-24) gives rg, rcg back."""
    rc_max = rc_min * span
    rt_max = float(cvpst_ratio(rc_max, rg, rcg))
    rt_min = float(cvpst_ratio(rc_min, rg, rcg))
    res = design_cvpst(DesignInput(rt_max=rt_max, rt_min=rt_min, rc_max=rc_max, rc_min=rc_min))
    assert res.rg == pytest.approx(rg, rel=1e-7)
    assert res.rcg == pytest.approx(rcg, rel=1e-7)
    assert variator_ratio_for(rt_min, res.rg, res.rcg) == pytest.approx(rc_min, rel=1e-7)


@settings(max_examples=100, deadline=None)
@given(
    rc=st.lists(st.floats(0.2, 5.0), min_size=1, max_size=20),
    rg=st.floats(0.05, 0.9),
    rcg=st.floats(0.1, 3.0),
)
def test_batch_and_scalar_kinematics_agree(rc, rg, rcg):
    """Scalar and array calls of the CVPST kinematics give the same numbers."""
    arr = np.asarray(rc)
    for fn in (cvpst_ratio, belt_power_share):
        batch = fn(arr, rg, rcg)
        assert batch.shape == arr.shape
        scalar = np.array([fn(x, rg, rcg) for x in rc])
        np.testing.assert_allclose(batch, scalar, rtol=1e-14)
    rt = cvpst_ratio(arr, rg, rcg)
    np.testing.assert_allclose(variator_ratio_for(rt, rg, rcg), arr, rtol=1e-12)


@settings(max_examples=100, deadline=None)
@given(rt_min=st.floats(0.6, 1.2), c0=st.floats(0.05, 0.95))
def test_batch_and_scalar_design_equations_agree(rt_min, c0):
    """Scalar and array calls of eq. 4-23 … 4-25 give the same numbers."""
    rt_mins = np.array([rt_min, 0.9, 1.0])
    rg_b, rcg_b = gear_ratios_from_spans(2.5, rt_mins, 2.5, 0.5)
    for i, x in enumerate(rt_mins):
        rg_s, rcg_s = gear_ratios_from_spans(2.5, float(x), 2.5, 0.5)
        assert rg_b[i] == pytest.approx(rg_s, rel=1e-14)
        assert rcg_b[i] == pytest.approx(rcg_s, rel=1e-14)
    rcm = crossover_variator_ratio(np.array([c0, 0.75]), 2.5, 0.5)
    np.testing.assert_allclose(
        rt_min_for_crossover(rcm, 2.5, 2.5, 0.5),
        [rt_min_for_crossover(float(r), 2.5, 2.5, 0.5) for r in rcm],
        rtol=1e-14,
    )


# --- CLI ----------------------------------------------------------------------------------------


def test_cli_json_thesis_example(capsys):
    """`cvpst design --json` prints the c0 = 0.75 cruise design."""
    code = main(["design", "--crossover", "0.75", "--step-up-mode", "cruise", "--json"])
    out = capsys.readouterr()
    assert code == 0
    assert out.err == ""
    data = json.loads(out.out)
    for key in ("rg", "rcg", "rcm", "c0", "rt_max", "rt_min", "rst1", "rst2"):
        assert key in data
    for key in ("belt_torque_share", "case", "messages"):
        assert key in data
    assert data["rg"] == pytest.approx(0.286, abs=D3)
    assert data["rcg"] == pytest.approx(0.572, abs=D3)
    assert data["rt_min"] == pytest.approx(0.9, abs=D3)
    assert data["rst1"] == pytest.approx(1.55, abs=D2)
    assert data["rst2"] == pytest.approx(0.66, abs=D2)
    assert data["case"] == 3
    assert data["messages"] == []


def test_cli_belt_share_is_percent(capsys):
    """--belt-share is in percent."""
    assert main(["design", "--belt-share", "40", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["case"] == 2
    assert data["belt_torque_share"] == pytest.approx(0.4, rel=1e-12)
    assert data["rg"] == pytest.approx(0.315, abs=D3)


def test_cli_unit_conversion(capsys):
    """--max-speed in km/h and --engine-max-rpm in rpm reach eq. 4-31 in SI."""
    args = ["design", "--crossover", "0.75", "--step-up-mode", "cruise", "--json"]
    assert main(args + ["--max-speed", "50", "--engine-max-rpm", "1750"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["rst2_cruise"] == pytest.approx(0.66, abs=D2)  # both halved


def test_cli_table(capsys):
    """The table output has the ratios and the gear sizes."""
    assert main(["design"]) == 0
    out = capsys.readouterr().out
    assert "rg" in out and "Gear sizes" in out and "sun" in out


@pytest.mark.parametrize(
    ("argv", "field"),
    [
        (["--rc-max", "0.4"], "rc_max"),
        (["--crossover", "1.5"], "crossover"),
        (["--belt-share", "150"], "belt_share"),
        (["--belt-torque", "-3"], "belt_torque"),
        (["--step-up-efficiency", "1.2"], "step_up_efficiency"),
        (["--rto-max", "0.5"], "rto_max"),
        (["--rt-min", "3"], "rt_max"),
        (["--wheel-radius", "nan"], "wheel_radius"),
    ],
)
def test_cli_bad_input(capsys, argv, field):
    """Invalid option values: exit 2, field on stderr, nothing on stdout."""
    code = main(["design", *argv])
    out = capsys.readouterr()
    assert code == 2
    assert out.out == ""
    assert field in out.err


def test_cli_argparse_type_error(capsys):
    """Argparse type errors: exit 2, stderr only."""
    with pytest.raises(SystemExit) as err:
        main(["design", "--rc-max", "abc"])
    out = capsys.readouterr()
    assert err.value.code == 2
    assert out.out == ""
    assert "--rc-max" in out.err


def test_cli_unlimited_words(capsys):
    """The thesis program's 'Unlimited' / 'Unknown' mean not given."""
    argv = ["design", "--belt-torque", "Unlimited", "--crossover", "Unknown", "--json"]
    assert main(argv) == 0
    assert json.loads(capsys.readouterr().out)["case"] == 0
