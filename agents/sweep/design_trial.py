"""One design trial: design a CVPST, build its car, drive it under one controller.

:func:`run_design_trial` takes a trial config of :func:`agents.sweep.config.design_trials`
(``design``, ``controller``, ``tasks``, ``optimal``) and returns its record:

1. The design inputs (the YAML's units: km/h for ``max_speed_kmh``) go through
   :class:`cvpst_gym.design.DesignInput` and :func:`cvpst_gym.design.design_cvpst`, with the car's
   wheel radius and redline. The design ``thesis`` is the simulated car itself (``cvpst.yml``: the
   thesis's overdrive redesign rg 0.19, rcg 0.71, step-up 1.55/0.46, as the thesis prints it).
2. The design becomes the env's ``powertrain`` keyword: rg, rcg, the variator span, the step-up
   ratios, the belt torque capacity (``belt_torque``; the car's 150 N·m if not given) and the
   final drive. The env's own parameter rules check the car again (step-up continuity, the
   efficiency map over the span).
3. The controller drives each task's nominal episode: a reach-speed baseline on Accel-v0 and
   EcoAccel-v0 with the cycle tracker on the cycles; or ``optimal``, cross-entropy shooting
   (:func:`agents.optimize.shooting.optimize_reach`) and the cycle DP
   (:func:`agents.optimize.cycle_dp.optimize_cycle`), each replayed in the env.

A ``ValueError`` of steps 1–2 (the design procedure's rules, or the car's) makes the trial
``"rejected"`` with the message as its ``reason``; nothing else is run. A design that passes the
rules but cannot do a run (its belt slips longer than the env allows, so the car never reaches
100 km/h) is ``"ok"`` with that time null and a line in ``notes`` saying why. The record's metrics are
the 0–100 km/h time, the EcoAccel fuel and time, the UDDS and HWFET fuel (g and L/100 km), the
largest belt torque and belt power share over all runs, constraint violations, and the design's
warnings (the procedure's messages).
"""

from __future__ import annotations

import math
import os
import time
from typing import Any

import numpy as np

from agents.sweep.config import TASKS

__all__ = ["design_powertrain", "run_design_trial"]

ENV_OF = {
    "accel": ("cvpst_gym/Accel-v0", {}),
    "ecoaccel": ("cvpst_gym/EcoAccel-v0", {}),
    "udds": ("cvpst_gym/Cycle-v0", {"cycle": "udds"}),
    "hwfet": ("cvpst_gym/Cycle-v0", {"cycle": "hwfet"}),
}
"""The env id and keywords of each task of :data:`agents.sweep.config.TASKS`."""
CYCLE_CONTROLLER = "cycle-tracker"
"""Who drives the cycles when the trial's controller is a reach-speed baseline."""


def design_powertrain(design: dict[str, Any]) -> tuple[dict[str, Any], dict[str, Any] | None]:
    """The env's ``powertrain`` keyword for a design, and the design's outputs (None: the thesis car).

    Raises:
        ValueError: if the design procedure refuses the inputs, naming the field and the rule.
    """
    from cvpst_gym.design import DesignInput, design_cvpst
    from cvpst_gym.envs.params import default_powertrain
    from cvpst_gym.units import kmh_to_ms

    inputs = {k: v for k, v in design.items() if k != "name"}
    if design.get("name") == "thesis" and not inputs:
        return {}, None
    car = default_powertrain()
    kw: dict[str, Any] = {
        "wheel_radius": car.vehicle.wheel_radius,
        "engine_max_speed": car.engine.max_speed,
        "final_drive": car.vehicle.final_drive_ratio,
    }
    for key, value in inputs.items():
        if key == "max_speed_kmh":
            kw["max_speed"] = kmh_to_ms(value)
        else:
            kw[key] = value
    res = design_cvpst(DesignInput(**kw))
    belt = inputs.get("belt_torque")
    cvpst = {
        "rg": res.rg,
        "rcg": res.rcg,
        "rc_max": res.rc_max,
        "rc_min": res.rc_min,
        "step_up_ratios": [res.rst1, res.rst2],
        "belt_torque_capacity": car.cvpst.belt_torque_capacity if belt is None else belt,
    }
    powertrain = {"cvpst": cvpst, "vehicle": {"final_drive_ratio": kw["final_drive"]}}
    out = {
        k: getattr(res, k)
        for k in ("rg", "rcg", "rcm", "c0", "rt_max", "rt_min", "rth", "rst1", "rst2", "rto_max", "rto_min",
                  "belt_power_share_rc_max", "belt_power_share_rc_min", "belt_torque_rc_min", "case")
    }  # fmt: skip
    out["remedy"] = res.remedy
    out["warnings"] = list(res.messages)
    return powertrain, out


