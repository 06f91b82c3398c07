"""Figures of an evaluation: the agents' trajectories and their operating points on the BSFC map.

matplotlib is imported lazily (bare ``Figure`` objects, no pyplot), as in :mod:`cvpst_gym.plots`.
Units at this edge: km/h, rpm, N·m, s.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.figure import Figure

COLORS = ("tab:blue", "tab:orange", "tab:green", "tab:purple", "tab:brown", "tab:pink")
"""Agent colours (no red: the map draws its best-efficiency line in red)."""
MARKERS = "osD^vP"
"""Agent markers on the engine map."""


def agent_style(k: int) -> dict[str, str]:
    """Colour, line style and marker of the ``k``-th agent of a figure, distinct for 12 agents.

    Colours cycle every 6 agents; line style and marker shift by one each cycle, so the 7th agent
    is not drawn as the 1st (both were solid blue when the style alternated with ``k`` alone).
    """
    shift = k + k // len(COLORS)
    return {
        "color": COLORS[k % len(COLORS)],
        "ls": ("-", "--")[shift % 2],
        "marker": MARKERS[shift % len(MARKERS)],
    }


def _figure(**kwargs) -> Figure:
    try:
        from matplotlib.figure import Figure
    except ImportError as exc:  # pragma: no cover
        raise ImportError("plots need matplotlib: pip install matplotlib") from exc
    return Figure(layout="constrained", **kwargs)


def plot_trajectories(traces: dict[str, dict[str, np.ndarray]], env_id: str) -> Figure:
    """Speed, engine speed, variator ratio and throttle against time, one line per agent."""
    fig = _figure(figsize=(11.0, 7.5))
    axes = fig.subplots(2, 2, sharex=True)
    panels = (
        ("speed_kmh", "Vehicle speed (km/h)"),
        ("engine_speed_rpm", "Engine speed (rpm)"),
        ("variator_ratio", "Variator ratio rc (–)"),
        ("throttle", "Throttle (–)"),
    )
    for ax, (key, label) in zip(axes.flat, panels, strict=True):
        for k, (name, tr) in enumerate(traces.items()):
            st = agent_style(k)
            ax.step(tr["time_s"], tr[key], where="pre" if key == "throttle" else "post",
                    color=st["color"], ls=st["ls"], lw=1.4, label=name)  # fmt: skip
        ax.set_ylabel(label)
        ax.grid(True, lw=0.3, alpha=0.6)
    first = next(iter(traces.values()))
    axes[0, 0].axhline(first["target_speed_kmh"][0], color="k", lw=0.8, ls=":", label="target")
    axes[0, 1].axhline(3500.0, color="k", lw=0.8, ls=":", label="redline 3500 rpm")
    for ax in axes[1]:
        ax.set_xlabel("Time (s)")
    axes[0, 0].legend(fontsize=8, loc="lower right")
    axes[0, 1].legend(fontsize=8, loc="lower right")
    fig.suptitle(f"{env_id}: nominal episode, trajectories of each agent (env step 0.1 s)")
    return fig


def plot_operating_points(traces: dict[str, dict[str, np.ndarray]], env_id: str) -> Figure:
    """Each agent's engine operating points (nominal episode) on the BSFC map."""
    from cvpst_gym.physics.engine import EngineParams
    from cvpst_gym.plots.engine_map import plot_engine_map

    fig = plot_engine_map(
        EngineParams(),
        title=f"{env_id}: engine operating points per agent\n(nominal episode, one marker per 0.1 s step)",
    )
    ax = fig.axes[0]
    for k, (name, tr) in enumerate(traces.items()):
        powered = tr["engine_torque_nm"] > 0
        st = agent_style(k)
        ax.plot(tr["engine_speed_rpm"][powered], tr["engine_torque_nm"][powered], marker=st["marker"],
                ms=4, lw=0.8, alpha=0.85, color=st["color"], label=name, zorder=7)  # fmt: skip
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.11), ncol=2, fontsize=8.5, frameon=False)
    return fig


