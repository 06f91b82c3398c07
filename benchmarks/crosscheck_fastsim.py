"""UDDS and HWFET fuel of this car, ours beside FASTSim's (NREL's simulator), under the same conditions.

Ours is the ``cvpst evaluate --env cvpst_gym/Cycle-v0 --agents cycle-tracker --cycles udds,hwfet``
job: :func:`agents.evaluate.run_agent` on the env with ``wind_kmh=0`` and ``payload_kg`` (0 by
default). The mass, wind and accessory power are read back from the env's own parameters and the
same values go to FASTSim (``fastsim_car.vehicle``: the ``2012_Ford_Fusion.yaml`` resource with
this car's data; see that module for what is matched and what stays FASTSim's). FASTSim drives its
own bundled 1 Hz traces of the same cycles.

Besides the table, the script measures where the two differ (printed below it; docs/physics.md,
"Cross-check against FASTSim", explains them): the energy ledger of both runs over each cycle, and
the fuel when one thing is changed on one side at a time (our idle fuel floor removed, FASTSim
given our idle fuel, our driveline efficiency, our 0.1 s step, the previous study's rolling
coefficient 0.01).

    pip install -e '.[bench]'   # fastsim, only for the benchmarks
    .venv/bin/python benchmarks/crosscheck_fastsim.py [--markdown] [--payload-kg 0]
"""

from __future__ import annotations

import argparse
import sys
from typing import Any

import fastsim_car as fc
import numpy as np

from agents import evaluate as ev
from cvpst_gym.physics import engine as eng

ENV_ID = "cvpst_gym/Cycle-v0"
AGENT = "cycle-tracker"
CYCLES = ("udds", "hwfet")
STANDSTILL_KMH = 0.01
"""Below this speed our car counts as standing (the brake holds it at 0 on the cycles' stops)."""


def env_kwargs(cycle: str, payload_kg: float, powertrain: dict[str, Any] | None = None) -> dict[str, Any]:
    """The Cycle env's kwargs for the cross-check: no wind, the given payload."""
    kw: dict[str, Any] = {"cycle": cycle, "wind_kmh": 0.0, "payload_kg": payload_kg}
    if powertrain is not None:
        kw["powertrain"] = powertrain
    return kw


def conditions(params: Any) -> dict[str, float]:
    """Mass (kg), wind (m/s) and accessory power (W) of the env that ran ours, from its parameters."""
    pt = params.powertrain
    return {
        "mass": pt.vehicle.total_mass + params.payload,
        "wind": params.wind,
        "accessory_power": pt.engine.accessory_power,
    }


def ours_trace(kwargs: dict[str, Any]) -> tuple[Any, dict[str, np.ndarray]]:
    """One cycle-tracker episode with every ``info`` key recorded: the env's params and the trace."""
    import gymnasium as gym

    import cvpst_gym  # noqa: F401

    venv = gym.make_vec(ENV_ID, num_envs=1, vectorization_mode="vector_entry_point", **kwargs)
    params = venv.unwrapped.params
    agent = ev.make_agent(AGENT, None, params)
    obs, info = venv.reset(seed=0)
    rows = [info]
    done = False
    while not done:
        action, _ = agent.predict(obs, deterministic=True)
        obs, _, term, trunc, info = venv.step(action)
        rows.append(info)
        done = bool(term[0] or trunc[0])
    venv.close()
    keys = [k for k, v in rows[-1].items() if np.ndim(v) == 1]
    return params, {k: np.array([float(r[k][0]) for r in rows]) for k in keys}


def ours_energies(params: Any, tr: dict[str, np.ndarray], accessory_applied: bool) -> dict[str, float]:
    """Where our run's energy went over the cycle, J (fuel in g, time in s), from the env's ledger.

    ``engine_work_j`` is the positive engine work (the env's ``engine_efficiency`` metric times the
    fuel energy), ``engine_braking_j`` what the engine absorbed on overrun (positive minus the net
    ``engine_work_j`` of ``info``). The accessories' work is ``accessory_power`` × time if the step
    applies it (``accessory_applied``, measured by :func:`accessory_applied`), else 0.
    """
    moving = tr["speed_kmh"] > STANDSTILL_KMH
    propelling = moving & (tr["engine_power_kw"] > 0.0)
    fuel = np.diff(tr["fuel_g"], prepend=tr["fuel_g"][0])
    dt = np.diff(tr["time_s"], prepend=tr["time_s"][0])
    fuel_energy = tr["fuel_g"][-1] * 1e-3 * params.powertrain.engine.lower_heating_value
    positive = tr["engine_efficiency"][-1] * fuel_energy
    aux = params.powertrain.engine.accessory_power * (tr["time_s"][-1] - tr["time_s"][0])
    return {
        "road_work_j": tr["road_work_j"][-1],
        "brake_work_j": tr["brake_work_j"][-1],
        "engine_braking_j": positive - tr["engine_work_j"][-1],
        "driveline_loss_j": tr["transmission_loss_j"][-1] + tr["clutch_loss_j"][-1],
        "engine_work_j": positive,
        "accessory_work_j": aux if accessory_applied else 0.0,
        "fuel_energy_j": fuel_energy,
        "fuel_standstill_g": float(np.sum(fuel[~moving])),
        "fuel_not_propelling_g": float(np.sum(fuel[moving & ~propelling])),
        "fuel_propelling_g": float(np.sum(fuel[propelling])),
        "standstill_s": float(np.sum(dt[~moving])),
    }