def _car_summary(powertrain: dict[str, Any]) -> dict[str, Any]:
    """The car the env builds from ``powertrain`` (validated by its own rules): its ratios and belt."""
    from cvpst_gym.envs.params import make_params
    from cvpst_gym.physics.cvpst import belt_power_share, cvpst_ratio

    pt = make_params(powertrain=powertrain or None).powertrain
    c = pt.cvpst
    return {
        "rg": c.rg,
        "rcg": c.rcg,
        "rc_max": c.rc_max,
        "rc_min": c.rc_min,
        "rst1": c.step_up_ratios[0],
        "rst2": c.step_up_ratios[1],
        "rt_max": float(cvpst_ratio(c.rc_max, c.rg, c.rcg)),
        "rt_min": float(cvpst_ratio(c.rc_min, c.rg, c.rcg)),
        "belt_power_share_rc_max": float(belt_power_share(c.rc_max, c.rg, c.rcg)),
        "belt_power_share_rc_min": float(belt_power_share(c.rc_min, c.rg, c.rcg)),
        "belt_torque_capacity_nm": c.belt_torque_capacity,
        "final_drive": pt.vehicle.final_drive_ratio,
    }


def _baseline_run(task: str, controller: str, powertrain: dict[str, Any]) -> tuple[dict[str, float], dict]:
    from agents.load import make_agent
    from agents.runner import run_episodes

    env_id, kw = ENV_OF[task]
    name = CYCLE_CONTROLLER if task in ("udds", "hwfet") else controller
    [rec] = run_episodes(env_id, lambda p: make_agent(name, None, p), 1, 0, {**kw, "powertrain": powertrain})
    return rec.summary(), rec.trace()


def _optimal_run(
    task: str, powertrain: dict[str, Any], opts: dict[str, Any]
) -> tuple[dict[str, float], dict]:
    from agents.optimize.replay import replay

    env_id, kw = ENV_OF[task]
    kwargs = {**kw, "powertrain": powertrain}
    if task in ("udds", "hwfet"):
        from agents.optimize.cycle_dp import optimize_cycle

        res = optimize_cycle(
            kw["cycle"], env_kwargs={"powertrain": powertrain}, n_ratio=opts["dp_ratio_points"]
        )
        actions = np.asarray(res["actions"], dtype=np.float32)
    else:
        from agents.optimize.shooting import optimize_reach

        actions = optimize_reach(
            env_id, env_kwargs=kwargs, effort=opts["effort"], population=opts["population"]
        ).actions
    return replay(env_id, actions, kwargs)


def _finite(x: Any) -> float:
    v = float(x)
    return v if math.isfinite(v) else float("nan")


def _task_metrics(task: str, s: dict[str, float], tr: dict[str, np.ndarray]) -> dict[str, float]:
    belt = np.abs(tr["belt_torque_nm"])
    share = tr["belt_power_share"][tr["engine_power_kw"] > 0]
    out = {
        f"{task}_violation_steps": _finite(s["violation_steps"]),
        f"{task}_overspeed_steps": float(np.count_nonzero(tr["constraint_overspeed"][1:] > 0)),
        f"{task}_belt_slip_steps": float(np.count_nonzero(tr["belt_slip"][1:] > 0)),
        f"{task}_max_belt_torque_nm": _finite(np.nanmax(belt)) if belt.size else float("nan"),
        f"{task}_max_belt_power_share": _finite(np.nanmax(share)) if share.size else float("nan"),
        f"{task}_fuel_g": _finite(s["fuel_g"]),
    }
    if task in ("accel", "ecoaccel"):
        out[f"{task}_time_s"] = _finite(s["time_to_target_s"])
    else:
        out[f"{task}_l_per_100km"] = _finite(s["fuel_l_per_100km"])
        out[f"{task}_time_in_band"] = _finite(s["time_in_band"])
    return out


def run_design_trial(config: dict[str, Any]) -> dict[str, Any]:
    """The record of one design trial (module docstring): ``status``, ``reason``, metrics, design."""
    t0 = time.perf_counter()
    design, controller = config["design"], config["controller"]
    record: dict[str, Any] = {
        "name": design.get("name"),
        "controller": controller,
        "cycle_controller": "optimal (DP)" if controller == "optimal" else CYCLE_CONTROLLER,
        "pid": os.getpid(),
    }
    try:
        powertrain, designed = design_powertrain(design)
        car = _car_summary(powertrain)
    except ValueError as exc:
        record.update(status="rejected", reason=str(exc), trial_time_s=time.perf_counter() - t0)
        return record
    record["design"] = designed
    record["car"] = car
    record["warnings"] = designed["warnings"] if designed else []
    record["powertrain"] = powertrain
    metrics: dict[str, float] = {}
    for task in config.get("tasks", TASKS):
        if controller == "optimal":
            s, tr = _optimal_run(task, powertrain, config["optimal"])
        else:
            s, tr = _baseline_run(task, controller, powertrain)
        metrics.update(_task_metrics(task, s, tr))
    for what in ("max_belt_torque_nm", "max_belt_power_share"):
        vals = [v for k, v in metrics.items() if k.endswith(what) and math.isfinite(v)]
        metrics[what] = max(vals) if vals else float("nan")
    metrics["violation_steps"] = float(sum(v for k, v in metrics.items() if k.endswith("_violation_steps")))
    notes = [
        f"{task}: 100 km/h not reached ({metrics[f'{task}_belt_slip_steps']:.0f} steps of belt slip, "
        f"{metrics[f'{task}_overspeed_steps']:.0f} of overspeed)"
        for task in ("accel", "ecoaccel")
        if f"{task}_time_s" in metrics and not math.isfinite(metrics[f"{task}_time_s"])
    ]
    record.update(
        status="ok", reason=None, metrics=metrics, notes=notes, trial_time_s=time.perf_counter() - t0
    )
    return record