def plot_cycle_trajectories(
    traces: dict[str, dict[str, np.ndarray]], env_id: str, cycle: str, band_kmh: float = 2.0
) -> Figure:
    """One drive cycle: target and agents' speed, tracking error, engine speed and total ratio vs time."""
    fig = _figure(figsize=(13.0, 10.0))
    axes = fig.subplots(4, 1, sharex=True, height_ratios=(3.0, 1.6, 2.0, 1.6))
    first = next(iter(traces.values()))
    t_key = "cycle_time_s" if np.all(np.isfinite(first["cycle_time_s"])) else "time_s"
    ax = axes[0]
    ax.plot(first[t_key], first["target_speed_kmh"], color="k", lw=2.2, alpha=0.35, label="target (trace)")
    panels = (
        (axes[0], "speed_kmh", "Vehicle speed (km/h)"),
        (axes[1], "tracking_error_kmh", "Speed error V − Vt (km/h)"),
        (axes[2], "engine_speed_rpm", "Engine speed (rpm)"),
        (axes[3], "total_ratio", "Total ratio rtf (–)"),
    )
    for k, (name, tr) in enumerate(traces.items()):
        st = agent_style(k)
        outside = 100.0 * (1.0 - tr["outside_band_frac"][-1])
        for ax, key, _ in panels:
            ax.plot(tr[t_key], tr[key], color=st["color"], ls=st["ls"], lw=0.9,
                    label=f"{name} ({outside:.2f} % in band)" if key == "speed_kmh" else name)  # fmt: skip
    for ax, _, label in panels:
        ax.set_ylabel(label)
        ax.grid(True, lw=0.3, alpha=0.6)
    axes[1].axhspan(-band_kmh, band_kmh, color="0.85", zorder=0, label=f"±{band_kmh:g} km/h band")
    err = np.concatenate([tr["tracking_error_kmh"] for tr in traces.values()])
    lim = max(2.0 * band_kmh, float(np.nanmax(np.abs(err))) * 1.1 if err.size else 0.0)
    axes[1].set_ylim(-lim, lim)
    axes[2].axhline(3500.0, color="k", lw=0.8, ls=":", label="redline 3500 rpm")
    axes[0].legend(fontsize=8, loc="upper left", ncol=3)
    axes[1].legend(fontsize=8, loc="upper left", ncol=4)
    axes[2].legend(fontsize=8, loc="upper left", ncol=4)
    axes[-1].set_xlabel("Cycle time (s)")
    axes[-1].set_xlim(float(first[t_key][0]), float(first[t_key][-1]))
    fig.suptitle(f"{env_id} on {cycle}: whole cycle, each agent against the trace (env step 0.1 s)")
    return fig


def plot_front(
    points: list[dict], env_id: str, baselines: dict[str, tuple[float, float]] | None = None
) -> Figure:
    """The EcoAccel fuel-vs-time front (one optimum per time budget), with baselines as markers."""
    fig = _figure(figsize=(7.5, 5.0))
    ax = fig.subplots()
    ok = [p for p in points if p["time_s"] is not None]
    ax.plot([p["time_s"] for p in ok], [p["fuel_g"] for p in ok], "o-", color="tab:blue", lw=1.6,
            label="optimum per budget (shooting, replayed)")  # fmt: skip
    for p in ok:
        ax.annotate(f"{p['budget_s']:g} s", (p["time_s"], p["fuel_g"]), textcoords="offset points",
                    xytext=(4, 4), fontsize=7.5, color="tab:blue")  # fmt: skip
    for k, (name, (t, f)) in enumerate((baselines or {}).items()):
        ax.plot(
            [t], [f], marker="sD^v"[k % 4], ls="none", ms=7, color=COLORS[(k + 1) % len(COLORS)], label=name
        )
    ax.set_xlabel("Time to 100 km/h (s)")
    ax.set_ylabel("Fuel to 100 km/h (g)")
    ax.grid(True, lw=0.3, alpha=0.6)
    ax.legend(fontsize=8)
    ax.set_title(f"{env_id}: fuel-vs-time front (budget labels), nominal episode")
    return fig
