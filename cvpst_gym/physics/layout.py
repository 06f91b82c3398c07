"""Layout of the one flat parameter vector the compiled kernels read.

The frozen dataclasses (:class:`~cvpst_gym.physics.vehicle.VehicleParams`, …) are the source of
truth; each component writes its numbers into its own block of a single float64 vector, at the
fixed offsets below, and appends its variable-length tables (torque curve, fuel map, gear
ratios) after the blocks, recording where they start. One array instead of one per component:
every compiled call that takes an array pays Numba a reference-count update for it (about 10 ns
measured), so the kernels pass one.

=======  ======  ===================================================
block    offset  what
=======  ======  ===================================================
vehicle  0       ``V_*`` (:mod:`cvpst_gym.physics.vehicle`)
engine   24      ``E_*`` (:mod:`cvpst_gym.physics.engine`)
cvpst    48      ``C_*`` (:mod:`cvpst_gym.physics.cvpst`)
gearbox  64      ``G_*`` (:mod:`cvpst_gym.physics.gearbox`)
car      68      ``P_*`` (:mod:`cvpst_gym.powertrain`): transmission, launch
tables   76      the tables, in the order they were appended
=======  ======  ===================================================
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import numpy.typing as npt

V0, E0, C0, G0, P0, TAIL = 0, 24, 48, 64, 68, 76

Filler = Callable[[np.ndarray, "Tail"], None]


class Tail:
    """The tables after the fixed blocks: :meth:`add` appends one and returns its absolute offset."""

    def __init__(self) -> None:
        """An empty tail."""
        self.parts: list[np.ndarray] = []
        self.size = 0

    def add(self, values: npt.ArrayLike) -> int:
        """Append ``values``; their offset in the assembled vector."""
        a = np.asarray(values, dtype=float).reshape(-1)
        at = TAIL + self.size
        self.parts.append(a)
        self.size += a.size
        return at


def assemble(*fillers: Filler) -> np.ndarray:
    """The parameter vector with the blocks the ``fillers`` write (others zero) and their tables."""
    head = np.zeros(TAIL)
    tail = Tail()
    for fill in fillers:
        fill(head, tail)
    return np.concatenate([head, *tail.parts]) if tail.parts else head


def check_blocks(sizes: dict[str, tuple[int, int]]) -> None:
    """``ValueError`` if two blocks ``{name: (first, last)}`` overlap or one leaves its space."""
    spans = sorted(sizes.items(), key=lambda kv: kv[1][0])
    for (a, (_, a1)), (b, (b0, _)) in zip(spans, spans[1:], strict=False):
        if a1 >= b0:
            raise ValueError(f"parameter block {a} (to {a1}) overlaps block {b} (from {b0})")
    if spans and spans[-1][1][1] >= TAIL:
        raise ValueError(f"parameter block {spans[-1][0]} runs into the tables at {TAIL}")