def ours_fuel(kwargs: dict[str, Any]) -> float:
    """Our fuel, L/100 km: the ``cvpst evaluate`` job (:func:`agents.evaluate.run_agent`)."""
    _, summaries = ev.run_agent(ENV_ID, AGENT, None, 1, 0, kwargs)
    return float(summaries[0]["fuel_l_per_100km"])


def accessory_applied(cycle: str, payload_kg: float) -> bool:
    """Whether our compiled step reads ``EngineParams.accessory_power``: the fuel with 0 W differs."""
    no_aux = {"transmission": "cvpst", "launch": "clutch", "engine": {"accessory_power": 0.0}}
    return ours_fuel(env_kwargs(cycle, payload_kg)) != ours_fuel(env_kwargs(cycle, payload_kg, no_aux))


def ours(
    cycle: str, payload_kg: float, powertrain: dict[str, Any] | None = None, accessory: bool = False
) -> dict[str, Any]:
    """Our fuel (the evaluate job), conditions and energy ledger on ``cycle``."""
    kwargs = env_kwargs(cycle, payload_kg, powertrain)
    fuel = ours_fuel(kwargs)
    params, tr = ours_trace(kwargs)
    if not np.isclose(tr["fuel_l_per_100km"][-1], fuel, rtol=1e-12):  # the ledger is of the same run
        raise RuntimeError(f"the recorded episode gives {tr['fuel_l_per_100km'][-1]}, evaluate {fuel}")
    return {
        "fuel": fuel,
        "conditions": conditions(params),
        "energies": ours_energies(params, tr, accessory),
        "accessory_applied": accessory,
        "params": params,
        "distance_m": tr["distance_m"][-1],
    }


def theirs(fsim: Any, o: dict[str, Any], cycle: str, **changes: Any) -> dict[str, Any]:
    """FASTSim's fuel and ledger on ``cycle`` for the car and conditions of our run ``o``."""
    pt, cond = o["params"].powertrain, o["conditions"]
    cyc = fc.cycle(fsim, cycle)
    c = cyc.to_dict()
    rr = changes.pop("rolling_coefficient", None)
    if rr is None:
        t, v = np.asarray(c["time_seconds"]), np.asarray(c["speed_meters_per_second"])
        rr = fc.equivalent_rolling_coefficient(pt.vehicle, t, v)
    dt = changes.pop("dt", None)
    aux = changes.pop("accessory_power", cond["accessory_power"] if o["accessory_applied"] else 0.0)
    veh = fc.vehicle(fsim, pt, cond["mass"], aux, rr, **changes)
    sd = fc.run(fsim, veh, cyc if dt is None else fc.resampled(fsim, cyc, dt))
    return {"fuel": fc.fuel_l_per_100km(sd), "energies": fc.energies(sd), "rolling_coefficient": rr}


def table(rows: list[list[str]], markdown: bool) -> str:
    """Rows (the first the header) as a Markdown or a plain aligned table."""
    if markdown:
        lines = ["| " + " | ".join(r) + " |" for r in rows]
        lines.insert(1, "|" + "|".join("---" if i == 0 else "---:" for i in range(len(rows[0]))) + "|")
        return "\n".join(lines)
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    return "\n".join(
        "  ".join(
            c.ljust(w) if i == 0 else c.rjust(w) for i, (c, w) in enumerate(zip(r, widths, strict=True))
        )
        for r in rows
    )


