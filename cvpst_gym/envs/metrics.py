"""Drive-cycle metrics: fuel economy, tracking quality, engine efficiency and shifts.

One function, :func:`cycle_metrics`, used by the env (``info`` at every step of a cycle episode:
the metrics so far, which at the episode's last step are the episode's) and reusable by evaluation
code from the accumulated quantities. Definitions:

=========================  ====================================================================
key                        definition
=========================  ====================================================================
``fuel_l_per_100km``       fuel volume per distance, L/100 km, gasoline at 0.745 kg/L
                           (0 until the car has covered 10 m: undefined there, and ``info``
                           must stay comparable step for step, which NaN is not)
``fuel_mpg``               US miles per gallon, ``235.215 / (L/100 km)`` (0 until 10 m)
``tracking_rms_kmh``       ``sqrt(Σ (V − Vt)² Δt / T)`` over the step ends, km/h
``outside_band_frac``      fraction of the episode's time with ``|V − Vt|`` beyond the band
                           (±2 km/h by default), sampled at the step ends
``engine_efficiency``      engine work / fuel energy, with the work summed over the steps where it
                           was positive (engine braking is not subtracted) and the fuel at its
                           lower heating value (42.5 MJ/kg)
``shift_count``            shifts of the step-up gearbox
=========================  ====================================================================
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from cvpst_gym.physics.jit import njit_inline
from cvpst_gym.units import KMH_PER_MS

GASOLINE_DENSITY = 0.745
"""Gasoline density, kg/L (EN 228 allows 0.720–0.775; 0.745 is the usual reference value)."""
MPG_US_PER_L100KM = 235.215
"""US mpg = 235.215 / (L/100 km) (1 US gal = 3.785411784 L, 1 mi = 1.609344 km)."""
MIN_DISTANCE = 10.0
"""Distance below which fuel economy is not defined (reported as 0), m."""

METRIC_KEYS = (
    "fuel_l_per_100km",
    "fuel_mpg",
    "tracking_rms_kmh",
    "outside_band_frac",
    "engine_efficiency",
    "shift_count",
)
"""Keys returned by :func:`cycle_metrics`."""


@njit_inline
def cycle_metrics_k(
    fuel: float,
    dist: float,
    t: float,
    sq_error: float,
    outside_s: float,
    engine_work: float,
    shifts: float,
    lower_heating_value: float,
    out: np.ndarray,
) -> None:
    """The metrics of :data:`METRIC_KEYS` of one car into ``out`` (module docstring)."""
    far = dist >= MIN_DISTANCE
    l100 = fuel / GASOLINE_DENSITY / dist * 1e5 if far else 0.0
    out[0] = l100
    out[1] = MPG_US_PER_L100KM / l100 if (far and l100 > 0.0) else 0.0
    out[2] = math.sqrt(sq_error / t) * KMH_PER_MS if t > 0.0 else 0.0
    out[3] = outside_s / t if t > 0.0 else 0.0
    energy = fuel * lower_heating_value
    out[4] = engine_work / energy if energy > 0.0 else 0.0
    out[5] = shifts


def cycle_metrics(
    fuel_kg: npt.ArrayLike,
    distance_m: npt.ArrayLike,
    time_s: npt.ArrayLike,
    sq_error: npt.ArrayLike,
    outside_band_s: npt.ArrayLike,
    engine_work_j: npt.ArrayLike,
    shifts: npt.ArrayLike,
    lower_heating_value: float = 42.5e6,
) -> dict[str, np.ndarray]:
    """Episode metrics from accumulated quantities (scalars or one value per car).

    Args:
        fuel_kg: Fuel burnt, kg.
        distance_m: Distance driven, m.
        time_s: Time driven, s.
        sq_error: ``Σ (V − Vt)² Δt``, m²/s.
        outside_band_s: Time outside the tracking band, s.
        engine_work_j: Positive engine work, J.
        shifts: Number of step-up shifts.
        lower_heating_value: Fuel lower heating value, J/kg.
    """
    cols = np.broadcast_arrays(
        *(np.asarray(x, dtype=float) for x in (fuel_kg, distance_m, time_s, sq_error, outside_band_s,
                                               engine_work_j, shifts))
    )  # fmt: skip
    fuel, dist, t, sq, outside, work, n_shifts = (c.reshape(-1) for c in cols)
    out = np.empty((fuel.size, len(METRIC_KEYS)))
    for i in range(fuel.size):
        cycle_metrics_k(
            float(fuel[i]), float(dist[i]), float(t[i]), float(sq[i]), float(outside[i]), float(work[i]),
            float(n_shifts[i]), float(lower_heating_value), out[i],
        )  # fmt: skip
    return {k: out[:, j].reshape(cols[0].shape) for j, k in enumerate(METRIC_KEYS)}
