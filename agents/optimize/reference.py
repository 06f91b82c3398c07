"""The shipped optima as a reference: the ``optimal`` agent and every agent's fraction of the optimum.

``cvpst optimize`` writes one folder per task (and per drive cycle) into :data:`OPTIMA_DIR`:
``accel``, ``ecoaccel`` (with the fuel-vs-time front) and ``cycle_<name>``. From them:

* :class:`OptimalAgent` replays the optimum's sequence. It is defined on the episode that was
  optimised — the nominal episode of the registered task, or one whole cycle — and nowhere else:
  asked for another episode (randomised starts, other keywords) it raises ``ValueError`` rather
  than invent an action;
* :func:`fraction_of_optimum` scores one episode's metrics against the optimum:

  - Accel: optimum time / agent time;
  - EcoAccel: the front's fuel at the agent's own time / agent fuel (the front joins the Accel
    optimum, the fastest point, to the EcoAccel optimum of each budget, linear in between; an
    agent slower than the front's last point is compared with that point's fuel);
  - Cycle-v0: optimum fuel / agent fuel on the same cycle.

  1.0 is the optimum; an agent that misses the target, or an episode the optimum does not cover
  (randomised starts), has none (None, shown as —).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from agents.optimize import result as res
from agents.optimize.replay import SequenceAgent

OPTIMA_DIR = Path(__file__).resolve().parent.parent / "optima"
"""Where the shipped optima live (``agents/optima/<name>/optimum.json``)."""
FOLDERS = {"accel": "accel", "eco_accel": "ecoaccel"}
"""Task → folder name (Cycle-v0: ``cycle_<cycle>``)."""


def folder_name(task: str, cycle: str | None = None) -> str:
    """The optimum's folder for a task (and cycle)."""
    if task == "cycle":
        if cycle is None:
            raise ValueError("a Cycle-v0 optimum needs its cycle")
        return f"cycle_{cycle}"
    return FOLDERS[task]


def load(
    task: str, cycle: str | None = None, root: Path = OPTIMA_DIR
) -> tuple[dict[str, Any], np.ndarray] | None:
    """The shipped optimum of a task (and cycle) and its sequence; None if none is shipped."""
    path = root / folder_name(task, cycle) / "optimum.json"
    return res.read(path) if path.is_file() else None


def load_front(root: Path = OPTIMA_DIR) -> list[tuple[float, float]] | None:
    """The EcoAccel front as ``(time s, fuel g)`` points sorted by time, the Accel optimum first."""
    eco = root / FOLDERS["eco_accel"] / "front.json"
    if not eco.is_file():
        return None
    pts = [(p["time_s"], p["fuel_g"]) for p in json.loads(eco.read_text()) if p["time_s"] is not None]
    accel = load("accel", root=root)
    if accel is not None:
        m = accel[0]["metrics"]
        pts.append((m["time_to_target_s"], m["fuel_g"]))
    pts.sort()
    return pts


def front_fuel(front: list[tuple[float, float]], time_s: float) -> float | None:
    """The front's fuel at ``time_s``: linear in between, the last point's beyond, None before the first."""
    t = np.array([p[0] for p in front])
    f = np.array([p[1] for p in front])
    # The least fuel at or before a time: the front is the running minimum of the points.
    f = np.minimum.accumulate(f)
    if not math.isfinite(time_s) or time_s < t[0] - 1e-9:
        return None
    return float(np.interp(time_s, t, f))


def fingerprint(params: Any) -> tuple[Any, ...]:
    """What fixes an env's nominal episode: the kernel's inputs and the start conditions."""
    k = params.kernel
    arrays = tuple(
        np.ascontiguousarray(a).tobytes() for a in (k.powertrain, k.env, k.times, k.speeds, k.lengths)
    )
    task = params.task
    start = tuple(getattr(task, f, None) for f in ("initial_speed", "target_speed", "time_limit"))
    return (*arrays, params.payload, params.wind, params.randomize, task.name, *start)


def episode_of(params: Any) -> tuple[str, str | None]:
    """``(task, cycle)`` of the episode an env's parameters describe (cycle None off Cycle-v0)."""
    task = params.task
    if task.name == "cycle":
        chosen = {task.names[i] for i in task.choices}
        whole = task.window is None and not task.random_offset
        return "cycle", (chosen.pop() if len(chosen) == 1 and whole else None)
    return str(task.name), None


def fraction_of_optimum(
    task: str, metrics: dict[str, float], cycle: str | None = None, root: Path = OPTIMA_DIR
) -> float | None:
    """The module docstring's fraction for one nominal episode's metrics; None where undefined."""
    if task == "accel":
        opt = load("accel", root=root)
        t = metrics.get("time_to_target_s", float("nan"))
        if opt is None or not (math.isfinite(t) and t > 0):
            return None
        return float(opt[0]["replayed"]) / t
    fuel = metrics.get("fuel_g", float("nan"))
    if not (math.isfinite(fuel) and fuel > 0):
        return None
    if task == "eco_accel":
        front = load_front(root)
        t = metrics.get("time_to_target_s", float("nan"))
        if front is None or metrics.get("success", 0.0) < 1.0:
            return None
        ref = front_fuel(front, t)
        return None if ref is None else ref / fuel
    opt = load("cycle", cycle, root=root)
    return None if opt is None else float(opt[0]["replayed"]) / fuel


class OptimalAgent(SequenceAgent):
    """The shipped optimum's sequence, for the episode it was optimised on (module docstring).

    Args:
        params: The env's parameters (:class:`cvpst_gym.envs.params.EnvParams`).
        root: Folder of the optima (default :data:`OPTIMA_DIR`).
    """

    name = "optimal"

    def __init__(self, params: Any, root: Path = OPTIMA_DIR) -> None:
        """Load the optimum of the env's task; ValueError if none covers this env's episode."""
        task, cycle = episode_of(params)
        if task == "cycle" and cycle is None:
            raise ValueError("optimal replays one whole cycle: run it on Cycle-v0 with a single cycle")
        found = load(task, cycle, root)
        if found is None:
            where = root / folder_name(task, cycle)
            raise ValueError(f"optimal needs an optimum for {task}{' ' + cycle if cycle else ''}: "
                             f"run cvpst optimize --out {where}")  # fmt: skip
        self.optimum, actions = found
        from cvpst_gym.envs.params import make_params

        spec = {"accel": "accel", "eco_accel": "eco_accel", "cycle": "cycle"}[task]
        optimised = make_params(task=spec, **self.optimum.get("env_kwargs", {}))
        if fingerprint(optimised) != fingerprint(params):
            kw = self.optimum.get("env_kwargs", {})
            raise ValueError(
                f"optimal is undefined on this episode: the optimum in {root / folder_name(task, cycle)} "
                f"is for the nominal episode of {self.optimum['env_id']} with {kw}, and this env "
                "differs (other keywords or randomised starts)"
            )
        super().__init__(params, actions)