LEDGER = (
    ("road_work_j", "road load work (rolling + drag), MJ", 1e-6),
    ("brake_work_j", "friction brakes, MJ", 1e-6),
    ("engine_braking_j", "engine braking on overrun, MJ", 1e-6),
    ("driveline_loss_j", "driveline loss (transmission + clutch), MJ", 1e-6),
    ("engine_work_j", "engine work into the driveline (positive), MJ", 1e-6),
    ("accessory_work_j", "accessory work, MJ", 1e-6),
    ("fuel_energy_j", "fuel energy, MJ", 1e-6),
    ("fuel_standstill_g", "fuel standing still, g", 1.0),
    ("fuel_not_propelling_g", "fuel moving, engine power <= 0, g", 1.0),
    ("fuel_propelling_g", "fuel moving, engine power > 0, g", 1.0),
    ("standstill_s", "time standing still, s", 1.0),
)


def conditions_table(fsim: Any, o: dict[str, Any], f: dict[str, Any], markdown: bool) -> str:
    """What each side ran with: mass, wind, accessories, road load, engine, driveline, step."""
    params, cond = o["udds"]["params"], o["udds"]["conditions"]
    v, e = params.powertrain.vehicle, params.powertrain.engine
    applied = o["udds"]["accessory_applied"]
    peak, p_max = fc.peak_efficiency(e), eng.max_power(e)[0] / 1e3
    rr = " / ".join(f"{f[c]['rolling_coefficient']:.5f}" for c in CYCLES)
    aux_ours = "read by the step" if applied else "NOT yet read by the step: same fuel with 0 W"
    aux_theirs = cond["accessory_power"] if applied else 0.0
    cd_theirs = v.drag_coefficient * v.density / fc.FASTSIM_AIR_DENSITY
    return table([
        ["condition", "ours", "FASTSim"],
        ["test mass, kg", f"{cond['mass']:.0f} (vehicle {v.total_mass:.0f} + payload {params.payload:.0f})",
         f"{cond['mass']:.0f}"],
        ["wind, km/h", f"{cond['wind'] * 3.6:.0f}", "none (no wind model)"],
        ["accessory power, W", f"{cond['accessory_power']:.0f} (EngineParams.accessory_power; {aux_ours})",
         f"{aux_theirs:.0f} (pwr_aux_base_watts, alt_eff 1: what ours applies)"],
        ["rolling coefficient", f"{v.rolling_model}: 0.01 (1 + v / 160 km/h)",
         f"constant {rr} (same work, UDDS / HWFET)"],
        ["air density × Cd × A", f"{v.density:.3f} × {v.drag_coefficient:.3f} × {v.frontal_area:.3f}",
         f"{fc.FASTSIM_AIR_DENSITY:.3f} × {cd_theirs:.3f} × {v.frontal_area:.3f}"],
        ["engine", f"Willans map, {p_max:.1f} kW, best {peak:.4f}",
         f"Fusion η(P) scaled, {p_max:.1f} kW, best {peak:.4f}"],
        ["idle / overrun fuel", f"{e.idle_fuel_rate * 1e3:.2f} g/s floor at idle; cut on overrun",
         "no floor (pwr_idle_fuel 0); no cut"],
        ["driveline", "CVPST + final drive (modelled losses)", "constant 0.875 (the Fusion's)"],
        ["time step, s", f"{params.dt:g}", "1 (its 1 Hz traces)"],
        ["FASTSim version", "", fsim.__version__],
    ], markdown)  # fmt: skip


def fuel_table(o: dict[str, Any], f: dict[str, Any], markdown: bool) -> str:
    """The headline: fuel on each cycle, ours, FASTSim's, and their ratio."""
    rows = [["cycle", "ours", "FASTSim", "ours / FASTSim"]]
    for c in CYCLES:
        rows.append(
            [c.upper(), f"{o[c]['fuel']:.2f}", f"{f[c]['fuel']:.2f}", f"{o[c]['fuel'] / f[c]['fuel']:.3f}"]
        )
    return table(rows, markdown)


def ledger_table(o: dict[str, Any], f: dict[str, Any], lhv: float, markdown: bool) -> str:
    """Both runs' energy ledgers side by side, with the driveline and engine efficiencies."""
    runs = [d[c]["energies"] for c in CYCLES for d in (o, f)]
    rows = [["quantity"] + [f"{c.upper()} {side}" for c in CYCLES for side in ("ours", "FASTSim")]]
    rows += [[label] + [f"{en[k] * scale:.2f}" for en in runs] for k, label, scale in LEDGER]
    ratios = {
        "driveline efficiency, 1 − loss / engine work": lambda en: (
            1 - en["driveline_loss_j"] / en["engine_work_j"]
        ),
        "engine efficiency, (work + accessories) / fuel": lambda en: (
            (en["engine_work_j"] + en["accessory_work_j"]) / en["fuel_energy_j"]
        ),
        "engine efficiency while propelling, work / that fuel": lambda en: (
            en["engine_work_j"] / (en["fuel_propelling_g"] * 1e-3 * lhv)
        ),
    }
    rows += [[label] + [f"{fn(en):.3f}" for en in runs] for label, fn in ratios.items()]
    return table(rows, markdown)


