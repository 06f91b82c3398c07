"""Gear sizing for a designed CVPST: tooth counts and pitch diameters (thesis table 6-3).

Pitch diameters are in inches, as in table 6-3 (the diametral pitch is teeth per inch of pitch
diameter).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

__all__ = ["Gear", "GearSizing", "size_gears", "teeth_for_pitch_diameter"]


def _check_finite(name: str, value: Any, unit: str = "") -> None:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"{name} must be a number, got {name}={value!r}")
    if not math.isfinite(value):
        raise ValueError(f"{name} must be finite, got {name}={value}{unit}")


def _check_positive_finite(name: str, value: Any, unit: str = "") -> None:
    _check_finite(name, value, unit)
    if value <= 0:
        raise ValueError(f"{name} must be positive, got {name}={value}{unit}")


def _check_teeth(name: str, value: Any) -> None:
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise ValueError(f"{name} must be a whole number of teeth >= 1, got {name}={value!r}")


def _round_half_up(x: float) -> int:
    return math.floor(x + 0.5)


def teeth_for_pitch_diameter(pitch_diameter_in: float, diametral_pitch: float) -> int:
    """Number of teeth for a pitch diameter: ``N = pd · d`` (table 6-3), rounded to an integer.

    Args:
        pitch_diameter_in: pitch diameter, inches.
        diametral_pitch: teeth per inch of pitch diameter.

    Raises:
        ValueError: if the diameter is not (to 0.05 tooth) a whole number of teeth at this pitch.
    """
    _check_positive_finite("pitch_diameter_in", pitch_diameter_in)
    _check_positive_finite("diametral_pitch", diametral_pitch)
    exact = pitch_diameter_in * diametral_pitch
    teeth = _round_half_up(exact)
    if teeth < 1 or abs(exact - teeth) > 0.05:
        raise ValueError(
            "pitch_diameter_in times diametral_pitch must be a whole number of teeth, got "
            f"pitch_diameter_in={pitch_diameter_in}, diametral_pitch={diametral_pitch} "
            f"({exact:.3f} teeth)"
        )
    return teeth


@dataclass(frozen=True, slots=True)
class Gear:
    """One gear: teeth and diametral pitch; pitch diameter ``d = N / pd`` (table 6-3)."""

    name: str
    """Gear name, in table 6-3's words."""
    teeth: int
    """Number of teeth."""
    diametral_pitch: float
    """Diametral pitch pd, teeth per inch of pitch diameter."""

    @property
    def pitch_diameter_in(self) -> float:
        """Pitch diameter, inches (``teeth / diametral_pitch``)."""
        return self.teeth / self.diametral_pitch

    @property
    def pitch_diameter(self) -> float:
        """Pitch diameter, m."""
        return self.pitch_diameter_in * 0.0254

    def to_dict(self) -> dict[str, Any]:
        """JSON-able dict: name, teeth, diametral pitch and pitch diameter (in)."""
        return {
            "name": self.name,
            "teeth": self.teeth,
            "diametral_pitch": self.diametral_pitch,
            "pitch_diameter_in": self.pitch_diameter_in,
        }


@dataclass(frozen=True, slots=True)
class GearSizing:
    """Gear sizes of a CVPST with its two-set step-up gearbox (table 6-3, plus the planets).

    Ratios follow the thesis: ``rg = sun / ring``, ``rcg = counter-shaft / control`` (eq. 4-1),
    step-up ``rst = driven / drive`` (input over output speed: table 6-3's 28/18 = 1.556 and
    15/31 = 0.484).
    """

    sun: Gear
    planet: Gear
    ring: Gear
    counter_shaft: Gear
    control: Gear
    step_up_1_drive: Gear
    step_up_1_driven: Gear
    step_up_2_drive: Gear
    step_up_2_driven: Gear

    @property
    def rg(self) -> float:
        """Sun/ring ratio given by the integer teeth."""
        return self.sun.teeth / self.ring.teeth

    @property
    def rcg(self) -> float:
        """Counter-shaft/control ratio given by the integer teeth."""
        return self.counter_shaft.teeth / self.control.teeth

    @property
    def rst1(self) -> float:
        """First step-up ratio (driven/drive) given by the integer teeth."""
        return self.step_up_1_driven.teeth / self.step_up_1_drive.teeth

    @property
    def rst2(self) -> float:
        """Second step-up ratio (driven/drive) given by the integer teeth."""
        return self.step_up_2_driven.teeth / self.step_up_2_drive.teeth

    def gears(self) -> tuple[Gear, ...]:
        """All gears in table 6-3's order (the planet, not in the table, after the ring)."""
        return (
            self.sun,
            self.ring,
            self.planet,
            self.counter_shaft,
            self.control,
            self.step_up_1_drive,
            self.step_up_1_driven,
            self.step_up_2_drive,
            self.step_up_2_driven,
        )

    def to_dict(self) -> dict[str, Any]:
        """JSON-able dict of every gear and the ratios the integer teeth give."""
        keys = (
            "sun",
            "ring",
            "planet",
            "counter_shaft",
            "control",
            "step_up_1_drive",
            "step_up_1_driven",
            "step_up_2_drive",
            "step_up_2_driven",
        )
        out: dict[str, Any] = {k: g.to_dict() for k, g in zip(keys, self.gears(), strict=True)}
        out["ratios"] = {"rg": self.rg, "rcg": self.rcg, "rst1": self.rst1, "rst2": self.rst2}
        return out


