"""The physics core against the thesis's printed numbers, hand calculations and invariants."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cvpst_gym import powertrain as ptm
from cvpst_gym.physics import cvpst as cv
from cvpst_gym.physics import engine as eng
from cvpst_gym.physics import gearbox as gb
from cvpst_gym.physics import vehicle as veh
from cvpst_gym.units import RAD_S_PER_RPM, G

RPM = RAD_S_PER_RPM
ENGINE = eng.EngineParams()
VEHICLE = veh.VehicleParams()
CVPST = cv.CVPSTParams()
FIVE = gb.StepGearboxParams()

finite = {"allow_nan": False, "allow_infinity": False}
positive = st.floats(min_value=1e-3, max_value=1e3, **finite)
variator = st.floats(min_value=1e-6, max_value=1e6, **finite)
engine_speed = st.floats(min_value=ENGINE.idle_speed, max_value=ENGINE.max_speed, **finite)


# ---------------------------------------------------------------------------------------------
# Table 6-2: the five-speed
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize(("gear", "factor"), [(0, 147.37), (1, 81.38), (2, 52.63), (3, 38.03), (4, 26.39)])
def test_table_6_2_engine_speed_factors(gear, factor):
    """ωe = factor · V (rpm per km/h) with rf 4.0 and r 0.279 m, to the printed 0.01."""
    got = gb.engine_speed_factor(FIVE.ratios[gear], 4.0, 0.279)
    assert abs(got - factor) <= 0.005


def test_eq_6_1_constant():
    """ωe[rpm] = 2.6526 rtf V[km/h] / r (eq. 6-1)."""
    assert gb.engine_speed_factor(1.0, 1.0, 1.0) == pytest.approx(2.6526, abs=5e-5)


@pytest.mark.parametrize(("gear", "v_kmh"), [(0, 23.75), (1, 43.00), (2, 66.50), (3, 92.03)])
def test_table_6_2_shift_speeds(gear, v_kmh):
    """Shift speeds at 3500 rpm, to the printed 0.01 km/h (the thesis's r = 279 mm fits them all:
    0.2785 or 0.2795 m would move 92.03 by ±0.16 km/h)."""
    got = gb.shift_speeds(FIVE, 4.0, 0.279, 3500 * RPM)[gear] * 3.6
    assert abs(got - v_kmh) <= 0.01
    assert len(gb.shift_speeds(FIVE, 4.0, 0.279, 3500 * RPM)) == 4


# ---------------------------------------------------------------------------------------------
# CVPST kinematics and power split (chapter 4)
# ---------------------------------------------------------------------------------------------


def test_belt_power_share_thesis_fig_6_23():
    """rg 0.28, rcg 0.57: belt carries 80 % at rc 0.5 and "about 44 percent" at rc 2.5 (6.2).

    Eq. 4-9 gives 0.57/1.27 = 44.88 % at rc 2.5, which the thesis reads off fig. 6-23 as "about
    44": the test holds the thesis's 44 as the whole percent (44 ≤ share < 45), not to ±0.5 %.
    """
    at_max = cv.belt_power_share(2.5, 0.28, 0.57)
    at_min = cv.belt_power_share(0.5, 0.28, 0.57)
    assert at_max == pytest.approx(0.57 / (2.5 * 0.28 + 0.57), rel=1e-14)
    assert 0.44 <= at_max < 0.45
    assert abs(at_min - 0.80) <= 0.005
    # the rest goes through the gears (eq. 4-10)
    assert cv.gear_power_share(2.5, 0.28, 0.57) == pytest.approx(1 - at_max, rel=1e-14)


def test_cvpst_ratio_span_of_the_two_gear_sets():
    """Table 6-3 set: rt 2.52 … 0.90 (DIGEST §6); overdrive redesign: 2.51 … 0.74 (table 6-1 "0.75")."""
    assert cv.cvpst_ratio(2.5, 0.28, 32 / 56) == pytest.approx(2.5169, abs=5e-5)
    assert cv.cvpst_ratio(0.5, 0.28, 32 / 56) == pytest.approx(0.8996, abs=5e-5)
    assert cv.cvpst_ratio(2.5, 0.19, 0.71) == pytest.approx(2.5105, abs=5e-5)
    assert cv.cvpst_ratio(0.5, 0.19, 0.71) == pytest.approx(0.7391, abs=5e-5)


@given(rc=variator, rg=positive, rcg=positive)
def test_circulating_power_ratio_always_negative(rc, rg, rcg):
    """γ = −rcg/(rc rg + rcg) < 0 for every rc in (0, ∞): the CVPST splits, never recirculates (4-8)."""
    gamma = cv.circulating_power_ratio(rc, rg, rcg)
    assert gamma < 0
    assert gamma >= -1


@given(rc=variator, rg=positive, rcg=positive, t_in=st.floats(min_value=-500, max_value=500, **finite))
def test_power_split_is_loss_free_and_torque_scales_with_ratio(rc, rg, rcg, t_in):
    """P_CVT + P_PGT = P_in (4-9, 4-10); T_out = T_in rt = T_PGT (rg+1)/rg = T_CVT rc (rg+1)/rcg."""
    belt = cv.belt_power_share(rc, rg, rcg)
    gear = cv.gear_power_share(rc, rg, rcg)
    assert belt + gear == pytest.approx(1.0, rel=1e-12)
    assert 0.0 <= belt <= 1.0 and 0.0 <= gear <= 1.0
    rt = cv.cvpst_ratio(rc, rg, rcg)
    t_out = cv.output_torque(t_in, rc, rg, rcg)
    assert t_out == pytest.approx(t_in * rt, rel=1e-12, abs=1e-12)
    t_cvt = cv.belt_torque(t_in, rc, rg, rcg)
    t_pgt = t_in * gear
    assert t_out == pytest.approx(t_pgt * (rg + 1) / rg, rel=1e-9, abs=1e-9)
    assert t_out == pytest.approx(t_cvt * rc * (rg + 1) / rcg, rel=1e-9, abs=1e-9)
    # loss-free: output power = input power (ω_out = ω_in / rt)
    w_in = 300.0
    assert t_out * (w_in / rt) == pytest.approx(t_in * w_in, rel=1e-12, abs=1e-9)


@given(rc=st.floats(min_value=1e-3, max_value=1e3, **finite), rg=positive, rcg=positive)
def test_torque_split_ratio_eq_4_14(rc, rg, rcg):
    """T_PGT / T_CVT = rc rg / rcg (4-14)."""
    t_in = 100.0
    t_cvt = cv.belt_torque(t_in, rc, rg, rcg)
    t_pgt = t_in * cv.gear_power_share(rc, rg, rcg)
    assert t_pgt / t_cvt == pytest.approx(rc * rg / rcg, rel=1e-12)


@given(
    rc=st.floats(min_value=0.1, max_value=10.0, **finite),
    rg=st.floats(min_value=0.05, max_value=2.0, **finite),
    rcg=st.floats(min_value=0.05, max_value=2.0, **finite),
)
def test_variator_ratio_round_trip_and_derivative(rc, rg, rcg):
    """Inverse of eq. 4-4 and its derivative, over designable gear sets (the inverse is
    ill-conditioned where rt saturates at (1 + rg)/rg, far outside any design)."""
    rt = cv.cvpst_ratio(rc, rg, rcg)
    assert cv.variator_ratio_for(rt, rg, rcg) == pytest.approx(rc, rel=1e-8)
    h = rc * 1e-6
    numeric = (cv.cvpst_ratio(rc + h, rg, rcg) - cv.cvpst_ratio(rc - h, rg, rcg)) / (2 * h)
    assert cv.cvpst_ratio_derivative(rc, rg, rcg) == pytest.approx(numeric, rel=1e-5, abs=1e-12)


def test_crossover_eq_4_20():
    assert cv.crossover_variator_ratio(0.5, 2.5, 0.5) == pytest.approx(1.5)
    assert cv.crossover_variator_ratio(0.75, 2.5, 0.5) == pytest.approx(2.0)


# ---------------------------------------------------------------------------------------------
# CVPST efficiency (eq. 5-17)
# ---------------------------------------------------------------------------------------------


def test_efficiency_quadratics_eq_5_17():
    lo, hi = CVPST.efficiency_low, CVPST.efficiency_high
    at_one_lo = (lo[0] + lo[1] + lo[2]) / 100
    at_one_hi = (hi[0] + hi[1] + hi[2]) / 100
    assert abs(at_one_lo - at_one_hi) <= 0.001  # the two fits meet at rc = 1
    assert cv.cvpst_efficiency(1.0) == pytest.approx(0.932, abs=5e-4)
    assert cv.cvpst_efficiency(0.5) == pytest.approx(0.854, abs=5e-4)
    assert cv.cvpst_efficiency(2.0) == pytest.approx(0.884, abs=5e-4)
    assert cv.cvpst_efficiency(2.5) == pytest.approx(0.828, abs=5e-4)  # extrapolated (the default)
    # peak ≈ 93.2 % near rc = 1
    rc = np.linspace(0.5, 2.5, 2001)
    eta = cv.cvpst_efficiency(rc)
    assert eta.max() == pytest.approx(0.932, abs=1e-3)
    assert 0.95 <= rc[np.argmax(eta)] <= 1.0


def test_efficiency_clamp_mode():
    clamp = dataclasses.replace(CVPST, efficiency_outside="clamp")
    assert cv.cvpst_efficiency(2.5, clamp) == pytest.approx(cv.cvpst_efficiency(2.0), rel=1e-15)
    assert cv.cvpst_efficiency(0.3, clamp) == pytest.approx(cv.cvpst_efficiency(0.5), rel=1e-15)
    assert cv.cvpst_efficiency(1.3, clamp) == pytest.approx(cv.cvpst_efficiency(1.3), rel=1e-15)
    assert cv.cvpst_efficiency(2.5, clamp) > cv.cvpst_efficiency(2.5)


# ---------------------------------------------------------------------------------------------
# Engine torque (eq. 6-1)
# ---------------------------------------------------------------------------------------------


def test_wot_torque_eq_6_1():
    assert eng.wot_torque(1000 * RPM) == pytest.approx(121.4, abs=1e-9)
    assert eng.wot_torque(3500 * RPM) == pytest.approx(158.65, abs=1e-9)
    assert eng.engine_torque(2000 * RPM, 1.0) == pytest.approx(eng.wot_torque(2000 * RPM), rel=1e-14)
    assert eng.engine_torque(2000 * RPM, 0.0) == pytest.approx(-eng.friction_torque(2000 * RPM), rel=1e-14)


@pytest.mark.parametrize("table", [None, ((100.0, 200.0, 366.0), (120.0, 150.0, 140.0))])
def test_wot_torque_on_a_grid_is_the_kernel_per_point(table):
    """The compiled grid loop (arrays over 64 points) gives each point's scalar value, bit for bit."""
    e = eng.EngineParams(torque_table=table)
    w = np.linspace(-10.0, 450.0, 3 * 70).reshape(3, 70)
    got = eng.wot_torque(w, e)
    assert got.shape == w.shape
    assert np.array_equal(got, [[eng.wot_torque(float(x), e) for x in row] for row in w])
    assert np.array_equal(eng.wot_torque(w[0, :10], e), got[0, :10])  # the small-array path agrees


