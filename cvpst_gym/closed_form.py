"""The thesis's closed-form solutions (chapter 5), as reference functions for the simulator's tests.

Constant ratio and efficiency (5-4 … 5-10). With the WOT torque linear in engine speed over a
segment, ``Te = b ωe + c``, and ``ωe = rtf V / r``, the equation of motion is linear,
``dV/dt = Q V + C`` with ``Q = b rtf² η / (r² k M)`` and
``C = (c rtf η / r − R) / (k M)``, R the road load held constant over the step. Its solution:

* ``V(t) = (C + Q V0)/Q · e^{Q(t−t0)} − C/Q``                       (5-8)
* ``a(t) = (C + Q V0) · e^{Q(t−t0)}``                               (5-9)
* ``D(t) = (C + Q V0)/Q² · (e^{Q(t−t0)} − 1) − (C/Q)(t − t0) + D0``  (5-10)

Constant engine power (stages II and III, 5-18 … 5-23): ``a = Q/V + P`` with
``Q = Te,max ωe,max η / (k M)``, ``P = −(DA + (fr + sin θ) W + Rhx)/(k M)``:

* ``t = (V − V0)/P − (Q/P²) ln((Q + P V)/(Q + P V0)) + t0``          (5-23)

Power-limited without road load (5-25 … 5-27): ``V = sqrt(2 Q (t − t0) + V0²)`` and
``D = ((2Q(t − t0) + V0²)^{3/2} − V0³) / (3Q) + D0``.

Everything in SI units (the thesis carries 3.6 factors for km/h).
"""

from __future__ import annotations

import numpy as np


def constant_ratio_speed(t, v0, q, c, t0=0.0):
    """Speed (m/s) at time ``t`` for ``dV/dt = Q V + C`` from ``V0`` at ``t0`` (eq. 5-8)."""
    e = np.exp(q * (np.asarray(t) - t0))
    return (c + q * v0) / q * e - c / q


def constant_ratio_acceleration(t, v0, q, c, t0=0.0):
    """Acceleration (m/s²) of the same motion (eq. 5-9)."""
    return (c + q * v0) * np.exp(q * (np.asarray(t) - t0))


def constant_ratio_distance(t, v0, q, c, t0=0.0, d0=0.0):
    """Distance (m) of the same motion (eq. 5-10)."""
    dt = np.asarray(t) - t0
    return (c + q * v0) / q**2 * (np.exp(q * dt) - 1.0) - c / q * dt + d0


def constant_ratio_coefficients(
    b, c, total_ratio, efficiency, wheel_radius, mass_factor_mass, road_load
) -> tuple[float, float]:
    """(Q, C) of ``dV/dt = Q V + C`` for ``Te = b ωe + c`` (b in N·m·s/rad) (eq. 5-4 … 5-7)."""
    q = b * total_ratio**2 * efficiency / (wheel_radius**2 * mass_factor_mass)
    cc = (c * total_ratio * efficiency / wheel_radius - road_load) / mass_factor_mass
    return q, cc


def constant_power_time(v, v0, q, p, t0=0.0):
    """Time (s) to reach ``v`` from ``v0`` under ``a = Q/V + P`` (eq. 5-23); ``P < 0`` (a load)."""
    v = np.asarray(v, dtype=float)
    return (v - v0) / p - q / p**2 * np.log((q + p * v) / (q + p * v0)) + t0


def power_limited_speed(t, v0, q, t0=0.0):
    """Speed (m/s) under ``a = Q/V`` (no road load), ``V = sqrt(2Q(t − t0) + V0²)`` (eq. 5-25)."""
    return np.sqrt(2.0 * q * (np.asarray(t) - t0) + v0 * v0)


def power_limited_distance(t, v0, q, t0=0.0, d0=0.0):
    """Distance (m) under ``a = Q/V`` (eq. 5-26, 5-27)."""
    s = 2.0 * q * (np.asarray(t) - t0) + v0 * v0
    return (s**1.5 - v0**3) / (3.0 * q) + d0
