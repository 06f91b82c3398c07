"""The simulator against the thesis's closed-form solutions, convergence, and located events."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from cvpst_gym import closed_form as cf
from cvpst_gym import integrate as itg
from cvpst_gym import schedules
from cvpst_gym.physics import engine as eng
from cvpst_gym.physics.cvpst import CVPSTParams
from cvpst_gym.physics.engine import EngineParams
from cvpst_gym.physics.gearbox import StepGearboxParams
from cvpst_gym.physics.vehicle import VehicleParams, mass_factor
from cvpst_gym.powertrain import Powertrain
from cvpst_gym.simulator import simulate
from cvpst_gym.units import RAD_S_PER_RPM, G

KMH = 1 / 3.6


def _linear_engine(b_rpm=0.01, c=110.0) -> EngineParams:
    return EngineParams(torque_coefficients_rpm=(0.0, b_rpm, c), accessory_power=0.0)


def _no_drag_vehicle(**kw) -> VehicleParams:
    # The closed forms are the thesis's: no grip limit unless a test asks for one.
    base = dict(drag_coefficient=0.0, rolling_model="constant", rolling_coefficient=0.012, tyre_friction=None)
    base.update(kw)
    return VehicleParams(**base)


def test_constant_ratio_matches_eq_5_8_to_5_10():
    """One gear, linear torque, constant load: the simulator follows V, a, D of eq. 5-8 … 5-10."""
    ratio, eta = 1.0, 0.95  # 80 km/h is 3043 rpm: below the redline throughout
    vehicle = _no_drag_vehicle(final_drive_efficiency=1.0, inertia_model="mass_factor")
    pt = Powertrain(
        vehicle=vehicle,
        engine=_linear_engine(),
        gearbox=StepGearboxParams(ratios=(ratio,), efficiencies=(eta,)),
        transmission="step",
        launch="rigid",
    )
    v0 = 20 * KMH
    traj = simulate(pt, schedules.StepTorqueLimited(), target_speed=80 * KMH, initial_speed=v0)
    rtf = ratio * vehicle.final_drive_ratio
    b_rad = 0.01 / RAD_S_PER_RPM
    km = mass_factor(rtf) * vehicle.mass
    load = vehicle.rolling_coefficient * vehicle.mass * G
    q, c = cf.constant_ratio_coefficients(b_rad, 110.0, rtf, eta, vehicle.wheel_radius, km, load)
    t = traj.time
    v_ref = cf.constant_ratio_speed(t, v0, q, c)
    a_ref = cf.constant_ratio_acceleration(t, v0, q, c)
    d_ref = cf.constant_ratio_distance(t, v0, q, c)
    assert traj.time[-1] > 5.0  # a real run, not a stub
    np.testing.assert_allclose(traj.speed, v_ref, rtol=1e-6)
    np.testing.assert_allclose(traj.acceleration, a_ref, rtol=1e-6)
    np.testing.assert_allclose(traj.distance[1:], d_ref[1:], rtol=1e-6)


def _hold_redline(rc0: float) -> schedules.CVPSTTorqueLimited:
    """Engine held at the redline from the start (stage II at ``rc0``), no step-up shift."""
    return schedules.CVPSTTorqueLimited(initial_stage="stage II", initial_rc=rc0, step_up=False)


def _constant_power_powertrain(rolling: float, accessory: float = 0.0, **vehicle_kw) -> Powertrain:
    vehicle = _no_drag_vehicle(rolling_coefficient=rolling, final_drive_efficiency=1.0, **vehicle_kw)
    cvpst = CVPSTParams(efficiency_low=(0, 0, 90.0), efficiency_high=(0, 0, 90.0), step_up_efficiency=1.0)
    engine = EngineParams(accessory_power=accessory)
    return Powertrain(vehicle=vehicle, engine=engine, cvpst=cvpst, transmission="cvpst", launch="rigid")


def _rc_at(pt: Powertrain, speed: float) -> float:
    rtf = pt.engine.max_speed * pt.vehicle.wheel_radius / speed
    return float(pt.variator_ratio_for_total(rtf, 0))


@pytest.mark.parametrize("accessory", [0.0, 300.0])
def test_constant_power_matches_eq_5_23(accessory):
    """Engine held at the redline (stage II): times to speed follow eq. 5-23 (less the accessories)."""
    pt = _constant_power_powertrain(rolling=0.012, accessory=accessory)
    v0 = 30 * KMH
    traj = simulate(pt, _hold_redline(_rc_at(pt, v0)), target_speed=78 * KMH, initial_speed=v0)
    v = pt.vehicle
    m_eff = v.mass + v.wheel_side_inertia / v.wheel_radius**2  # engine inertia drops out when held
    from cvpst_gym.physics.engine import wot_torque

    power = float(wot_torque(pt.engine.max_speed, pt.engine)) * pt.engine.max_speed - accessory
    q = 0.9 * power / m_eff
    p = -v.rolling_coefficient * v.mass * G / m_eff
    for kmh in (40, 50, 60, 70, 78):
        t_model = traj.time_to_speed(kmh * KMH)
        t_ref = float(cf.constant_power_time(kmh * KMH, v0, q, p))
        assert t_model == pytest.approx(t_ref, rel=1e-5)  # the issue asks 0.1 %; RK4 at 0.1 s gives ~1e-6


def test_power_limited_without_load_matches_eq_5_25():
    """No road load at all: V = sqrt(2 Q t + V0²) (eq. 5-25 … 5-27)."""
    pt = _constant_power_powertrain(rolling=0.0)
    v0 = 30 * KMH
    traj = simulate(pt, _hold_redline(_rc_at(pt, v0)), target_speed=78 * KMH, initial_speed=v0)
    v = pt.vehicle
    from cvpst_gym.physics.engine import wot_torque

    power = float(wot_torque(pt.engine.max_speed, pt.engine)) * pt.engine.max_speed
    q = 0.9 * power / (v.mass + v.wheel_side_inertia / v.wheel_radius**2)
    # The issue asks 0.1 %; RK4 at 0.1 s gives ~1e-6 here.
    np.testing.assert_allclose(traj.speed, cf.power_limited_speed(traj.time, v0, q), rtol=1e-5)
    np.testing.assert_allclose(traj.distance[1:], cf.power_limited_distance(traj.time, v0, q)[1:], rtol=1e-5)


def test_grip_limited_acceleration_is_the_closed_form():
    """Engine held at the redline at low speed, more force than the tyres carry: traction control
    holds a = (μ ψ M g − R) / (M (1 + μ h/L)) until the power-limited force falls below it."""
    pt = _constant_power_powertrain(
        rolling=0.012, tyre_friction=0.8, front_weight_share=0.6, cg_height_ratio=0.2
    )
    v0 = 30 * KMH
    traj = simulate(pt, _hold_redline(_rc_at(pt, v0)), target_speed=45 * KMH, initial_speed=v0)
    v = pt.vehicle
    a_grip = (0.8 * 0.6 * v.mass * G - 0.012 * v.mass * G) / (v.mass * (1 + 0.8 * 0.2))
    power = 0.9 * float(eng.wot_torque(pt.engine.max_speed, pt.engine)) * pt.engine.max_speed
    assert power / (45 * KMH) > a_grip * v.mass + 0.012 * v.mass * G  # grip-limited all the way
    np.testing.assert_allclose(traj.acceleration, a_grip, rtol=1e-9)
    np.testing.assert_allclose(traj.speed, v0 + a_grip * traj.time, rtol=1e-9)
    assert traj.engine_torque.max() < 0.99 * float(eng.wot_torque(pt.engine.max_speed, pt.engine))


RUNS = [
    ("step", schedules.StepTorqueLimited),
    ("step", schedules.StepBestFuel),
    ("cvpst", schedules.CVPSTTorqueLimited),
    ("cvpst", schedules.CVPSTBestFuel),
]


@pytest.mark.parametrize("transmission,schedule", RUNS)
@pytest.mark.parametrize("launch", ["rigid", "clutch"])
@pytest.mark.parametrize("inertia_model", ["mass_factor", "inertias"])
def test_halving_the_step_changes_0_100_by_under_0_1_percent(transmission, schedule, launch, inertia_model):
    pt = Powertrain(
        vehicle=VehicleParams(inertia_model=inertia_model), transmission=transmission, launch=launch
    )
    t1 = simulate(pt, schedule(), dt=0.1).time_to_speed(100 * KMH)
    t2 = simulate(pt, schedule(), dt=0.05).time_to_speed(100 * KMH)
    assert t1 is not None and t2 is not None
    assert abs(t1 - t2) / t2 < 1e-3


def test_shift_events_are_located_at_the_redline():
    """Shift speeds of the five-speed run equal table 6-2's (23.75, 43.00, 66.50, 92.03 km/h)."""
    pt = Powertrain(transmission="step", launch="rigid")
    traj = simulate(pt, schedules.StepTorqueLimited())
    shifts = [t for t, name in traj.events if "gear" in name]
    assert len(shifts) == 4
    speeds_kmh = [float(np.interp(t, traj.time, traj.speed)) * 3.6 for t in shifts]
    np.testing.assert_allclose(speeds_kmh, [23.75, 43.00, 66.50, 92.03], atol=0.01)
    # The engine is at the redline exactly when each shift happens (not a step later).
    for t in shifts:
        k = int(np.nonzero(traj.time == t)[0][0])  # the point recorded at the event, old gear
        assert traj.engine_speed[k] == pytest.approx(pt.engine.max_speed, rel=1e-7)