def test_wot_power_rises_to_the_redline():
    p_max, w_at = eng.max_power()
    assert w_at == pytest.approx(3500 * RPM)
    assert p_max == pytest.approx(158.65 * 3500 * RPM, rel=1e-12)  # ≈ 58 kW
    assert 57e3 < p_max < 59e3


# ---------------------------------------------------------------------------------------------
# Vehicle: air, rolling, mass (chapter 3)
# ---------------------------------------------------------------------------------------------


def test_air_density_eq_3_11():
    assert veh.air_density(101325.0, 15.0) == pytest.approx(1.225, rel=1e-12)
    assert VEHICLE.density == pytest.approx(1.225, rel=1e-12)
    assert veh.air_density(101325.0 * 0.9, 30.0) == pytest.approx(1.225 * 0.9 * 288.16 / 303.16, rel=1e-12)
    fixed = dataclasses.replace(VEHICLE, air_density=1.1)
    assert fixed.density == 1.1


@pytest.mark.parametrize(
    ("model", "v_kmh", "fr"),
    [
        ("constant", 50.0, 0.015),  # table 3-1, passenger car on concrete
        ("linear", 0.0, 0.01),  # eq. 3-15: 0.01 (1 + V/160)
        ("linear", 80.0, 0.015),
        ("linear", 120.0, 0.0175),
        ("pressure", 0.0, 0.01),  # eq. 3-16: fo + 3.24 fs (V/160)^2.5, fo 0.01, fs 0.005
        ("pressure", 80.0, 0.01 + 3.24 * 0.005 * 0.5**2.5),  # 0.012864
        ("pressure", 160.0, 0.01 + 3.24 * 0.005),  # 0.0262
    ],
)
def test_rolling_models(model, v_kmh, fr):
    p = dataclasses.replace(VEHICLE, rolling_model=model)
    assert veh.rolling_coefficient(v_kmh / 3.6, p) == pytest.approx(fr, rel=1e-12)


