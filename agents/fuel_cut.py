"""Where an agent's engine misses the overrun fuel cut on a drive cycle: ``python -m agents.fuel_cut``.

``cvpst evaluate``'s where-the-fuel-goes table gives the share of closed-throttle steps on a
moving car that got the fuel cut (:func:`agents.metrics.fuel_by_phase`). This splits those steps
by the car's speed, and says for each band how often the cut came, how often the step-up gearbox
was in its first gear, the median variator ratio and the fuel burnt. The cut needs the engine
above 1.02 × idle speed with the clutch locked (:func:`cvpst_gym.physics.engine.fuel_rate_k`): as
the car slows, only a larger total ratio (the variator towards ``rc_max``, then the first step-up
gear) keeps the input shaft above the clutch's speed; below it the clutch slips, the engine idles
and burns its idle fuel.

    python -m agents.fuel_cut --agents optimal,es:agents/models/es_cycle.zip --cycle udds

Each agent drives the whole cycle once (registered car and road), as in ``cvpst evaluate``.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

import numpy as np

from agents.load import agent_labels, load_models, parse_agents
from agents.metrics import closed_throttle_steps
from agents.runner import run_agent

ENV_ID = "cvpst_gym/Cycle-v0"
DEFAULT_EDGES = (10.0, 25.0)
"""Speed band edges, km/h: below 10 (the clutch opens in any ratio), 10–25, above 25."""


def band_bounds(edges: Sequence[float]) -> tuple[float, ...]:
    """``(0, *edges, inf)``, the bands' bounds in km/h; refuses edges that are not increasing and > 0."""
    bounds = (0.0, *(float(e) for e in edges), float("inf"))
    if any(not b > a for a, b in zip(bounds[:-1], bounds[1:], strict=True)):
        raise ValueError(f"edges must be increasing speeds > 0 km/h, got edges={list(edges)}")
    return bounds


def closed_throttle_by_speed(
    tr: dict[str, np.ndarray], edges: Sequence[float] = DEFAULT_EDGES
) -> list[dict[str, float]]:
    """The closed-throttle steps on a moving car of one episode, by the car's speed (module docstring).

    A step is row ``k`` of the trace against row ``k − 1`` (row 0 is the reset), closed and moving
    at its end as in :func:`agents.metrics.fuel_by_phase`, so the bands' steps add up to the steps
    whose cut share that gives. One row per band ``[lo, hi)`` of ``(0, *edges, inf)``: ``lo_kmh``,
    ``hi_kmh``, ``steps``, ``cut`` (share that burnt nothing), ``first_gear`` (share in the first
    step-up gear), ``variator_ratio`` (median) and ``fuel_g``; the shares and the median are NaN for
    a band without steps.
    """
    bounds = band_bounds(edges)
    fuel = np.diff(tr["fuel_g"])
    speed = tr["speed_kmh"][1:]
    closed = closed_throttle_steps(tr)
    gear = tr["step_up_gear"][1:]
    rc = tr["variator_ratio"][1:]
    rows = []
    for lo, hi in zip(bounds[:-1], bounds[1:], strict=True):
        m = closed & (speed >= lo) & (speed < hi)  # closed: speed > 0, so the first band is (0, hi)
        n = int(m.sum())
        rows.append(
            {
                "lo_kmh": lo,
                "hi_kmh": hi,
                "steps": n,
                "cut": float(np.mean(fuel[m] <= 0.0)) if n else float("nan"),
                "first_gear": float(np.mean(gear[m] == 0)) if n else float("nan"),
                "variator_ratio": float(np.median(rc[m])) if n else float("nan"),
                "fuel_g": float(fuel[m].sum()),
            }
        )
    return rows


def format_table(label_rows: dict[str, list[dict[str, float]]], cycle: str) -> str:
    """A Markdown table: one line per agent and speed band."""
    head = (
        f"Closed-throttle steps on a moving car, {cycle}, by speed\n\n"
        "| agent | speed (km/h) | steps | with fuel cut (%) | in first step-up gear (%) "
        "| median variator ratio | fuel (g) |\n|---|---|---|---|---|---|---|"
    )
    lines = [head]
    for label, rows in label_rows.items():
        for r in rows:
            band = f"≥ {r['lo_kmh']:g}" if r["hi_kmh"] == float("inf") else f"{r['lo_kmh']:g}–{r['hi_kmh']:g}"
            pct = ["—" if np.isnan(r[k]) else f"{100 * r[k]:.0f}" for k in ("cut", "first_gear")]
            rc = "—" if np.isnan(r["variator_ratio"]) else f"{r['variator_ratio']:.2f}"
            lines.append(
                f"| {label} | {band} | {r['steps']} | {pct[0]} | {pct[1]} | {rc} | {r['fuel_g']:.1f} |"
            )
    return "\n".join(lines)


def fuel_cut_table(agents: str, cycle: str, edges: Sequence[float] = DEFAULT_EDGES) -> str:
    """Drive ``cycle`` once with every agent of ``agents`` and return :func:`format_table`'s table.

    Every input is checked before any episode runs.
    """
    from cvpst_gym.cycles import CYCLES

    if cycle not in CYCLES:
        raise ValueError(f"--cycle must be one of {list(CYCLES)}, got --cycle={cycle!r}")
    try:
        band_bounds(edges)
    except ValueError:
        raise ValueError(f"--edges must be increasing speeds > 0 km/h, got --edges={list(edges)}") from None
    parsed = parse_agents(agents)
    loaded = load_models(ENV_ID, parsed)
    out = {}
    for label, (agent, arg) in zip(agent_labels(parsed), parsed, strict=True):
        recs, _ = run_agent(ENV_ID, agent, arg, 1, 0, {"cycle": cycle}, loaded)
        out[label] = closed_throttle_by_speed(recs[0].trace(), edges)
    return format_table(out, cycle)


def main(argv: list[str] | None = None) -> int:
    """``python -m agents.fuel_cut``: print the table; bad input exits 2 with one line."""
    p = argparse.ArgumentParser(prog="python -m agents.fuel_cut", description=__doc__.splitlines()[0])
    p.add_argument("--agents", required=True, help="as cvpst evaluate's (cycle-tracker, optimal, es:PATH, …)")
    p.add_argument("--cycle", default="udds", help="one of udds, hwfet, us06, wltc_3b (default udds)")
    p.add_argument("--edges", default="10,25", help="speed band edges, km/h (default 10,25)")
    args = p.parse_args(argv)
    try:
        try:
            edges = [float(e) for e in args.edges.split(",") if e.strip()]
        except ValueError:
            raise ValueError(
                f"--edges must be a comma list of speeds in km/h, got --edges={args.edges!r}"
            ) from None
        table = fuel_cut_table(args.agents, args.cycle, edges)
    except ValueError as e:
        print(f"python -m agents.fuel_cut: error: {e}", file=sys.stderr)
        return 2
    print(table)
    return 0


if __name__ == "__main__":
    sys.exit(main())
