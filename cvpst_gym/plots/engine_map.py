"""The engine map: BSFC contours below the WOT curve, the best-efficiency line, constant power.

:func:`bsfc_grid` computes the map on an rpm × N·m grid (NaN where the engine cannot deliver the
torque or delivers no power); :func:`minimum_bsfc` finds its best point; :func:`plot_engine_map`
draws it and can overlay operating points (``cvpst reproduce`` uses that). Units at this edge:
engine speed in rpm, torque in N·m, power in kW, BSFC in g/kWh.

matplotlib is imported only inside :func:`plot_engine_map`. The figure is a bare
``matplotlib.figure.Figure`` (no pyplot, no global backend switch); ``Figure.savefig`` renders it
with Agg, so it works headless and inside notebooks alike.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from cvpst_gym.physics import engine as eng
from cvpst_gym.units import RAD_S_PER_RPM

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

BSFC_LEVELS = (255, 260, 270, 280, 300, 325, 350, 400, 450, 500, 600, 800)
"""Contour levels, g/kWh: dense near the bottom of the bowl, sparse at low load."""

POWER_LEVELS_KW = (10, 20, 30, 40, 50)
"""Constant-power hyperbolas drawn lightly, kW."""


@dataclass(frozen=True)
class BsfcGrid:
    """BSFC on a grid of engine speed × brake torque.

    Attributes:
        rpm: Engine speeds, rev/min, shape ``(n_speed,)``.
        torque: Brake torques, N·m, shape ``(n_torque,)``.
        bsfc: g/kWh, shape ``(n_speed, n_torque)``; NaN above the WOT curve or without power.
    """

    rpm: np.ndarray
    torque: np.ndarray
    bsfc: np.ndarray


def bsfc_grid(params: eng.EngineParams, n_speed: int = 251, n_torque: int = 241) -> BsfcGrid:
    """BSFC (g/kWh) from idle to the redline and from 0 to the largest WOT torque."""
    rpm = np.linspace(params.idle_speed, params.max_speed, n_speed) / RAD_S_PER_RPM
    w = rpm * RAD_S_PER_RPM
    t_wot = eng.wot_torque(w, params)
    torque = np.linspace(0.0, float(np.max(t_wot)), n_torque)
    ww, tt = np.meshgrid(w, torque, indexing="ij")
    b = eng.bsfc(ww, tt, params)
    feasible = (tt <= t_wot[:, None] * (1.0 + 1e-12)) & (tt > 0) & np.isfinite(b)
    return BsfcGrid(rpm, torque, np.where(feasible, b, np.nan))


@dataclass(frozen=True)
class BsfcMinimum:
    """The best point of the map: BSFC g/kWh, speed rpm, torque N·m, load (fraction of WOT), kW."""

    bsfc: float
    rpm: float
    torque: float
    load: float
    power_kw: float


def minimum_bsfc(params: eng.EngineParams, grid: BsfcGrid | None = None) -> BsfcMinimum:
    """Locate the minimum BSFC of the map (on a fine grid, default 251 × 241 points)."""
    g = grid if grid is not None else bsfc_grid(params)
    k = int(np.nanargmin(g.bsfc))
    i, j = np.unravel_index(k, g.bsfc.shape)
    rpm, torque = float(g.rpm[i]), float(g.torque[j])
    t_wot = float(eng.wot_torque(rpm * RAD_S_PER_RPM, params))
    return BsfcMinimum(float(g.bsfc[i, j]), rpm, torque, torque / t_wot, rpm * RAD_S_PER_RPM * torque / 1e3)


def write_bsfc_csv(grid: BsfcGrid, path) -> None:
    """Write the grid as CSV: header ``rpm,<torque N·m>...``, one row per speed, BSFC g/kWh cells.

    Cells are empty where the engine cannot run.
    """
    from pathlib import Path

    lines = ["# BSFC g/kWh; rows: engine speed rpm; columns: brake torque N·m; empty above WOT"]
    lines.append("rpm," + ",".join(f"{t:.4g}" for t in grid.torque))
    for n, row in zip(grid.rpm, grid.bsfc, strict=True):
        cells = ("" if not np.isfinite(x) else f"{x:.2f}" for x in row)
        lines.append(f"{n:.2f}," + ",".join(cells))
    Path(path).write_text("\n".join(lines) + "\n", encoding="utf-8")


def _import_figure():
    try:
        from matplotlib.figure import Figure
    except ImportError as exc:  # pragma: no cover
        raise ImportError("plotting needs matplotlib: pip install matplotlib") from exc
    return Figure


def plot_engine_map(
    engine_params: eng.EngineParams | None = None,
    ax: Axes | None = None,
    operating_points: Mapping[str, tuple[Any, Any]] | None = None,
    title: str | None = None,
    grid: BsfcGrid | None = None,
) -> Figure:
    """Draw the engine map and return its figure.

    Args:
        engine_params: Engine parameters (default: the thesis engine with the Willans fuel model).
        ax: Axes to draw into; None = a new 8 × 6 in figure.
        operating_points: Optional ``{label: (speed rad/s, torque N·m)}``, each a scalar or an
            array (a trajectory), drawn as markers on top of the map.
        title: Figure title; None = a description of the fuel model.
        grid: A precomputed :func:`bsfc_grid` (else computed here).

    Returns:
        The matplotlib ``Figure`` holding ``ax``.
    """
    p = engine_params if engine_params is not None else eng.EngineParams()
    g = grid if grid is not None else bsfc_grid(p)
    if ax is None:
        fig = _import_figure()(figsize=(8.0, 6.0), layout="constrained")
        ax = fig.add_subplot()
    else:
        fig = ax.figure

    rpm_lo, rpm_hi = float(g.rpm[0]), float(g.rpm[-1])
    t_top = float(g.torque[-1])
    b = np.where(np.isfinite(g.bsfc), np.minimum(g.bsfc, 5000.0), np.nan)

    # BSFC: filled bands (one colour per band, whatever its width), with labelled contour lines
    from matplotlib import colormaps
    from matplotlib.colors import BoundaryNorm

    b_min = float(np.nanmin(b))
    levels = [lv for lv in BSFC_LEVELS if lv > b_min]
    bounds = [np.floor(b_min), *levels, 5000.0]
    cmap = colormaps["RdYlGn_r"]
    norm = BoundaryNorm(bounds, cmap.N)
    filled = ax.contourf(g.rpm, g.torque, b.T, levels=bounds, cmap=cmap, norm=norm, alpha=0.8)
    lines = ax.contour(g.rpm, g.torque, b.T, levels=levels, colors="k", linewidths=0.6, alpha=0.75)
    ax.clabel(lines, fmt="%d", fontsize=8, inline=True, inline_spacing=3)
    cbar = fig.colorbar(filled, ax=ax, pad=0.02, spacing="uniform")
    cbar.set_label("BSFC (g/kWh)")
    cbar.set_ticks(bounds[:-1])
    cbar.set_ticklabels([f"{x:.0f}" for x in bounds[:-1]])

    # constant power, lightly
    n = np.linspace(rpm_lo, rpm_hi, 200)
    for kw in POWER_LEVELS_KW:
        t = kw * 1e3 / (n * RAD_S_PER_RPM)
        inside = t <= t_top * 1.02
        if not np.any(inside):
            continue
        ax.plot(n[inside], t[inside], color="0.35", lw=0.8, ls=":", zorder=2)
        k = int(np.argmax(inside))  # label near the low-speed end, where the hyperbola enters
        k = min(k + 8, len(n) - 1)
        ax.annotate(f"{kw} kW", (n[k], t[k]), fontsize=7.5, color="0.25", xytext=(3, 2),
                    textcoords="offset points")  # fmt: skip
    ax.plot([], [], color="0.35", lw=0.8, ls=":", label="constant power")

    # WOT curve
    w_wot = g.rpm * RAD_S_PER_RPM
    ax.plot(g.rpm, eng.wot_torque(w_wot, p), color="k", lw=2.2, label="WOT torque (thesis eq. 6-1)", zorder=4)

    # best-efficiency line
    line = eng.best_efficiency_line(p)
    keep = line.power > 0
    ax.plot(line.speed[keep] / RAD_S_PER_RPM, line.torque[keep], color="tab:red", lw=2.0, ls="--",
            label="best-efficiency line", zorder=5)  # fmt: skip

    # the minimum
    best = minimum_bsfc(p, g)
    ax.plot(best.rpm, best.torque, marker="*", ms=13, color="gold", mec="k", ls="none", zorder=6,
            label=f"minimum {best.bsfc:.0f} g/kWh ({best.rpm:.0f} rpm, {best.torque:.0f} N·m)")  # fmt: skip

    if operating_points:
        markers = "osD^vP<>X"
        for k, (label, (speed, torque)) in enumerate(operating_points.items()):
            rpm = np.asarray(speed, dtype=float) / RAD_S_PER_RPM
            style = {"marker": markers[k % len(markers)], "ms": 4, "lw": 1.0, "alpha": 0.9}
            ax.plot(rpm, np.asarray(torque, dtype=float), label=label, zorder=7, **style)

    ax.set_xlim(rpm_lo, rpm_hi)
    ax.set_ylim(0.0, t_top * 1.08)
    ax.set_xlabel("Engine speed (rpm)")
    ax.set_ylabel("Brake torque (N·m)")
    if title is None:
        model = "tabulated fuel map" if p.fuel_map is not None else "Willans-line fuel model"
        title = f"Engine map: BSFC (g/kWh), {model}"
    ax.set_title(title)
    ax.grid(True, lw=0.3, alpha=0.5)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.11), ncol=2, fontsize=8.5, frameon=False)
    return fig