def test_road_load_by_hand():
    """Rx + DA on level road at 72 km/h with the 10 km/h headwind (eq. 3-9, 3-14, 3-15, 3-17)."""
    v = 20.0
    fr = 0.01 * (1 + 72.0 / 160.0)
    drag = 0.5 * 1.225 * 0.3 * VEHICLE.frontal_area * (20.0 + 10 / 3.6) ** 2
    assert veh.road_load(v, VEHICLE) == pytest.approx(fr * 800 * G + drag, rel=1e-12)
    # 5 % grade adds W sin θ and scales rolling by cos θ
    th = math.atan(0.05)
    want = fr * 800 * G * math.cos(th) + drag + 800 * G * math.sin(th)
    assert veh.road_load(v, VEHICLE, grade_percent=5.0) == pytest.approx(want, rel=1e-12)


def test_mass_factor_eq_3_20():
    assert veh.mass_factor(0.0) == pytest.approx(1.04)
    assert veh.mass_factor(15.5) == pytest.approx(1.04 + 0.0025 * 15.5**2)


@given(rtf=st.floats(min_value=0.0, max_value=25.0, **finite))
def test_gillespie_identity_with_default_inertias(rtf):
    """(Ie + It)/r² = 0.0025 M and (Id rf² + Iw)/r² = 0.04 M for the thesis car, so the inertia model
    with η = 1 has Gillespie's mass k M at any total ratio (to 1e-3)."""
    inertia_in = ENGINE.inertia + VEHICLE.transmission_inertia
    m_eff = veh.effective_mass(rtf, 1.0, inertia_in, VEHICLE)
    assert VEHICLE.inertia_model == "inertias"
    assert m_eff == pytest.approx(veh.mass_factor(rtf) * VEHICLE.mass, rel=1e-3)