def changes_table(fsim: Any, o: dict[str, Any], f: dict[str, Any], payload_kg: float, markdown: bool) -> str:
    """The fuel when one thing changes on one side, to measure each difference's share."""
    e = o["udds"]["params"].powertrain.engine
    applied = o["udds"]["accessory_applied"]

    def row(label: str, runs: dict[str, dict[str, Any]]) -> list[str]:
        standing = runs["udds"]["energies"]["fuel_standstill_g"]
        return [label, *(f"{runs[c]['fuel']:.2f}" for c in CYCLES), f"{standing:.1f}"]

    def fastsim_with(**changes: Any) -> dict[str, dict[str, Any]]:
        per_cycle = {c: {k: v[c] if isinstance(v, dict) else v for k, v in changes.items()} for c in CYCLES}
        return {c: theirs(fsim, o[c], c, **per_cycle[c]) for c in CYCLES}

    no_load = {}
    for c in CYCLES:
        en = o[c]["energies"]
        burnt_g = en["fuel_energy_j"] / e.lower_heating_value * 1e3
        kept = 1 - (en["fuel_standstill_g"] + en["fuel_not_propelling_g"]) / burnt_g
        no_load[c] = {"fuel": o[c]["fuel"] * kept, "energies": {**en, "fuel_standstill_g": 0.0}}
    idle_w = e.idle_fuel_rate * e.lower_heating_value
    etas = {c: 1 - o[c]["energies"]["driveline_loss_j"] / o[c]["energies"]["engine_work_j"] for c in CYCLES}
    no_idle = {"transmission": "cvpst", "launch": "clutch", "engine": {"idle_fuel_rate": 0.0}}
    rows = [
        ["change", *(c.upper() for c in CYCLES), "UDDS fuel standing still, g"],
        row("ours, as in the table", o),
        row("ours, idle fuel floor 0 (FASTSim has none)", {c: ours(c, payload_kg, no_idle, applied)
                                                           for c in CYCLES}),
        row("ours, less the fuel burnt at no load (ledger above)", no_load),
        row("FASTSim, as in the table", f),
        row(f"FASTSim, idle fuel {idle_w / 1e3:.2f} kW (ours' floor)", fastsim_with(idle_fuel_power=idle_w)),
        row("FASTSim, driveline efficiency ours (each cycle's)", fastsim_with(transmission_efficiency=etas)),
        row("FASTSim, 0.1 s steps (trace resampled)", fastsim_with(dt=0.1)),
        row("FASTSim, rolling coefficient 0.01 (previous study)", fastsim_with(rolling_coefficient=0.01)),
    ]  # fmt: skip
    if not applied:
        aux = o["udds"]["conditions"]["accessory_power"]
        label = f"FASTSim, accessories {aux:.0f} W (ours' setting, not yet applied by ours)"
        rows.append(row(label, fastsim_with(accessory_power=aux)))
    return table(rows, markdown)


def report(fsim: Any, payload_kg: float, markdown: bool) -> str:
    """Every table of the cross-check, as text."""
    applied = accessory_applied("udds", payload_kg)
    o = {c: ours(c, payload_kg, accessory=applied) for c in CYCLES}
    f = {c: theirs(fsim, o[c], c) for c in CYCLES}
    lhv = o["udds"]["params"].powertrain.engine.lower_heating_value
    return "\n".join([
        f"Cross-check: {AGENT} on {ENV_ID} against FASTSim's conventional car with this car's data", "",
        conditions_table(fsim, o, f, markdown), "",
        "Fuel, L/100 km:", "", fuel_table(o, f, markdown), "",
        "Where the energy went over each cycle:", "", ledger_table(o, f, lhv, markdown), "",
        "One change at a time (fuel, L/100 km):", "", changes_table(fsim, o, f, payload_kg, markdown),
    ])  # fmt: skip


def main() -> int:
    """Print the cross-check; exit 1 with the install hint if fastsim is missing."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--markdown", action="store_true", help="print Markdown tables")
    ap.add_argument("--payload-kg", type=float, default=0.0, help="payload on both sides, kg (EPA: 136)")
    args = ap.parse_args()
    fsim = fc.import_fastsim()
    if fsim is None:
        print(f"FASTSim not installed: {fc.INSTALL_HINT}", file=sys.stderr)
        return 1
    print(report(fsim, args.payload_kg, args.markdown))
    return 0


if __name__ == "__main__":
    sys.exit(main())
