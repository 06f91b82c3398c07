"""Dashboard rendering (``render_mode="rgb_array"``): matplotlib's Agg backend, imported lazily.

One frame shows the car's speed against its target, engine speed against idle and redline, the
variator ratio between its stops with the step-up gear, the throttle, and how the input power
splits between the belt and the gears, with time, fuel and the constraint degrees as text.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from cvpst_gym.envs.params import EnvParams
from cvpst_gym.envs.tasks import MAX_SPEED
from cvpst_gym.units import KMH_PER_MS, RAD_S_PER_RPM

WIDTH, HEIGHT, DPI = 640, 360, 100
"""Frame size in pixels and the figure resolution."""


class Dashboard:
    """A reusable figure that draws one car's ``info`` as an ``(HEIGHT, WIDTH, 3)`` uint8 image."""

    def __init__(self, params: EnvParams) -> None:
        """Create the figure (needs matplotlib)."""
        try:
            from matplotlib.backends.backend_agg import FigureCanvasAgg
            from matplotlib.figure import Figure
        except ImportError as exc:  # pragma: no cover - matplotlib is a dependency
            raise ImportError("rendering needs matplotlib: pip install matplotlib") from exc
        self.params = params
        self.fig = Figure(figsize=(WIDTH / DPI, HEIGHT / DPI), dpi=DPI)
        self.canvas = FigureCanvasAgg(self.fig)

    def draw(self, info: dict[str, Any]) -> np.ndarray:
        """Draw ``info`` (one car, Python scalars) and return the RGB frame."""
        p = self.params
        pt = p.powertrain
        e, c = pt.engine, pt.cvpst
        fig = self.fig
        fig.clear()
        fig.patch.set_facecolor("white")
        gear = f"gear {int(info['step_up_gear']) + 1}"
        rows = [
            ("speed", info["speed_kmh"], 0.0, MAX_SPEED * KMH_PER_MS, "km/h", "tab:blue",
             [(info["target_speed_kmh"], "target", "k")]),
            ("engine", info["engine_speed_rpm"], 0.0, 4000.0, "rpm", "tab:orange",
             [(e.idle_speed / RAD_S_PER_RPM, "idle", "k"), (e.max_speed / RAD_S_PER_RPM, "redline", "r")]),
            ("variator rc", info["variator_ratio"], c.rc_min, c.rc_max, gear, "tab:green", []),
            ("throttle", 100.0 * info["throttle"], 0.0, 100.0, "%", "tab:gray", []),
        ]  # fmt: skip
        gs = fig.add_gridspec(len(rows) + 1, 1, left=0.17, right=0.83, top=0.88, bottom=0.06, hspace=0.7)
        for k, (label, value, lo, hi, unit, colour, marks) in enumerate(rows):
            ax = fig.add_subplot(gs[k])
            ax.barh([0], [np.clip(value, lo, hi) - lo], left=lo, color=colour, height=0.8)
            for x, name, mc in marks:
                ax.axvline(x, color=mc, lw=1.5)
                ax.text(x + 0.005 * (hi - lo), 0.45, name, color=mc, fontsize=7, ha="left", va="top")
            ax.set_xlim(lo, hi)
            ax.set_ylim(-0.5, 0.5)
            ax.set_yticks([])
            ax.tick_params(labelsize=7, length=2, pad=1)
            ax.text(-0.02, 0.5, label, transform=ax.transAxes, ha="right", va="center", fontsize=9)
            ax.text(1.02, 0.5, f"{value:.1f} {unit}" if unit != "-" else f"{value:.2f}",
                    transform=ax.transAxes, ha="left", va="center", fontsize=8)  # fmt: skip
            if label == "variator rc":
                ax.texts[-1].set_text(f"{value:.2f}  {unit}")
        ax = fig.add_subplot(gs[len(rows)])
        belt = float(np.clip(info["belt_power_share"], 0.0, 1.0))
        ax.barh([0], [belt], color="tab:purple", height=0.8)
        ax.barh([0], [1.0 - belt], left=belt, color="tab:olive", height=0.8)
        ax.set_xlim(0, 1)
        ax.set_ylim(-0.5, 0.5)
        ax.set_yticks([])
        ax.set_xticks([])
        ax.text(-0.02, 0.5, "power split", transform=ax.transAxes, ha="right", va="center", fontsize=9)
        ax.text(belt / 2, 0.0, f"belt {100 * belt:.0f} %", ha="center", va="center", fontsize=8, color="w")
        ax.text(belt + (1 - belt) / 2, 0.0, f"gears {100 * (1 - belt):.0f} %", ha="center", va="center",
                fontsize=8, color="w")  # fmt: skip
        ax.text(1.02, 0.5, f"belt {info['belt_torque_nm']:.0f} N·m", transform=ax.transAxes,
                ha="left", va="center", fontsize=8)  # fmt: skip
        warn = [k for k in ("overspeed", "belt", "stop") if info[f"constraint_{k}"] > 0]
        fig.suptitle(
            f"{p.task.name}   t = {info['time_s']:.1f} s   fuel {info['fuel_g']:.1f} g   "
            f"η {100 * info['efficiency']:.1f} %" + (f"   ! {', '.join(warn)}" if warn else ""),
            fontsize=10,
        )
        self.canvas.draw()
        frame = np.asarray(self.canvas.buffer_rgba())[..., :3]
        return frame.copy()

    def close(self) -> None:
        """Drop the figure."""
        self.fig.clear()