# ---------------------------------------------------------------------------------------------
# Fuel: BSFC, cut-off, idle, best-efficiency line
# ---------------------------------------------------------------------------------------------


@given(w=engine_speed, load=st.floats(min_value=1e-6, max_value=1.0, **finite))
def test_bsfc_finite_and_positive_wherever_the_engine_delivers_power(w, load):
    t = load * eng.wot_torque(w)
    b = eng.bsfc(w, t)
    assert np.isfinite(b) and b > 0
    assert eng.fuel_rate(w, t) > 0


def test_bsfc_is_inf_without_power():
    assert eng.bsfc(2000 * RPM, 0.0) == np.inf
    assert eng.bsfc(2000 * RPM, -10.0) == np.inf


def test_minimum_bsfc_of_the_default_map():
    """A realistic bowl: 240–270 g/kWh at mid speed (1500–3000 rpm) and 60–90 % load."""
    rpm = np.linspace(1000, 3500, 501)
    w = rpm * RPM
    t_wot = eng.wot_torque(w)
    load = np.linspace(0.01, 1.0, 397)
    ww, ll = np.meshgrid(w, load, indexing="ij")
    b = eng.bsfc(ww, ll * t_wot[:, None])
    i, j = np.unravel_index(np.argmin(b), b.shape)
    assert 240 <= b[i, j] <= 270
    assert 1500 <= rpm[i] <= 3000
    assert 0.60 <= load[j] <= 0.90
    # a bowl: worse at low load and at the speed ends
    assert eng.bsfc(w[i], 0.2 * t_wot[i]) > b[i, j] + 50
    assert eng.bsfc(1000 * RPM, load[j] * 121.4) > b[i, j]
    assert eng.bsfc(3500 * RPM, load[j] * 158.65) > b[i, j]


