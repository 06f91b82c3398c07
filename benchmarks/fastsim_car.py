"""This project's car built in FASTSim 3.x (PyPI ``fastsim``, NREL), shared by the benchmark scripts.

``bench_cycle.py`` times it, ``crosscheck_fastsim.py`` compares its fuel with ours. FASTSim is not a
dependency of cvpst-gym (``pip install -e '.[bench]'`` adds it); these helpers import nothing from
it: the caller passes the module in.

The car starts from FASTSim's ``2012_Ford_Fusion.yaml`` resource (its only conventional car beside
a minivan) and takes from ours (``/work/shared/notes/physics-fidelity.md``'s recipe, extended):

* the test mass, whole (FASTSim's glider/cargo/component masses cleared);
* drag: our frontal area, and a drag coefficient such that ρ·Cd·A is ours (FASTSim holds the air
  density at :data:`FASTSIM_AIR_DENSITY`, 1.2 kg/m³; ours is 1.225 kg/m³ at 15 °C, eq. 3-11);
* rolling: one constant coefficient (FASTSim has no speed term), by default the one that gives our
  speed-dependent model's rolling work over the cycle's trace (:func:`equivalent_rolling_coefficient`);
* wheel radius; the wheel-side inertia ``Id rf² + Iw`` spread over FASTSim's four wheels;
* the engine's peak power (:func:`cvpst_gym.physics.engine.max_power`) and the Fusion's
  efficiency-vs-power map scaled to our peak brake efficiency (:func:`peak_efficiency`);
* our fuel's heating value, so that FASTSim's fuel energy converts to the same kilograms;
* the accessory load: ``EngineParams.accessory_power`` as FASTSim's ``pwr_aux_base_watts``
  (FASTSim 2's ``aux_kw``), with ``alt_eff = 1`` because ours is already crankshaft power.

What stays FASTSim's (the Fusion's): the constant transmission efficiency 0.875, no idle fuel
(``pwr_idle_fuel_watts = 0``), no fuel cut (``dfco_enabled: false``), the engine always on.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from cvpst_gym.envs.metrics import GASOLINE_DENSITY
from cvpst_gym.physics import engine as eng
from cvpst_gym.physics import vehicle as vh
from cvpst_gym.powertrain import Powertrain

INSTALL_HINT = "pip install -e '.[bench]'  (or: pip install 'fastsim>=3.1')"
FASTSIM_AIR_DENSITY = 1.2
"""Air density FASTSim 3.1 uses (``SimParams.f2_const_air_density``, the default), kg/m³."""
BASE_RESOURCE = "2012_Ford_Fusion.yaml"


def import_fastsim() -> Any:
    """The ``fastsim`` module, or None if it is not installed."""
    try:
        import fastsim
    except ImportError:
        return None
    return fastsim


def peak_efficiency(engine: eng.EngineParams) -> float:
    """Our engine's best brake efficiency (power out / fuel power) between idle and redline."""
    w = np.linspace(engine.idle_speed, engine.max_speed, 126)
    frac = np.linspace(0.02, 1.0, 99)
    ww, ff = np.meshgrid(w, frac, indexing="ij")
    tq = ff * eng.wot_torque(ww, engine)
    fuel = eng.fuel_rate(ww, tq, None, engine)
    return float(np.max(ww * tq / (fuel * engine.lower_heating_value)))


def equivalent_rolling_coefficient(vehicle: vh.VehicleParams, time_s: np.ndarray, speed: np.ndarray) -> float:
    """The constant fr whose rolling work over the trace equals our model's: Σ fr(v)·v·Δt / Σ v·Δt.

    ``time_s``, ``speed`` (m/s) are the cycle's samples, linear in between (integrated on a 0.1 s
    grid). For ``rolling_model="constant"`` it is the constant.
    """
    time_s, speed = np.asarray(time_s, dtype=float), np.asarray(speed, dtype=float)
    t = np.arange(time_s[0], time_s[-1] + 1e-9, 0.1)
    v = np.interp(t, time_s, speed)
    return float(np.sum(vh.rolling_coefficient(v, vehicle) * v) / np.sum(v))


