"""The FASTSim cross-check's car builder (benchmarks/fastsim_car.py); fastsim itself is optional."""

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest

from cvpst_gym.envs.params import default_powertrain
from cvpst_gym.physics import engine as eng
from cvpst_gym.physics.vehicle import VehicleParams

sys.path.insert(0, str(Path(__file__).parent.parent / "benchmarks"))
import fastsim_car  # noqa: E402


def test_equivalent_rolling_coefficient_matches_the_rolling_work():
    t = np.arange(0.0, 101.0)
    v = np.where(t < 50, t * 0.5, 25.0)  # a ramp to 90 km/h, then a cruise
    veh = VehicleParams()  # the linear model 0.01 (1 + v / 160 km/h)
    fr = fastsim_car.equivalent_rolling_coefficient(veh, t, v)
    tt = np.arange(0.0, 100.0 + 1e-9, 0.1)
    vv = np.interp(tt, t, v)
    assert fr == pytest.approx(np.sum(0.01 * (1 + vv * 3.6 / 160) * vv) / np.sum(vv), rel=1e-12)
    assert 0.01 < fr < 0.01 * (1 + 90 / 160)
    const = VehicleParams(rolling_model="constant", rolling_coefficient=0.013)
    assert fastsim_car.equivalent_rolling_coefficient(const, t, v) == pytest.approx(0.013)


def test_peak_efficiency_is_the_engine_minimum_bsfc():
    e = default_powertrain().engine
    w = np.linspace(e.idle_speed, e.max_speed, 200)
    tq = np.linspace(5.0, 160.0, 200)[None, :] * np.ones((200, 1))
    tq = np.minimum(tq, eng.wot_torque(w, e)[:, None])
    best = np.min(eng.bsfc(np.broadcast_to(w[:, None], tq.shape), tq, e))  # g/kWh
    assert fastsim_car.peak_efficiency(e) == pytest.approx(3.6e9 / (best * e.lower_heating_value), rel=2e-3)


NO_FASTSIM = importlib.util.find_spec("fastsim") is None


@pytest.mark.slow
@pytest.mark.skipif(NO_FASTSIM, reason="fastsim not installed (the bench extra)")
def test_fastsim_car_carries_our_data():
    import fastsim

    pt = default_powertrain()
    cyc = fastsim_car.cycle(fastsim, "udds")
    c = cyc.to_dict()
    t, v = c["time_seconds"], c["speed_meters_per_second"]
    rr = fastsim_car.equivalent_rolling_coefficient(pt.vehicle, t, v)
    veh = fastsim_car.vehicle(fastsim, pt, 900.0, 300.0, rr)
    d = veh.to_dict()
    assert d["mass_kilograms"] == 900.0
    assert d["pwr_aux_base_watts"] == 300.0
    fc = d["pt_type"]["Conv"]["fc"]
    assert fc["pwr_out_max_watts"] == pytest.approx(eng.max_power(pt.engine)[0])
    assert max(fc["eff_interp_from_pwr_out"]["data"]["values"]["data"]) == pytest.approx(
        fastsim_car.peak_efficiency(pt.engine)
    )
    sd = fastsim_car.run(fastsim, veh, cyc)
    st = sd.to_dict()["veh"]["state"]
    # FASTSim's rolling work is ours over the trace: m g fr(v) integrated along the distance
    assert st["energy_rr_joules"] == pytest.approx(900.0 * 9.80665 * rr * st["dist_meters"], rel=0.01)
    assert st["air_density_kilograms_per_cubic_meter"] == fastsim_car.FASTSIM_AIR_DENSITY
    assert fastsim_car.energies(sd)["accessory_work_j"] == pytest.approx(300.0 * 1369.0, rel=1e-3)