def test_fuel_cut_on_overrun_and_above_the_rev_limit():
    for rpm in (1200.0, 2000.0, 3400.0):
        w = rpm * RPM
        assert eng.fuel_rate(w, eng.engine_torque(w, 0.0), 0.0) == 0.0
        assert eng.fuel_rate(w, eng.engine_torque(w, 0.3), 0.3) > 0.0
    above = ENGINE.fuel_cut_speed * 1.01
    assert ENGINE.fuel_cut_speed >= ENGINE.max_speed
    assert eng.fuel_rate(above, 100.0, 1.0) == 0.0
    assert eng.fuel_rate(above, 100.0) == 0.0
    assert eng.engine_torque(above, 1.0) == pytest.approx(-eng.friction_torque(above), rel=1e-14)


def test_idle_fuel_at_idle():
    w = ENGINE.idle_speed
    assert eng.fuel_rate(w, eng.engine_torque(w, 0.0), 0.0) == pytest.approx(ENGINE.idle_fuel_rate, rel=1e-15)
    assert eng.fuel_rate(w, 0.0, None) == pytest.approx(ENGINE.idle_fuel_rate, rel=1e-15)
    assert eng.fuel_rate(w, 100.0, 1.0) >= ENGINE.idle_fuel_rate


LINE = eng.best_efficiency_line()


@pytest.mark.parametrize(
    "power_kw",
    [
        2.0,
        5.0,
        10.0,
        15.0,
        20.0,
        30.0,
        40.0,
        50.0,
        57.0,
    ],
)
def test_best_efficiency_line_beats_every_other_feasible_speed(power_kw):
    """On a 5001-speed brute-force grid, no feasible speed burns less than the line (0.1 %: the line's
    own grid is 400 speeds × 200 powers)."""
    p = power_kw * 1e3
    w_line = LINE.speed_for(p)
    t_line = p / w_line
    assert t_line <= eng.wot_torque(w_line) + 1e-9
    f_line = eng.fuel_rate(w_line, t_line)
    ws = np.linspace(ENGINE.idle_speed, ENGINE.max_speed, 5001)
    tq = p / ws
    ok = tq <= eng.wot_torque(ws)
    f_best = eng.fuel_rate(ws[ok], tq[ok]).min()
    assert f_line <= f_best * 1.001


def test_best_efficiency_line_is_monotone_and_feasible():
    assert np.all(np.diff(LINE.speed) >= 0)
    assert np.all(LINE.torque <= eng.wot_torque(LINE.speed) + 1e-9)
    assert LINE.speed[0] == ENGINE.idle_speed and LINE.speed[-1] <= ENGINE.max_speed


# ---------------------------------------------------------------------------------------------
# Batch and scalar calls agree
# ---------------------------------------------------------------------------------------------


def _agree(fn, *columns):
    """fn over arrays equals fn element by element over scalars (floats and 0-d arrays)."""
    arrays = [np.asarray(c, dtype=float) for c in columns]
    batch = np.asarray(fn(*arrays), dtype=float)
    assert batch.shape == arrays[0].shape
    for k in range(arrays[0].size):
        scalar = fn(*(float(a[k]) for a in arrays))
        assert np.ndim(scalar) == 0
        np.testing.assert_allclose(float(scalar), batch[k], rtol=1e-12, atol=1e-12)
        zero_d = fn(*(a[k : k + 1].reshape(()) for a in arrays))
        np.testing.assert_allclose(np.asarray(zero_d, dtype=float), batch[k], rtol=1e-12, atol=1e-12)