def _step_up_pair(ratio: float, pinion_teeth: int, pitch: float, label: str) -> tuple[Gear, Gear]:
    """Drive and driven gear for ``ratio = driven / drive``; the smaller gear has ``pinion_teeth``."""
    if ratio >= 1.0:
        drive, driven = pinion_teeth, _round_half_up(ratio * pinion_teeth)
    else:
        drive, driven = _round_half_up(pinion_teeth / ratio), pinion_teeth
    return Gear(f"{label} drive", drive, pitch), Gear(f"{label} driven", driven, pitch)


def size_gears(
    rg: float,
    rcg: float,
    rst1: float,
    rst2: float,
    *,
    ring_teeth: int = 100,
    control_teeth: int = 56,
    step_up_pinion_teeth: tuple[int, int] = (18, 15),
    planetary_diametral_pitch: float = 4.0,
    step_up_diametral_pitch: float = 3.0,
) -> GearSizing:
    """Integer teeth and pitch diameters for the designed ratios (table 6-3).

    Rounding rule: the gear whose size is given keeps it and its mate gets the nearest whole
    number of teeth to the exact ratio (halves round up), except the sun, which is the nearest
    tooth count of the same parity as the ring (ties go to the smaller sun) so that the planet,
    ``(ring − sun) / 2`` teeth, is a whole gear. For each step-up set the *pinion* (the smaller
    gear: the drive gear when ``rst ≥ 1``, the driven gear when ``rst < 1``) is given. The
    defaults are table 6-3's sizes: ring 100, control 56, step-up pinions 18 and 15, pd 4 and 3.
    ``size_gears(0.28, 0.571, 1.556, 0.484)`` reproduces table 6-3.

    Args:
        rg: sun/ring ratio.
        rcg: counter-shaft/control ratio.
        rst1: first step-up ratio (driven/drive).
        rst2: second step-up ratio (driven/drive).
        ring_teeth: ring gear teeth.
        control_teeth: control gear teeth (the gear on the ring carrier side).
        step_up_pinion_teeth: teeth of the smaller gear of step-up sets 1 and 2.
        planetary_diametral_pitch: pd of the planetary train and the counter-shaft/control pair,
            teeth per inch.
        step_up_diametral_pitch: pd of the step-up sets, teeth per inch.

    Raises:
        ValueError: if a ratio or size is not positive and finite, or a gear would get fewer than
            one tooth (or the sun would not fit inside the ring).
    """
    for name, value in (("rg", rg), ("rcg", rcg), ("rst1", rst1), ("rst2", rst2)):
        _check_positive_finite(name, value)
    _check_teeth("ring_teeth", ring_teeth)
    _check_teeth("control_teeth", control_teeth)
    if len(step_up_pinion_teeth) != 2:
        raise ValueError(f"step_up_pinion_teeth must hold two tooth counts, got {step_up_pinion_teeth!r}")
    for teeth in step_up_pinion_teeth:
        _check_teeth("step_up_pinion_teeth", teeth)
    _check_positive_finite("planetary_diametral_pitch", planetary_diametral_pitch)
    _check_positive_finite("step_up_diametral_pitch", step_up_diametral_pitch)

    pd_p, pd_s = planetary_diametral_pitch, step_up_diametral_pitch
    target = rg * ring_teeth
    # Nearest count with the ring's parity: candidates one parity step either side of floor.
    low = math.floor(target)
    if (ring_teeth - low) % 2:
        low -= 1
    sun = low if target - low <= low + 2 - target else low + 2
    planet = (ring_teeth - sun) // 2
    if sun < 1 or planet < 1:
        raise ValueError(
            f"rg={rg} with ring_teeth={ring_teeth} gives sun={sun}, planet={planet} teeth; "
            "both need at least one tooth (rg must be well inside 0 … 1)"
        )
    counter_shaft = _round_half_up(rcg * control_teeth)
    if counter_shaft < 1:
        raise ValueError(
            f"rcg={rcg} with control_teeth={control_teeth} gives a counter-shaft gear with "
            f"{counter_shaft} teeth; it needs at least one"
        )
    s1 = _step_up_pair(rst1, step_up_pinion_teeth[0], pd_s, "step-up set 1")
    s2 = _step_up_pair(rst2, step_up_pinion_teeth[1], pd_s, "step-up set 2")
    return GearSizing(
        sun=Gear("sun", sun, pd_p),
        planet=Gear("planet", planet, pd_p),
        ring=Gear("ring", ring_teeth, pd_p),
        counter_shaft=Gear("counter-shaft", counter_shaft, pd_p),
        control=Gear("control", control_teeth, pd_p),
        step_up_1_drive=s1[0],
        step_up_1_driven=s1[1],
        step_up_2_drive=s2[0],
        step_up_2_driven=s2[1],
    )