def test_cvpst_stages_follow_the_thesis():
    """Stage I at rc_max, stage II held at the redline, step-up shift at rc_min with continuous ratio."""
    pt = Powertrain(transmission="cvpst", launch="rigid")
    traj = simulate(pt, schedules.CVPSTTorqueLimited())
    names = [name for _, name in traj.events]
    assert names[:2] == ["stage II", "stage III (gear 2)"]
    t_ii, t_iii = traj.events[0][0], traj.events[1][0]
    before = traj.time < t_ii
    assert np.allclose(traj.variator_ratio[before], pt.cvpst.rc_max)
    held = (traj.time > t_ii) & (traj.time <= traj.events[-1][0])
    assert np.allclose(traj.engine_speed[held], pt.engine.max_speed, rtol=1e-9)
    k = np.nonzero(traj.time == t_iii)[0]
    assert len(k) == 2  # recorded before and after the shift
    assert traj.variator_ratio[k[0]] == pytest.approx(pt.cvpst.rc_min)
    assert traj.total_ratio[k[1]] == pytest.approx(traj.total_ratio[k[0]], rel=1e-9)
    assert traj.gear[k[1]] == 2
    # Stage-II start speed is eq. 5-11's V1 = ωemax r / (rf rst1 rtmax).
    v1 = float(np.interp(t_ii, traj.time, traj.speed))
    rt_max = pt.transmission_ratio(pt.cvpst.rc_max, 0) * pt.vehicle.final_drive_ratio
    assert v1 == pytest.approx(pt.engine.max_speed * pt.vehicle.wheel_radius / rt_max, rel=1e-7)