N = st.integers(min_value=1, max_value=6)


def columns(n, lo, hi):
    return st.lists(st.floats(min_value=lo, max_value=hi, **finite), min_size=n, max_size=n)


@settings(max_examples=30, deadline=None)
@given(data=st.data(), n=N)
def test_vehicle_functions_batch_equals_scalar(data, n):
    v = data.draw(columns(n, 0.0, 60.0))
    g = data.draw(columns(n, -10.0, 10.0))
    rtf = data.draw(columns(n, 2.0, 16.0))
    eta = data.draw(columns(n, 0.7, 1.0))
    t_in = data.draw(columns(n, -30.0, 160.0))
    rate = data.draw(columns(n, -5.0, 5.0))
    for model in ("constant", "linear", "pressure"):
        p = dataclasses.replace(VEHICLE, rolling_model=model)
        _agree(lambda s, p=p: veh.rolling_coefficient(s, p), v)
    _agree(veh.air_density, data.draw(columns(n, 8e4, 1.1e5)), data.draw(columns(n, -20.0, 40.0)))
    _agree(lambda s: veh.aerodynamic_drag(s, VEHICLE), v)
    _agree(veh.grade_angle, g)
    _agree(lambda s, gr: veh.road_load(s, VEHICLE, grade_percent=gr), v, g)
    _agree(veh.mass_factor, rtf)
    _agree(veh.directional_efficiency, t_in, eta)
    for model in ("inertias", "mass_factor"):
        p = dataclasses.replace(VEHICLE, inertia_model=model)
        _agree(lambda r, e, p=p: veh.effective_mass(r, e, 0.1557, p), rtf, eta)
        _agree(
            lambda t, r, e, rr, s, p=p: veh.longitudinal_acceleration(t, r, e, rr, 0.1557, s, p),
            t_in, rtf, eta, rate, v,
        )  # fmt: skip


@settings(max_examples=30, deadline=None)
@given(data=st.data(), n=N)
def test_engine_functions_batch_equals_scalar(data, n):
    w = data.draw(columns(n, 0.0, 420.0))
    t = data.draw(columns(n, -30.0, 170.0))
    u = data.draw(columns(n, 0.0, 1.0))
    _agree(eng.wot_torque, w)
    _agree(eng.friction_torque, w)
    _agree(eng.engine_torque, w, u)
    _agree(eng.willans_efficiency, w)
    _agree(lambda s, q: eng.fuel_rate(s, q), w, t)
    _agree(eng.fuel_rate, w, t, u)
    _agree(eng.bsfc, w, t)
    table = dataclasses.replace(ENGINE, torque_table=((100.0, 200.0, 370.0), (120.0, 150.0, 158.0)))
    _agree(lambda s: eng.wot_torque(s, table), w)
    fmap = eng.FuelMapTable((100.0, 250.0, 370.0), (0.0, 80.0, 160.0), ((0.2e-3, 1e-3, 2e-3),) * 3)
    mapped = dataclasses.replace(ENGINE, fuel_map=fmap)
    _agree(lambda s, q: eng.fuel_rate(s, q, None, mapped), w, t)
    _agree(fmap, w, t)
    _agree(LINE.speed_for, data.draw(columns(n, 0.0, 6e4)))