def vehicle(
    fsim: Any,
    powertrain: Powertrain,
    mass: float,
    accessory_power: float,
    rolling_coefficient: float,
    transmission_efficiency: float | None = None,
    idle_fuel_power: float | None = None,
) -> Any:
    """A FASTSim ``Vehicle``: the Fusion resource carrying our car's data (module docstring).

    Args:
        fsim: The ``fastsim`` module.
        powertrain: Our car.
        mass: Test mass, kg (ours: vehicle mass plus payload).
        accessory_power: Crankshaft power of the accessories, W.
        rolling_coefficient: FASTSim's constant ``wheel_rr_coef``.
        transmission_efficiency: Replaces the Fusion's 0.875 if given.
        idle_fuel_power: Replaces the Fusion's ``pwr_idle_fuel_watts`` (0) if given, W.
    """
    v, e = powertrain.vehicle, powertrain.engine
    d = fsim.Vehicle.from_resource(BASE_RESOURCE).to_dict()
    d["mass_kilograms"] = mass
    ch = d["chassis"]
    ch.update(
        drag_coef=v.drag_coefficient * v.density / FASTSIM_AIR_DENSITY,
        frontal_area_square_meters=v.frontal_area,
        wheel_rr_coef=rolling_coefficient,
        wheel_radius_meters=v.wheel_radius,
        wheel_inertia_kilogram_square_meters=v.wheel_side_inertia / ch["num_wheels"],
    )
    ch["glider_mass_kilograms"] = ch["cargo_mass_kilograms"] = ch["mass_kilograms"] = None  # mass is whole
    conv = d["pt_type"]["Conv"]
    fc = conv["fc"]
    fc["pwr_out_max_watts"] = eng.max_power(e)[0]
    values = fc["eff_interp_from_pwr_out"]["data"]["values"]
    scale = peak_efficiency(e) / max(values["data"])
    values["data"] = [x * scale for x in values["data"]]
    if idle_fuel_power is not None:
        fc["pwr_idle_fuel_watts"] = idle_fuel_power
    if transmission_efficiency is not None:
        conv["transmission"]["eff_interp"] = transmission_efficiency
    conv["fs"]["specific_energy_joules_per_kilogram"] = e.lower_heating_value
    conv["alt_eff"] = 1.0
    d["pwr_aux_base_watts"] = accessory_power
    return fsim.Vehicle.from_dict(d)


def cycle(fsim: Any, name: str) -> Any:
    """FASTSim's own trace of ``name`` (``"udds"``, ``"hwfet"``: its bundled 1 Hz resources)."""
    return fsim.Cycle.from_resource(f"{name}.csv")


def resampled(fsim: Any, cyc: Any, dt: float) -> Any:
    """``cyc`` on a ``dt`` grid (speeds linear between the samples), to run FASTSim with our step."""
    c = cyc.to_dict()
    t = np.asarray(c["time_seconds"], dtype=float)
    tt = np.round(np.arange(t[0], t[-1] + 1e-9, dt), 10)
    out = {k: c[k] for k in ("init_elev_meters", "grade_interp", "elev_interp")}
    out["time_seconds"] = tt.tolist()
    for k in ("speed_meters_per_second", "grade", "elev_meters", "pwr_max_chrg_watts", "temp_amb_air_kelvin"):
        out[k] = np.interp(tt, t, np.asarray(c[k], dtype=float)).tolist()
    out["pwr_solar_load_watts"] = np.interp(
        tt, t, np.asarray(c["pwr_solar_load_watts"], dtype=float)
    ).tolist()
    out["dist_meters"] = []
    return fsim.Cycle.from_dict(out)


def run(fsim: Any, veh: Any, cyc: Any) -> Any:
    """A finished ``SimDrive`` of ``veh`` on ``cyc``."""
    sd = fsim.SimDrive(veh, cyc)
    sd.run()
    return sd


def fuel_l_per_100km(sd: Any) -> float:
    """FASTSim's fuel economy of a finished run, L/100 km (at our gasoline density)."""
    veh = sd.to_dict()["veh"]
    conv = veh["pt_type"]["Conv"]
    fuel_kg = conv["fc"]["state"]["energy_fuel_joules"] / conv["fs"]["specific_energy_joules_per_kilogram"]
    return fuel_kg / GASOLINE_DENSITY / (veh["state"]["dist_meters"] / 1e5)


def energies(sd: Any) -> dict[str, float]:
    """Where a finished FASTSim run's energy went, J (fuel g, time s), in ``crosscheck_fastsim``'s keys.

    FASTSim's ``energy_brake_joules`` is not the brakes' work in 3.1 (it equals minus the positive
    tractive energy), so the brakes' work here is the negative part of the tractive power.
    """
    d = sd.to_dict()
    veh = d["veh"]
    conv = veh["pt_type"]["Conv"]
    fc, tr, st = conv["fc"], conv["transmission"], veh["state"]
    h, fh = veh["history"], fc["history"]
    t = np.asarray(h["time_seconds"])
    dt = np.diff(t, prepend=t[0])
    tractive = np.asarray(h["pwr_tractive_watts"])
    speed = np.asarray(h["speed_ach_meters_per_second"])
    fuel_g = np.asarray(fh["pwr_fuel_watts"]) * dt / conv["fs"]["specific_energy_joules_per_kilogram"] * 1e3
    moving = speed > 0.0
    propelling = moving & (np.asarray(fh["pwr_prop_watts"]) > 0.0)
    return {
        "road_work_j": st["energy_drag_joules"] + st["energy_rr_joules"],
        "brake_work_j": -float(np.sum(np.minimum(tractive, 0.0) * dt)),
        "engine_braking_j": 0.0,  # the engine never motors in FASTSim: pwr_out_req >= 0
        "driveline_loss_j": tr["state"]["energy_loss_joules"],
        "engine_work_j": fc["state"]["energy_prop_joules"],
        "accessory_work_j": fc["state"]["energy_aux_joules"],
        "fuel_energy_j": fc["state"]["energy_fuel_joules"],
        "fuel_standstill_g": float(np.sum(fuel_g[~moving])),
        "fuel_not_propelling_g": float(np.sum(fuel_g[moving & ~propelling])),
        "fuel_propelling_g": float(np.sum(fuel_g[propelling])),
        "standstill_s": float(np.sum(dt[~moving])),
    }