def test_clutch_launch_keeps_the_engine_at_or_above_idle():
    pt = Powertrain(transmission="cvpst", launch="clutch")
    traj = simulate(pt, schedules.CVPSTTorqueLimited())
    assert np.all(traj.engine_speed >= pt.engine.idle_speed * (1 - 1e-12))
    assert any(name == "clutch locked" for _, name in traj.events)
    assert traj.slipping[0] and not traj.slipping[-1]


def test_energy_balance_of_a_simulated_run():
    """Engine work = kinetic energy (car + rotating parts) + road work + losses + accessories, by hand."""
    pt = Powertrain(transmission="cvpst", launch="clutch")
    traj = simulate(pt, schedules.CVPSTTorqueLimited(), target_speed=100 * KMH, dt=0.02)
    v = pt.vehicle
    speed, w_e = traj.speed[-1], traj.engine_speed[-1]
    w_in = traj.total_ratio[-1] * speed / v.wheel_radius
    w_e0 = traj.engine_speed[0]
    ke = 0.5 * v.total_mass * speed**2 + 0.5 * v.wheel_side_inertia * (speed / v.wheel_radius) ** 2
    ke += 0.5 * pt.engine.inertia * (w_e**2 - w_e0**2) + 0.5 * v.transmission_inertia * w_in**2
    spent = ke + traj.road_work[-1] + traj.transmission_loss[-1] + traj.clutch_loss[-1]
    spent += traj.accessory_work[-1]
    assert traj.accessory_work[-1] > 0.9 * pt.engine.accessory_power * traj.time[-1]
    assert traj.engine_work[-1] == pytest.approx(spent, rel=1e-4)