@settings(max_examples=30, deadline=None)
@given(data=st.data(), n=N)
def test_cvpst_and_gearbox_functions_batch_equals_scalar(data, n):
    rc = data.draw(columns(n, 0.3, 3.0))
    rg = data.draw(columns(n, 0.1, 0.5))
    rcg = data.draw(columns(n, 0.3, 1.0))
    t = data.draw(columns(n, -50.0, 160.0))
    for fn in (
        cv.cvpst_ratio,
        cv.cvpst_ratio_derivative,
        cv.circulating_power_ratio,
        cv.belt_power_share,
        cv.gear_power_share,
    ):
        _agree(fn, rc, rg, rcg)
    # the inverse of eq. 4-4 takes CVPST ratios, which stay below its pole rt = 1 + 1/rg: feed it
    # the ratios the drawn variator ratios give (a variator ratio of 3 with rg = 0.5 is that pole)
    rt = cv.cvpst_ratio(np.asarray(rc), np.asarray(rg), np.asarray(rcg))
    _agree(cv.variator_ratio_for, rt, rg, rcg)
    _agree(cv.belt_torque, t, rc, rg, rcg)
    _agree(cv.output_torque, t, rc, rg, rcg)
    _agree(cv.cvpst_efficiency, rc)
    clamp = dataclasses.replace(CVPST, efficiency_outside="clamp")
    _agree(lambda r: cv.cvpst_efficiency(r, clamp), rc)
    _agree(cv.crossover_variator_ratio, data.draw(columns(n, 0.01, 0.99)), [2.5] * n, [0.5] * n)
    _agree(gb.engine_speed_factor, data.draw(columns(n, 0.5, 4.0)), [4.0] * n, [0.279] * n)
    gears = data.draw(st.lists(st.integers(0, 4), min_size=n, max_size=n))
    batch = gb.gear_ratio(np.asarray(gears), FIVE)
    assert [float(gb.gear_ratio(k, FIVE)) for k in gears] == list(np.asarray(batch, dtype=float))
    batch = gb.gear_efficiency(np.asarray(gears), FIVE)
    assert [float(gb.gear_efficiency(k, FIVE)) for k in gears] == list(np.asarray(batch, dtype=float))


@settings(max_examples=25, deadline=None)
@given(
    data=st.data(),
    n=N,
    transmission=st.sampled_from(["cvpst", "step"]),
    launch=st.sampled_from(["clutch", "rigid"]),
)
def test_powertrain_evaluate_batch_equals_scalar(data, n, transmission, launch):
    pt = ptm.Powertrain(transmission=transmission, launch=launch)
    v = np.asarray(data.draw(columns(n, 0.0, 40.0)))
    rc = np.asarray(data.draw(columns(n, 0.5, 2.5)))
    rate = np.asarray(data.draw(columns(n, -2.0, 2.0)))
    u = np.asarray(data.draw(columns(n, 0.0, 1.0)))
    gears = np.asarray(data.draw(st.lists(st.integers(0, pt.n_gears - 1), min_size=n, max_size=n)))
    batch = ptm.evaluate(pt, v, rc, gears, rate, u)
    for k in range(n):
        one = ptm.evaluate(pt, float(v[k]), float(rc[k]), int(gears[k]), float(rate[k]), float(u[k]))
        for name, b, s in zip(ptm.Outputs._fields, batch, one, strict=True):
            np.testing.assert_allclose(
                np.asarray(s, dtype=float),
                np.asarray(b, dtype=float)[k],
                rtol=1e-12,
                atol=1e-12,
                err_msg=name,
            )


# ---------------------------------------------------------------------------------------------
# Powertrain.evaluate
# ---------------------------------------------------------------------------------------------


