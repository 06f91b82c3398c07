"""The energy ledger: where the engine's work went, row by row, and what is left unaccounted.

Over a run or an episode the engine's brake work equals the sum of the rows

``engine_work = ΔKE + road_work + brake_work + transmission_loss + clutch_loss + shift_loss
+ accessory_work + residual``

where ΔKE is the gain of kinetic energy of the car and every rotating part
(:func:`cvpst_gym.integrate.kinetic_energy_k`), ``shift_loss`` the rotational energy the clutch
absorbs when a step gearbox's instantaneous shift changes the engine speed, and ``residual`` what
the integration leaves (tests hold it to 0.1 % of the engine work). The fuel's chemical energy
(mass × lower heating value) is reported beside it; its difference from the engine work is the
engine's own loss. The ledger closes for the ``inertias`` model (the ``consistent`` variant); the
mass-factor model of the ``thesis`` variant has no kinetic energy consistent with its equation of
motion, so its residual is reported, not bounded.
"""

from __future__ import annotations

import math

ROWS = (
    "kinetic_energy_j", "road_work_j", "brake_work_j", "transmission_loss_j", "clutch_loss_j",
    "shift_loss_j", "accessory_work_j",
)  # fmt: skip
"""The ledger's rows, in the order they are reported."""


def energy_balance(fuel_kg: float, lower_heating_value: float, engine_work_j: float, **rows: float) -> dict:
    """The ledger as a JSON-able dict: fuel energy, engine work, one key per row, the residual.

    ``rows`` are the keys of :data:`ROWS`, each in J (the kinetic energy as its gain over the run).
    Raises ``ValueError`` naming a missing or unknown row.
    """
    unknown = sorted(set(rows) - set(ROWS))
    missing = [k for k in ROWS if k not in rows]
    if unknown or missing:
        raise ValueError(f"ledger rows must be exactly {ROWS}, got unknown={unknown}, missing={missing}")
    spent = sum(float(rows[k]) for k in ROWS)
    residual = float(engine_work_j) - spent
    return {
        "fuel_energy_j": float(fuel_kg) * float(lower_heating_value),
        "engine_work_j": float(engine_work_j),
        **{k: float(rows[k]) for k in ROWS},
        "residual_j": residual,
        "residual_fraction": residual / engine_work_j
        if engine_work_j and math.isfinite(engine_work_j)
        else 0.0,
    }