@pytest.mark.parametrize("transmission,schedule", RUNS)
@pytest.mark.parametrize("launch", ["rigid", "clutch"])
def test_ledger_closes_on_every_run(transmission, schedule, launch):
    """Every transmission × schedule × launch: |residual| ≤ 0.1 % of engine work, no negative row."""
    pt = Powertrain(transmission=transmission, launch=launch)
    ledger = simulate(pt, schedule(), target_speed=120 * KMH).energy_balance()
    assert abs(ledger["residual_j"]) <= 1e-3 * ledger["engine_work_j"], ledger
    assert all(ledger[k] >= 0.0 for k in ledger if k.endswith("_j") and k != "residual_j"), ledger
    assert ledger["fuel_energy_j"] > 2 * ledger["engine_work_j"]  # the engine's own loss is real
    if transmission == "step":  # the five upshifts' rotational energy, booked (23.8 kJ at 0-120)
        assert ledger["shift_loss_j"] > 1e3


def test_peak_acceleration_within_grip():
    """The default (consistent) car never accelerates harder than μ g ψ / (1 + μ h/L) allows."""
    pt = Powertrain()
    v = pt.vehicle
    a_max = v.tyre_friction * G * v.front_weight_share / (1 + v.tyre_friction * v.cg_height_ratio)
    for transmission, schedule in RUNS:
        traj = simulate(
            dataclasses.replace(pt, transmission=transmission), schedule(), target_speed=120 * KMH
        )
        assert traj.acceleration.max() <= a_max * (1 + 1e-9)
        assert traj.acceleration.max() > 0.9 * a_max  # the limit is reached: the test can fail


def test_bad_simulate_input_names_the_field():
    pt = Powertrain()
    with pytest.raises(ValueError, match="dt"):
        simulate(pt, schedules.CVPSTTorqueLimited(), dt=-1)
    with pytest.raises(ValueError, match="target_speed"):
        simulate(pt, schedules.CVPSTTorqueLimited(), target_speed=0.0)
    with pytest.raises(ValueError, match="transmission"):
        simulate(pt, schedules.StepTorqueLimited())
    with pytest.raises(ValueError, match="t_max=inf"):
        simulate(pt, schedules.CVPSTTorqueLimited(), t_max=float("inf"))
    with pytest.raises(ValueError, match="initial_stage"):
        simulate(pt, schedules.CVPSTTorqueLimited(initial_stage="stage III"))


def test_a_full_record_is_reported_not_truncated():
    """The compiled loop stops with FULL when its record is out of rows (simulate then retries with
    twice the rows); with rows enough it records the run simulate returns, point for point."""
    from cvpst_gym import simulator as sim
    from cvpst_gym.powertrain import pack

    pt = Powertrain(transmission="step", launch="clutch")
    schedule = schedules.StepTorqueLimited(shift_time=0.3)
    y0 = itg.DriveState.initial(pt, 1, rc=np.nan).y[:, 0].copy()
    road = (np.nan, np.nan, np.nan)
    args = (pack(pt), schedule.spec(pt), y0, 0, schedules.M_GEAR, 100 * KMH, 0.1, 60.0, *road)
    small = np.empty((20, sim.N_RECORD)), np.empty((20, sim.N_EVENT_COLS))
    status, n_small, _ = sim.simulate_k(*args, *small)
    assert status == sim.FULL and n_small <= 20
    big = np.empty((2000, sim.N_RECORD)), np.empty((200, sim.N_EVENT_COLS))
    status, n_rows, n_events = sim.simulate_k(*args, *big)
    assert status == sim.DONE and n_rows > 20 and n_events >= 9  # 4 shifts, 4 ends of shift, target
    traj = simulate(pt, schedule, target_speed=100 * KMH)
    np.testing.assert_array_equal(traj.speed, big[0][:n_rows, sim.R_SPEED])
    assert [e for _, e in traj.events][-1] == "target speed"
