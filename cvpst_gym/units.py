"""Unit conversions used at the edges (configs, CLI, plots).

Everything inside :mod:`cvpst_gym` is SI: m, s, kg, N, W, rad/s. The thesis quotes vehicle speed
in km/h and engine speed in rpm; these helpers are the only place those units are converted.
"""

from __future__ import annotations

import math

KMH_PER_MS = 3.6
"""km/h per m/s."""

RAD_S_PER_RPM = 2.0 * math.pi / 60.0
"""rad/s per rev/min."""

G = 9.80665
"""Standard gravity, m/s^2."""


def kmh_to_ms(v):
    """Convert km/h to m/s (scalars or arrays)."""
    return v / KMH_PER_MS


def ms_to_kmh(v):
    """Convert m/s to km/h (scalars or arrays)."""
    return v * KMH_PER_MS


def rpm_to_rad_s(w):
    """Convert rev/min to rad/s (scalars or arrays)."""
    return w * RAD_S_PER_RPM


def rad_s_to_rpm(w):
    """Convert rad/s to rev/min (scalars or arrays)."""
    return w / RAD_S_PER_RPM
