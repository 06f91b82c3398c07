"""The thesis's figures, redrawn from our runs: one function per figure, each returning a Figure.

Every function takes the data it draws (trajectories keyed by model variant, parameters) and
returns a bare ``matplotlib.figure.Figure`` (Agg canvas via ``Figure.savefig``, no pyplot, no global
backend switch), like :mod:`cvpst_gym.plots.engine_map`. Trajectories are keyed by variant name:
``"thesis"`` (rigid launch + Gillespie mass factor, the thesis's program) is drawn solid,
``"consistent"`` (slipping clutch + explicit inertias + grip + accessories) dashed; any other key
is drawn solid with the key as its label (``cvpst simulate --plot`` uses that). Where the thesis
prints numbers for a run, they are overlaid as markers: the table 6-4 times on speed-vs-time
plots, the first 2 s of appendix B on the CVPST torque-limited speed plot.

Units at this edge: time s, vehicle speed km/h, acceleration m/s², distance m, engine speed rpm,
efficiency and power shares in percent.

===========================================  ===============================================
function                                     thesis figure
===========================================  ===============================================
:func:`fig_5_2_cvpst_efficiency`             5-2 CVPST efficiency vs variator ratio (eq. 5-17)
:func:`fig_6_4_engine_speed_chart`           6-4 engine speed vs vehicle speed, five-speed
:func:`fig_6_9_five_speed_tla`               6-9 (a)–(d) five-speed TLA time histories
:func:`fig_6_13_automatic_bfea`              6-13 (a)–(c) automatic BFEA time histories
:func:`fig_6_17_engine_speed_chart_cvpst`    6-17 engine speed vs vehicle speed, CVPST
:func:`fig_6_19_cvpst_ratios_tla`            6-19 CVPST ratios vs time, TLA
:func:`fig_6_20_cvpst_tla`                   6-20 (a)–(b) CVPST TLA speed and acceleration
:func:`fig_6_21_cvpst_ratios_bfea`           6-21 CVPST ratios vs time, BFEA
:func:`fig_6_22_cvpst_bfea`                  6-22 (a)–(b) CVPST BFEA speed and acceleration
:func:`fig_6_23_power_split`                 6-23 belt and gear power share vs variator ratio
:func:`fig_engine_map_runs`                  engine map (6-3, 6-11) with the runs' operating points
:func:`fig_run_time_histories`               one run: speed, acceleration, distance, ratios
:func:`fig_run_engine_speed_chart`           one run: engine speed vs vehicle speed
===========================================  ===============================================
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING

import numpy as np

from cvpst_gym.physics import cvpst as cv
from cvpst_gym.physics import engine as eng
from cvpst_gym.units import KMH_PER_MS, RAD_S_PER_RPM

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from cvpst_gym.powertrain import Powertrain
    from cvpst_gym.simulator import Trajectory

Runs = Mapping[str, "Trajectory"]

VARIANT_STYLES: dict[str, dict] = {
    "thesis": {"color": "tab:blue", "ls": "-", "label": "ours, thesis model (rigid launch, mass factor)"},
    "consistent": {
        "color": "tab:orange",
        "ls": "--",
        "label": "ours, consistent model (clutch, inertias, grip, accessories)",
    },
}
"""Line style and legend label of each model variant."""

_OTHER_COLORS = ("tab:blue", "tab:green", "tab:purple", "tab:brown")
_THESIS_MARK = {"marker": "o", "ms": 5, "mfc": "none", "mec": "k", "mew": 1.2, "ls": "none"}


def save_png(fig: Figure, path, dpi: int = 100) -> None:
    """Write ``fig`` as an opaque RGB PNG (no alpha channel, zlib-optimised: about 10 % smaller).

    Written to a temporary name and renamed into place (:mod:`cvpst_gym.atomic`).
    """
    import io

    from cvpst_gym.atomic import replace_path, write_bytes

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi, facecolor="white")
    try:
        from PIL import Image
    except ImportError:  # pragma: no cover - pillow ships with matplotlib
        write_bytes(path, buf.getvalue())
        return
    buf.seek(0)
    with Image.open(buf) as im, replace_path(path) as tmp:
        im.convert("RGB").save(tmp, format="PNG", optimize=True)


def _figure(figsize: tuple[float, float]) -> Figure:
    try:
        from matplotlib.figure import Figure
    except ImportError as exc:  # pragma: no cover
        raise ImportError("plotting needs matplotlib: pip install matplotlib") from exc
    return Figure(figsize=figsize, layout="constrained")


def _style(key: str, k: int) -> dict:
    if key in VARIANT_STYLES:
        return dict(VARIANT_STYLES[key])
    return {"color": _OTHER_COLORS[k % len(_OTHER_COLORS)], "ls": "-", "label": key}


def _finish(
    ax: Axes, xlabel: str, ylabel: str, title: str | None = None, legend: str | None = "best"
) -> None:
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    if title:
        ax.set_title(title, fontsize=10)
    ax.grid(True, lw=0.4, alpha=0.5)
    if legend:
        ax.legend(loc=legend, fontsize=8)


def _legend_below(ax: Axes, ncol: int = 2) -> None:
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=ncol, fontsize=8, frameon=False)


def _same_xlim(axs) -> None:
    axs = list(np.ravel(axs))
    right = max(ax.get_xlim()[1] for ax in axs)
    for ax in axs:
        ax.set_xlim(0.0, right)


def _t_end(runs: Runs) -> float:
    return max(float(tr.time[-1]) for tr in runs.values())


# --------------------------------------------------------------------------------------------
# Panels
# --------------------------------------------------------------------------------------------


def _speed_panel(ax: Axes, runs: Runs, thesis_times: Sequence[float] | None = None, appendix_b=None) -> None:
    for k, (key, tr) in enumerate(runs.items()):
        s = _style(key, k)
        ax.plot(tr.time, tr.speed * KMH_PER_MS, color=s["color"], ls=s["ls"], lw=1.6, label=s["label"])
    if thesis_times is not None:
        from cvpst_gym.thesis_data import TABLE_6_4_SPEEDS_KMH

        ax.plot(thesis_times, TABLE_6_4_SPEEDS_KMH, label="thesis, table 6-4 times", **_THESIS_MARK)
    if appendix_b is not None:
        ax.plot(
            appendix_b["time_s"],
            appendix_b["speed_kmh"],
            marker="x",
            ms=4,
            color="k",
            ls="none",
            label="thesis, appendix B (first 2 s)",
        )
    t_end = max(_t_end(runs), max(thesis_times) if thesis_times is not None else 0.0)
    ax.set_xlim(0.0, 1.03 * t_end)
    ax.set_ylim(bottom=0.0)
    _finish(ax, "Time (s)", "Vehicle speed (km/h)", legend="lower right")


def _acceleration_panel(ax: Axes, runs: Runs, legend: str | None = None) -> None:
    for k, (key, tr) in enumerate(runs.items()):
        s = _style(key, k)
        ax.plot(tr.time, tr.acceleration, color=s["color"], ls=s["ls"], lw=1.4, label=s["label"])
    ax.set_xlim(0.0, _t_end(runs))
    ax.set_ylim(bottom=0.0)
    _finish(ax, "Time (s)", "Acceleration (m/s²)", legend=legend)


def _distance_panel(ax: Axes, runs: Runs, legend: str | None = None) -> None:
    for k, (key, tr) in enumerate(runs.items()):
        s = _style(key, k)
        ax.plot(tr.time, tr.distance, color=s["color"], ls=s["ls"], lw=1.6, label=s["label"])
    ax.set_xlim(0.0, _t_end(runs))
    ax.set_ylim(bottom=0.0)
    _finish(ax, "Time (s)", "Distance (m)", legend=legend)


def _step_ratio_panel(ax: Axes, runs: Runs, final_drive_ratio: float, legend: str | None = None) -> None:
    for k, (key, tr) in enumerate(runs.items()):
        s = _style(key, k)
        ax.plot(
            tr.time,
            tr.total_ratio / final_drive_ratio,
            color=s["color"],
            ls=s["ls"],
            lw=1.6,
            label=s["label"],
        )
    ax.set_xlim(0.0, _t_end(runs))
    ax.set_ylim(bottom=0.0)
    _finish(ax, "Time (s)", "Transmission ratio (–)", legend=legend)


_CVPST_QUANTITIES = (
    ("variator ratio rc", "tab:green"),
    ("CVPST ratio rt", "tab:red"),
    ("step-up ratio rst", "tab:purple"),
    ("overall ratio rt·rst", "k"),
)


def _cvpst_ratio_panel(ax: Axes, runs: Runs, final_drive_ratio: float) -> None:
    from matplotlib.lines import Line2D

    handles = []
    for k, (key, tr) in enumerate(runs.items()):
        s = _style(key, k)
        overall = tr.total_ratio / final_drive_ratio
        curves = (tr.variator_ratio, tr.cvpst_ratio, overall / tr.cvpst_ratio, overall)
        for (_, color), y in zip(_CVPST_QUANTITIES, curves, strict=True):
            ax.plot(tr.time, y, color=color, ls=s["ls"], lw=1.5)
        if len(runs) > 1:
            handles.append(Line2D([], [], color="0.3", ls=s["ls"], label=s["label"]))
    handles = [Line2D([], [], color=c, label=q) for q, c in _CVPST_QUANTITIES] + handles
    ax.set_xlim(0.0, _t_end(runs))
    ax.set_ylim(0.0, None)
    _finish(ax, "Time (s)", "Ratio (–)", legend=None)
    ax.legend(handles=handles, loc="upper right", fontsize=8)


def _engine_speed_panel(
    ax: Axes,
    runs: Runs,
    redline_rpm: float,
    idle_rpm: float,
    wheel_radius: float,
    ratio_lines: Mapping[str, float] | None = None,
) -> None:
    v_top = max(float(tr.speed.max()) for tr in runs.values()) * KMH_PER_MS
    v_top = 10.0 * np.ceil(v_top / 10.0 + 0.5)
    if ratio_lines:
        v = np.linspace(0.0, v_top, 200)
        for k, (name, rtf) in enumerate(ratio_lines.items()):
            rpm = rtf * (v / KMH_PER_MS) / wheel_radius / RAD_S_PER_RPM  # eq. 3-5 / 6-1
            keep = rpm <= redline_rpm * 1.25
            ax.plot(
                v[keep],
                rpm[keep],
                color="0.6",
                lw=0.8,
                ls=":",
                label="constant-ratio lines (eq. 6-1)" if k == 0 else None,
            )
            j = int(np.nonzero(keep)[0][-1])
            at_right = v[j] > 0.8 * v_top
            ax.annotate(
                name,
                (v[j], rpm[j]),
                fontsize=7,
                color="0.4",
                xytext=(-3 if at_right else 3, -3),
                textcoords="offset points",
                ha="right" if at_right else "left",
                va="top",
            )
    for k, (key, tr) in enumerate(runs.items()):
        s = _style(key, k)
        ax.plot(
            tr.speed * KMH_PER_MS,
            tr.engine_speed / RAD_S_PER_RPM,
            color=s["color"],
            ls=s["ls"],
            lw=1.6,
            label=s["label"],
        )
    ax.axhline(redline_rpm, color="tab:red", lw=1.2, ls="-.", label=f"redline {redline_rpm:.0f} rpm")
    ax.axhline(idle_rpm, color="0.4", lw=1.0, ls="--", label=f"idle {idle_rpm:.0f} rpm")
    ax.set_xlim(0.0, v_top)
    ax.set_ylim(0.0, redline_rpm * 1.3)
    _finish(ax, "Vehicle speed (km/h)", "Engine speed (rpm)", legend=None)
    _legend_below(ax)


# --------------------------------------------------------------------------------------------
# The thesis's figures
# --------------------------------------------------------------------------------------------


def fig_5_2_cvpst_efficiency(params: cv.CVPSTParams | None = None) -> Figure:
    """Fig. 5-2: CVPST efficiency vs variator ratio (eq. 5-17), fitted range and extrapolation."""
    p = params if params is not None else cv.CVPSTParams()
    fig = _figure((7.0, 4.6))
    ax = fig.add_subplot()
    fit = np.linspace(0.5, 2.0, 301)
    ax.plot(
        fit,
        100 * cv.cvpst_efficiency(fit, p),
        color="tab:blue",
        lw=2.0,
        label="eq. 5-17, fitted range 0.5 ≤ rc ≤ 2.0",
    )
    ext = np.linspace(2.0, max(2.5, p.rc_max), 101)
    ax.plot(
        ext,
        100 * cv.cvpst_efficiency(ext, p),
        color="tab:blue",
        lw=2.0,
        ls="--",
        label=f"extrapolated to rc = {ext[-1]:g} ({p.efficiency_outside})",
    )
    ax.axvspan(0.5, 2.0, color="tab:blue", alpha=0.06, lw=0)
    places = {0.5: ((8, -2), "left"), 1.0: ((0, 8), "center"), 2.0: ((8, 2), "left")}
    for rc in (0.5, 1.0, 2.0, float(ext[-1])):
        eta = 100 * float(cv.cvpst_efficiency(rc, p))
        offset, ha = places.get(rc, ((-8, -4), "right"))
        ax.plot(rc, eta, "o", color="tab:blue", ms=5)
        ax.annotate(
            f"{eta:.1f} % at rc {rc:g}",
            (rc, eta),
            xytext=offset,
            textcoords="offset points",
            ha=ha,
            va="center" if ha != "center" else "bottom",
            fontsize=8,
        )
    ax.set_xlim(0.4, 2.6)
    ax.set_ylim(80.0, 100.0)
    ax.set_title("Thesis fig. 5-2: CVPST efficiency as a function of variator ratio")
    _finish(ax, "Variator ratio rc (–)", "CVPST efficiency (%)", legend="upper right")
    return fig


def fig_6_4_engine_speed_chart(runs: Runs, pt: Powertrain) -> Figure:
    """Fig. 6-4: engine speed vs vehicle speed of the five-speed (TLA), gear lines and redline."""
    fig = _figure((7.0, 5.4))
    ax = fig.add_subplot()
    rf = pt.vehicle.final_drive_ratio
    lines = {f"gear {i + 1} ({r:g})": r * rf for i, r in enumerate(pt.gearbox.ratios)}
    _engine_speed_panel(
        ax,
        runs,
        pt.engine.max_speed / RAD_S_PER_RPM,
        pt.engine.idle_speed / RAD_S_PER_RPM,
        pt.vehicle.wheel_radius,
        lines,
    )
    ax.set_title("Thesis fig. 6-4: engine speed vs vehicle speed, five-speed, torque-limited")
    return fig


def fig_6_17_engine_speed_chart_cvpst(runs: Runs, pt: Powertrain) -> Figure:
    """Fig. 6-17: engine speed vs vehicle speed of the CVPST (TLA), with its ratio-range lines."""
    fig = _figure((7.0, 5.4))
    ax = fig.add_subplot()
    c, rf = pt.cvpst, pt.vehicle.final_drive_ratio
    rst1, rst2 = c.step_up_ratios[0], c.step_up_ratios[-1]
    lines = {
        "rc max, step-up 1": cv.cvpst_ratio(c.rc_max, c.rg, c.rcg) * rst1 * rf,
        "rc min, step-up 1": cv.cvpst_ratio(c.rc_min, c.rg, c.rcg) * rst1 * rf,
        "rc min, step-up 2": cv.cvpst_ratio(c.rc_min, c.rg, c.rcg) * rst2 * rf,
    }
    _engine_speed_panel(
        ax,
        runs,
        pt.engine.max_speed / RAD_S_PER_RPM,
        pt.engine.idle_speed / RAD_S_PER_RPM,
        pt.vehicle.wheel_radius,
        lines,
    )
    ax.set_title("Thesis fig. 6-17: engine speed vs vehicle speed, CVPST, torque-limited")
    return fig


def fig_6_9_five_speed_tla(runs: Runs, pt: Powertrain, thesis_times: Sequence[float] | None = None) -> Figure:
    """Fig. 6-9 (a)–(d): five-speed TLA speed, acceleration, distance and transmission ratio vs time."""
    fig = _figure((10.0, 7.2))
    axs = fig.subplots(2, 2)
    _speed_panel(axs[0, 0], runs, thesis_times)
    _acceleration_panel(axs[0, 1], runs)
    _distance_panel(axs[1, 0], runs)
    _step_ratio_panel(axs[1, 1], runs, pt.vehicle.final_drive_ratio)
    _same_xlim(axs)
    for ax, t in zip(
        axs.flat,
        ("(a) vehicle speed", "(b) acceleration", "(c) distance", "(d) transmission ratio"),
        strict=True,
    ):
        ax.set_title(t, fontsize=10)
    fig.suptitle("Thesis fig. 6-9 (a)–(d): five-speed standard transmission, torque-limited acceleration")
    return fig


def fig_6_13_automatic_bfea(runs: Runs, thesis_times: Sequence[float] | None = None) -> Figure:
    """Fig. 6-13 (a)–(c): automatic BFEA speed, acceleration and distance vs time."""
    fig = _figure((13.0, 4.4))
    axs = fig.subplots(1, 3)
    _speed_panel(axs[0], runs, thesis_times)
    _acceleration_panel(axs[1], runs)
    _distance_panel(axs[2], runs)
    _same_xlim(axs)
    for ax, t in zip(axs, ("(a) vehicle speed", "(b) acceleration", "(c) distance"), strict=True):
        ax.set_title(t, fontsize=10)
    fig.suptitle(
        "Thesis fig. 6-13 (a)–(c): automatic five-speed, best-fuel-economy acceleration "
        "(assumed 82→148 N·m line in every gear, upshift 2000 rpm)"
    )
    return fig


def _speed_and_acceleration(runs: Runs, title: str, thesis_times=None, appendix_b=None) -> Figure:
    fig = _figure((11.0, 4.4))
    axs = fig.subplots(1, 2)
    _speed_panel(axs[0], runs, thesis_times, appendix_b)
    _acceleration_panel(axs[1], runs, legend="upper right")
    _same_xlim(axs)
    axs[0].set_title("(a) vehicle speed", fontsize=10)
    axs[1].set_title("(b) acceleration", fontsize=10)
    fig.suptitle(title)
    return fig


def fig_6_20_cvpst_tla(runs: Runs, thesis_times: Sequence[float] | None = None, appendix_b=None) -> Figure:
    """Fig. 6-20 (a)–(b): CVPST TLA speed and acceleration vs time (table 6-4, appendix B overlaid)."""
    return _speed_and_acceleration(
        runs, "Thesis fig. 6-20 (a)–(b): CVPST, torque-limited acceleration", thesis_times, appendix_b
    )


def fig_6_22_cvpst_bfea(runs: Runs, thesis_times: Sequence[float] | None = None) -> Figure:
    """Fig. 6-22 (a)–(b): CVPST BFEA speed and acceleration vs time."""
    return _speed_and_acceleration(
        runs, "Thesis fig. 6-22 (a)–(b): CVPST, best-fuel-economy acceleration (82→148 N·m)", thesis_times
    )


def fig_6_19_cvpst_ratios_tla(runs: Runs, pt: Powertrain) -> Figure:
    """Fig. 6-19: CVPST TLA variator, CVPST, step-up and overall ratios vs time."""
    fig = _figure((8.0, 4.8))
    ax = fig.add_subplot()
    _cvpst_ratio_panel(ax, runs, pt.vehicle.final_drive_ratio)
    ax.set_title("Thesis fig. 6-19: transmission ratios vs time, CVPST, torque-limited")
    return fig


def fig_6_21_cvpst_ratios_bfea(runs: Runs, pt: Powertrain) -> Figure:
    """Fig. 6-21: CVPST BFEA variator, CVPST, step-up and overall ratios vs time."""
    fig = _figure((8.0, 4.8))
    ax = fig.add_subplot()
    _cvpst_ratio_panel(ax, runs, pt.vehicle.final_drive_ratio)
    ax.set_title("Thesis fig. 6-21: transmission ratios vs time, CVPST, best fuel economy")
    return fig


def fig_6_23_power_split(sets: Mapping[str, cv.CVPSTParams]) -> Figure:
    """Fig. 6-23: belt (eq. 4-9) and gear (eq. 4-10) power shares vs variator ratio, per gear set."""
    fig = _figure((7.5, 5.4))
    ax = fig.add_subplot()
    colors = ("tab:blue", "tab:green", "tab:purple")
    for k, (name, p) in enumerate(sets.items()):
        rc = np.linspace(p.rc_min, p.rc_max, 201)
        belt = 100 * cv.belt_power_share(rc, p.rg, p.rcg)
        gear = 100 * cv.gear_power_share(rc, p.rg, p.rcg)
        col = colors[k % len(colors)]
        ax.plot(rc, belt, color=col, lw=2.0, label=f"belt, {name}")
        ax.plot(rc, gear, color=col, lw=2.0, ls="--", label=f"gears, {name}")
        for x in (p.rc_min, p.rc_max):
            y = 100 * float(cv.belt_power_share(x, p.rg, p.rcg))
            ax.plot(x, y, "o", color=col, ms=4)
            ax.annotate(
                f"{y:.1f} %",
                (x, y),
                xytext=(6 if x == p.rc_min else -6, 4),
                textcoords="offset points",
                ha="left" if x == p.rc_min else "right",
                fontsize=8,
                color=col,
            )
    ax.axhline(50.0, color="0.6", lw=0.8, ls=":")
    ax.set_ylim(0.0, 100.0)
    ax.set_title("Thesis fig. 6-23: power through the belt and the gears vs variator ratio")
    _finish(ax, "Variator ratio rc (–)", "Share of input power (%)", legend=None)
    _legend_below(ax)
    return fig


def fig_engine_map_runs(engine_params: eng.EngineParams, runs: Runs, title: str | None = None) -> Figure:
    """Engine map (BSFC contours, WOT, best-efficiency line) with each run's operating points.

    ``runs`` maps a legend label to a trajectory; later runs are drawn on top of earlier ones.
    """
    from cvpst_gym.plots.engine_map import plot_engine_map

    fig = _figure((7.6, 6.0))
    points = {label: (tr.engine_speed, tr.engine_torque) for label, tr in runs.items()}
    return plot_engine_map(
        engine_params,
        ax=fig.add_subplot(),
        operating_points=points,
        title=title or "Engine map (cf. thesis fig. 6-3, 6-11) with the table 6-4 runs' operating points",
    )


# --------------------------------------------------------------------------------------------
# One run (``cvpst simulate --plot``)
# --------------------------------------------------------------------------------------------


def fig_run_time_histories(
    tr: Trajectory, final_drive_ratio: float, title: str, label: str = "this run"
) -> Figure:
    """One run: speed, acceleration, distance and ratios vs time (2 × 2 panels)."""
    runs = {label: tr}
    fig = _figure((10.0, 7.2))
    axs = fig.subplots(2, 2)
    _speed_panel(axs[0, 0], runs)
    _acceleration_panel(axs[0, 1], runs, legend="upper right")
    _distance_panel(axs[1, 0], runs)
    if np.all(np.isnan(tr.variator_ratio)):
        _step_ratio_panel(axs[1, 1], runs, final_drive_ratio)
    else:
        _cvpst_ratio_panel(axs[1, 1], runs, final_drive_ratio)
    for ax, t in zip(
        axs.flat, ("vehicle speed", "acceleration", "distance", "transmission ratios"), strict=True
    ):
        ax.set_title(t, fontsize=10)
    fig.suptitle(title)
    return fig


def fig_run_engine_speed_chart(tr: Trajectory, pt: Powertrain, title: str, label: str = "this run") -> Figure:
    """One run: engine speed vs vehicle speed with the redline and idle."""
    fig = _figure((7.0, 4.8))
    ax = fig.add_subplot()
    _engine_speed_panel(
        ax,
        {label: tr},
        pt.engine.max_speed / RAD_S_PER_RPM,
        pt.engine.idle_speed / RAD_S_PER_RPM,
        pt.vehicle.wheel_radius,
    )
    ax.set_title(title)
    return fig
