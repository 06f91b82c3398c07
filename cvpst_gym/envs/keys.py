"""Keyboard actions for :func:`gymnasium.utils.play.play`: the arrows drive the pedal and the ratio.

=====================  ==================================================================
keys                   action ``(a₀ ratio rate, a₁ pedal)``
=====================  ==================================================================
↑                      ``(0, +1)``: full throttle, ratio held
↓                      ``(0, −1)``: throttle closed (Cycle-v0: full brake), ratio held
→ / ←                  ``(−1, ·)`` / ``(+1, ·)``: variator ratio down (taller, like an
                       upshift) / up (shorter) at the full rate, with the pedal of ↑ or ↓
                       if held as well, else ``a₁ = 0`` (half throttle; Cycle-v0: coasting)
=====================  ==================================================================

No key is ``play``'s ``noop`` (default 0: ratio held, half throttle; Cycle-v0 coasting). pygame,
which ``play`` needs, is not a dependency: the key codes are pygame 2's (:data:`ARROWS`).
"""

from __future__ import annotations

import numpy as np

ARROWS = {"up": 1073741906, "down": 1073741905, "right": 1073741903, "left": 1073741904}
"""pygame 2's key codes of the arrow keys (``pygame.K_UP`` …: the SDL2 scancode ``| 1 << 30``)."""

_RATIO = {"right": -1.0, "left": 1.0}
_PEDAL = {"up": 1.0, "down": -1.0}


def keys_to_action() -> dict[tuple[int, ...], np.ndarray]:
    """Key combinations (sorted key codes) → action, for ``play(env)`` (module docstring's table)."""
    out: dict[tuple[int, ...], np.ndarray] = {}
    for pedal_key, pedal in (*_PEDAL.items(), (None, 0.0)):
        for ratio_key, rate in (*_RATIO.items(), (None, 0.0)):
            keys = tuple(sorted(ARROWS[k] for k in (pedal_key, ratio_key) if k is not None))
            if keys:
                out[keys] = np.array([rate, pedal], dtype=np.float32)
    return out