def test_evaluate_constant_ratio_mass_factor_by_hand():
    """Step gearbox, first gear, mass-factor mode: a = (Te rtf η / r − R) / (k M) (eq. 3-21)."""
    vehicle = dataclasses.replace(VEHICLE, inertia_model="mass_factor")
    engine = eng.EngineParams(accessory_power=0.0)
    pt = ptm.Powertrain(vehicle=vehicle, engine=engine, transmission="step", launch="rigid")
    v = 15.0 / 3.6  # 15 km/h in first: 2210 rpm
    out = ptm.evaluate(pt, v, 1.0, 0, 0.0, 1.0)
    rtf = 3.875 * 4.0
    r = 0.279
    w_e = rtf * v / r
    n = w_e / RPM
    assert n == pytest.approx(147.37 * 15.0, rel=1e-4)
    te = -0.000004 * n * n + 0.0329 * n + 92.5
    eta = pt.gearbox.efficiencies[0] * pt.vehicle.final_drive_efficiency
    fr = 0.01 * (1 + 15.0 / 160.0)
    big_r = fr * 800 * G + 0.5 * 1.225 * 0.3 * pt.vehicle.frontal_area * (v + 10 / 3.6) ** 2
    k = 1.04 + 0.0025 * rtf**2
    a = (te * rtf * eta / r - big_r) / (k * 800)
    assert float(out.engine_speed) == pytest.approx(w_e, rel=1e-12)
    assert float(out.engine_torque) == pytest.approx(te, rel=1e-12)
    assert float(out.total_ratio) == pytest.approx(rtf, rel=1e-12)
    assert float(out.efficiency) == pytest.approx(eta, rel=1e-12)
    assert float(out.road_load) == pytest.approx(big_r, rel=1e-12)
    assert float(out.acceleration) == pytest.approx(a, rel=1e-12)


@pytest.mark.parametrize(
    ("transmission", "speed", "rc", "gear", "rc_rate", "throttle"),
    [
        ("step", 15.0 / 3.6, 1.0, 0, 0.0, 1.0),
        ("step", 60.0 / 3.6, 1.0, 2, 0.0, 0.6),
        ("cvpst", 30.0 / 3.6, 1.2, 0, 0.0, 1.0),
        ("cvpst", 30.0 / 3.6, 1.2, 0, -1.5, 1.0),  # ratio falling: engine energy released
        ("cvpst", 50.0 / 3.6, 1.2, 1, 0.8, 0.5),  # ratio rising: engine spun up
    ],
)
def test_evaluate_power_balance_in_inertias_mode(transmission, speed, rc, gear, rc_rate, throttle):
    """Engine power = wheel power + transmission loss + inertia power + accessories (clutch locked).

    The first case is beyond grip: traction control cuts the torque, and the balance still holds."""
    pt = ptm.Powertrain(transmission=transmission, launch="clutch")
    out = ptm.evaluate(pt, speed, rc, gear, rc_rate, throttle)
    assert not bool(out.slipping) and float(out.engine_torque) > 0
    v = pt.vehicle
    r = v.wheel_radius
    a = float(out.acceleration)
    w_in = float(out.input_speed)
    w_in_dot = (float(out.total_ratio) * a + float(out.total_ratio_rate) * speed) / r
    i_in = pt.engine.inertia + v.transmission_inertia
    inertia_power = i_in * w_in * w_in_dot + v.wheel_side_inertia / r**2 * a * speed
    wheel_power = (v.total_mass * a + float(out.road_load)) * speed
    engine_power = float(out.engine_torque) * float(out.engine_speed)
    assert float(out.engine_power) == pytest.approx(engine_power, rel=1e-12)
    total = wheel_power + float(out.transmission_loss_power) + inertia_power + float(out.clutch_loss_power)
    total += float(out.accessory_power)
    assert float(out.accessory_power) == pytest.approx(pt.engine.accessory_power, rel=1e-12)
    assert total == pytest.approx(engine_power, rel=1e-9)
    tyre = v.total_mass * a + float(out.road_load)
    assert float(out.tyre_force) == pytest.approx(tyre, rel=1e-12)
    assert tyre <= float(out.grip_force) * (1 + 1e-12)
    if float(out.traction_cut) > 0:  # at the limit exactly
        assert tyre == pytest.approx(float(out.grip_force), rel=1e-12)
    assert float(out.transmission_loss_power) > 0
    if rc_rate < 0:  # the ratio-change term pushes the car: more acceleration than at fixed ratio
        free = dataclasses.replace(pt, vehicle=dataclasses.replace(v, tyre_friction=None))  # within grip
        fixed = ptm.evaluate(free, speed, rc, gear, 0.0, throttle)
        assert float(ptm.evaluate(free, speed, rc, gear, rc_rate, throttle).acceleration) > float(
            fixed.acceleration
        )
