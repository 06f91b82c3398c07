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
            style = "-" if k % 2 == 0 else "--"
            ax.step(tr["time_s"], tr[key], where="pre" if key == "throttle" else "post",
                    color=COLORS[k % len(COLORS)], ls=style, lw=1.4, label=name)  # fmt: skip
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
    markers = "osD^vP"
    for k, (name, tr) in enumerate(traces.items()):
        powered = tr["engine_torque_nm"] > 0
        ax.plot(tr["engine_speed_rpm"][powered], tr["engine_torque_nm"][powered], marker=markers[k % 6],
                ms=4, lw=0.8, alpha=0.85, color=COLORS[k % len(COLORS)], label=name, zorder=7)  # fmt: skip
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.11), ncol=2, fontsize=8.5, frameon=False)
    return fig
