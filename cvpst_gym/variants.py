"""The two named model variants: one code path, two sets of switches.

``consistent`` (the default everywhere)
    the physically consistent model: a slipping launch clutch, explicit inertias with the
    ratio-change term, tyre grip at the driven wheels, and the accessory load; the powertrain as
    configured, with the clutch launch and the inertia model forced.
``thesis``
    the thesis's own program (Lu 1998, ch. 5–6): the engine tied to the wheels from standstill
    (rigid launch, WOT curve extrapolated below idle), Gillespie's mass factor
    ``k = 1.04 + 0.0025 rtf²`` at every instant, no grip limit and no accessories. Table 6-4 is
    reproduced in this variant (docs/calibration.md).

Both run the same kernels; a variant only sets parameters (:func:`apply_variant`).
"""

from __future__ import annotations

import dataclasses

from cvpst_gym.powertrain import Powertrain

VARIANTS = ("consistent", "thesis")
"""The variant names; the first is the default."""
DEFAULT_VARIANT = VARIANTS[0]


def check_variant(name: str) -> str:
    """``name`` if it names a variant, else one ``ValueError`` naming the field, value and rule."""
    if name not in VARIANTS:
        raise ValueError(f"variant must be one of {', '.join(VARIANTS)}, got variant={name!r}")
    return name


def apply_variant(pt: Powertrain, name: str) -> Powertrain:
    """The powertrain ``pt`` in model variant ``name`` (module docstring)."""
    check_variant(name)
    if name == "thesis":
        return dataclasses.replace(
            pt,
            launch="rigid",
            vehicle=dataclasses.replace(pt.vehicle, inertia_model="mass_factor", tyre_friction=None),
            engine=dataclasses.replace(pt.engine, accessory_power=0.0),
        )
    return dataclasses.replace(
        pt, launch="clutch", vehicle=dataclasses.replace(pt.vehicle, inertia_model="inertias")
    )
