"""Load the powertrain from YAML, and validate parameters however they were built.

Layout of the shipped configs, ``cvpst_gym/configs/`` (package data, found by :func:`configs_dir`
through ``importlib.resources``; :func:`shipped_config` looks a file up by name):

* one **component file** per part, a flat mapping of that dataclass's fields:
  ``vehicle.yml`` (:class:`~cvpst_gym.physics.vehicle.VehicleParams`), ``engine.yml``
  (:class:`~cvpst_gym.physics.engine.EngineParams`), ``cvpst.yml``
  (:class:`~cvpst_gym.physics.cvpst.CVPSTParams`, the overdrive redesign), ``cvpst_table63.yml``
  (the table 6-3 gear set) and ``five_speed.yml``
  (:class:`~cvpst_gym.physics.gearbox.StepGearboxParams`);
* one **composed file**, ``thesis_vehicle.yml``, for the whole
  :class:`~cvpst_gym.powertrain.Powertrain`: sections ``vehicle:``, ``engine:``, ``cvpst:``,
  ``gearbox:`` plus ``transmission``, ``launch`` and ``launch_speed`` (or ``launch_speed_rpm``).
  A section is either a file name (relative to the composed file), an inline mapping, or an
  inline mapping with ``from: file.yml`` whose keys override that file's. A missing section
  takes the dataclass defaults.

So a variant is a three-line file (``cvpst: cvpst_table63.yml``, or
``vehicle: {from: vehicle.yml, mass: 900}``) and each part can be read, tested and plotted on its
own (``cvpst fuel-map --engine engine.yml``).

Keys and units. A key is either a field name, whose value is in SI units as in the dataclass, or a
field name plus one **unit suffix**, allowed only on fields of the matching kind:

=============  ===================================  =========================================
suffix         allowed on                           conversion
=============  ===================================  =========================================
``_kmh``       vehicle speeds (``wind_speed``)      km/h → m/s, ``v / 3.6``
``_rpm``       engine speeds (``idle_speed``,       rev/min → rad/s, ``n · 2π/60``
               ``max_speed``, ``willans_best_speed``,
               ``launch_speed``)
``_percent``   fractions (efficiencies, enrichment) percent → fraction, ``x / 100``
=============  ===================================  =========================================

An exact field name always wins (``grade_percent`` and ``torque_coefficients_rpm`` are field
names, not suffixed keys). A field may be given once, with or without its suffix. Lists become
tuples (a list of numbers for a suffixed tuple field is converted element by element). Two keys
are special: ``engine.torque_table: {rpm: [...], torque_nm: [...]}`` (or ``speed:`` in rad/s) is
a tabulated WOT curve, and ``engine.fuel_map_csv: path`` (relative to the YAML file, or to
``base_dir`` for a dict) loads :meth:`~cvpst_gym.physics.engine.FuelMapTable.from_csv`. PyYAML
reads ``1e-6`` as a string: write ``1.0e-6``.

Validation. Every field has one rule in ``_RULES`` (type, finite, range, unit kind) and each
dataclass has a few cross-field rules (``rc_max > rc_min``, ``idle_speed < max_speed``, gearbox
ratios decreasing, step-up continuity eq. 4-31 …). The loaders and :func:`validate` apply the same
rules, so parameters built in code (an env's kwargs) are checked exactly like a file. A violation
raises ``ValueError`` naming the file, the key as written, the value and the rule, e.g.
``my_vehicle.yml: vehicle.mass must be > 0, got -5``. A loader returns only a fully
validated object; nothing is half-loaded.
"""

from __future__ import annotations

import atexit
import contextlib
import dataclasses
import difflib
import functools
import math
import numbers
import re
from collections.abc import Callable, Mapping, Sequence
from importlib import resources
from pathlib import Path, PurePath
from typing import Any, TypeVar

import numpy as np

from cvpst_gym.physics import cvpst as cv
from cvpst_gym.physics import engine as eng
from cvpst_gym.physics import gearbox as gb
from cvpst_gym.physics import vehicle as veh
from cvpst_gym.powertrain import Powertrain
from cvpst_gym.units import KMH_PER_MS, RAD_S_PER_RPM

__all__ = [
    "configs_dir",
    "load_cvpst",
    "load_engine",
    "load_gearbox",
    "load_powertrain",
    "load_vehicle",
    "read_yaml",
    "shipped_config",
    "shipped_configs",
    "validate",
]

Source = str | Path | Mapping[str, Any]
P = TypeVar("P")


@functools.cache
def configs_dir() -> Path:
    """The folder of the shipped configs, ``cvpst_gym/configs/`` (``importlib.resources``, never the cwd).

    A folder on the file system, because a composed file names its parts relative to itself. It
    is one for every pip-installed or editable package; a package imported from a zip is extracted
    for the life of the process (Python 3.12+, ``importlib.resources.as_file`` of a folder).
    """
    stack = contextlib.ExitStack()
    atexit.register(stack.close)
    return stack.enter_context(resources.as_file(resources.files("cvpst_gym") / "configs"))


def shipped_configs() -> list[str]:
    """File names of the shipped configs (``cvpst.yml``, …, ``ppo.yml``, ``vehicle.yml``)."""
    return sorted(p.name for p in configs_dir().glob("*.yml"))


def shipped_config(name: str | Path) -> Path | None:
    """The shipped config ``name`` means, or None: ``ppo.yml``, ``ppo`` or ``configs/ppo.yml``.

    ``configs/`` is the folder the files lived in before they became package data, as the model
    records (``config_file:`` in ``agents/models/*.yml``) and older commands name them. Any other
    folder in ``name`` makes it a path, not a name.
    """
    parts = PurePath(name).parts
    if len(parts) == 2 and parts[0] == "configs":
        parts = parts[1:]
    if len(parts) != 1:
        return None
    stem = parts[0].removesuffix(".yml")
    return configs_dir() / f"{stem}.yml" if f"{stem}.yml" in shipped_configs() else None


# --------------------------------------------------------------------------------------------
# Units at the edge
# --------------------------------------------------------------------------------------------

_SUFFIXES: dict[str, tuple[str, Callable[[float], float], str]] = {
    # suffix: (unit kind it applies to, conversion to SI, description of the kind)
    "_kmh": ("speed", lambda x: x / KMH_PER_MS, "vehicle speeds"),
    "_rpm": ("angular_speed", lambda x: x * RAD_S_PER_RPM, "engine speeds"),
    "_percent": ("fraction", lambda x: x / 100.0, "fractions"),
}


# --------------------------------------------------------------------------------------------
# The rules, one per field
# --------------------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class _Range:
    """An interval rule ``lo < x < hi`` (bounds None = open-ended, ``*_incl`` = closed)."""

    lo: float | None = None
    hi: float | None = None
    lo_incl: bool = False
    hi_incl: bool = False

    def ok(self, x: float) -> bool:
        if self.lo is not None and not (x >= self.lo if self.lo_incl else x > self.lo):
            return False
        return self.hi is None or (x <= self.hi if self.hi_incl else x < self.hi)

    @property
    def text(self) -> str:
        if self.lo is None and self.hi is None:
            return "be finite"
        if self.hi is None:
            return f"be {'>=' if self.lo_incl else '>'} {self.lo:g}"
        if self.lo is None:
            return f"be {'<=' if self.hi_incl else '<'} {self.hi:g}"
        return f"be in {'[' if self.lo_incl else '('}{self.lo:g}, {self.hi:g}{']' if self.hi_incl else ')'}"


_ANY = _Range()
_POS = _Range(lo=0.0)
_NONNEG = _Range(lo=0.0, lo_incl=True)
_EFF = _Range(lo=0.0, hi=1.0, hi_incl=True)  # 0 < efficiency <= 1
_UNIT_OPEN = _Range(lo=0.0, hi=1.0)


@dataclasses.dataclass(frozen=True)
class _Rule:
    """How one dataclass field is typed, converted and checked.

    Attributes:
        kind: ``"float"``, ``"optional_float"``, ``"choice"``, ``"floats"`` (a tuple of numbers),
            ``"torque_table"`` or ``"fuel_map"``.
        range: Range every number (each element, for tuples) must lie in.
        unit: Unit kind for the suffix rule: ``"speed"``, ``"angular_speed"``, ``"fraction"`` or "".
        choices: Allowed strings for ``kind="choice"``.
        length: Required tuple length (None = any length >= 1).
    """

    kind: str
    range: _Range = _ANY
    unit: str = ""
    choices: tuple[str, ...] = ()
    length: int | None = None


def _f(rng: _Range = _ANY, unit: str = "") -> _Rule:
    return _Rule("float", rng, unit)


def _floats(rng: _Range = _ANY, length: int | None = None, unit: str = "") -> _Rule:
    return _Rule("floats", rng, unit, length=length)


def _choice(*choices: str) -> _Rule:
    return _Rule("choice", choices=choices)


_RULES: dict[type, dict[str, _Rule]] = {
    veh.VehicleParams: {
        "mass": _f(_POS),
        "payload": _f(_NONNEG),
        "frontal_area": _f(_POS),
        "drag_coefficient": _f(_NONNEG),
        "air_density": _Rule("optional_float", _POS),
        "air_pressure": _f(_POS),
        "air_temperature": _f(_Range(lo=-273.16)),
        "wind_speed": _f(_ANY, "speed"),
        "rolling_model": _choice("constant", "linear", "pressure"),
        "rolling_coefficient": _f(_Range(lo=0.0, hi=1.0, lo_incl=True)),
        "rolling_fo": _f(_NONNEG),
        "rolling_fs": _f(_NONNEG),
        "grade_percent": _f(_ANY),
        "hitch_force": _f(_NONNEG),
        "wheel_radius": _f(_POS),
        "final_drive_ratio": _f(_POS),
        "final_drive_efficiency": _f(_EFF, "fraction"),
        "inertia_model": _choice("mass_factor", "inertias"),
        "transmission_inertia": _f(_NONNEG),
        "wheel_side_inertia": _f(_NONNEG),
        "tyre_friction": _Rule("optional_float", _POS),
        "front_weight_share": _f(_Range(lo=0.0, hi=1.0, lo_incl=True, hi_incl=True), "fraction"),
        "cg_height_ratio": _f(_NONNEG),
    },
    eng.EngineParams: {
        "idle_speed": _f(_POS, "angular_speed"),
        "max_speed": _f(_POS, "angular_speed"),
        "torque_coefficients_rpm": _floats(_ANY, 3),
        "torque_table": _Rule("torque_table"),
        "displacement": _f(_POS),
        "fmep_coefficients_kpa": _floats(_NONNEG, 3),
        "willans_efficiency": _f(_EFF, "fraction"),
        "willans_best_speed": _f(_POS, "angular_speed"),
        "willans_speed_drop": _f(_Range(lo=0.0, hi=1.0, lo_incl=True), "fraction"),
        "lower_heating_value": _f(_POS),
        "enrichment_onset": _f(_UNIT_OPEN, "fraction"),
        "enrichment_max": _f(_Range(lo=0.0, hi=1.0, lo_incl=True, hi_incl=True), "fraction"),
        "idle_fuel_rate": _f(_NONNEG),
        "fuel_map": _Rule("fuel_map"),
        "inertia": _f(_NONNEG),
        "rev_limit_margin": _f(_Range(lo=0.0, hi=1.0, lo_incl=True), "fraction"),
        "accessory_power": _f(_NONNEG),
    },
    cv.CVPSTParams: {
        "rg": _f(_POS),
        "rcg": _f(_POS),
        "rc_max": _f(_POS),
        "rc_min": _f(_POS),
        "step_up_ratios": _floats(_POS, 2),
        "step_up_efficiency": _f(_EFF, "fraction"),
        "efficiency_low": _floats(_ANY, 3),
        "efficiency_high": _floats(_ANY, 3),
        "efficiency_outside": _choice("extrapolate", "clamp"),
        "belt_torque_capacity": _f(_POS),
        "rc_rate_max": _f(_POS),
    },
    gb.StepGearboxParams: {
        "ratios": _floats(_POS),
        "efficiencies": _floats(_EFF, unit="fraction"),
    },
    Powertrain: {
        "vehicle": _Rule("section"),
        "engine": _Rule("section"),
        "cvpst": _Rule("section"),
        "gearbox": _Rule("section"),
        "transmission": _choice("cvpst", "step"),
        "launch": _choice("clutch", "rigid"),
        "launch_speed": _Rule("optional_float", _POS, "angular_speed"),
    },
}

_SECTION: dict[type, str] = {
    veh.VehicleParams: "vehicle",
    eng.EngineParams: "engine",
    cv.CVPSTParams: "cvpst",
    gb.StepGearboxParams: "gearbox",
    Powertrain: "",
}

_COMPONENTS: dict[str, type] = {
    "vehicle": veh.VehicleParams,
    "engine": eng.EngineParams,
    "cvpst": cv.CVPSTParams,
    "gearbox": gb.StepGearboxParams,
}


def _generic_rule(default: Any) -> _Rule:
    """A fallback for a field added to a dataclass before ``_RULES`` knows it: type and finiteness."""
    if isinstance(default, str):
        return _Rule("any_str")
    if isinstance(default, tuple):
        return _floats()
    if default is None:
        return _Rule("optional_float")
    return _f()


def _rules_for(cls: type) -> dict[str, _Rule]:
    """The rules of every field of ``cls``: ``_RULES``, or a generic one for a field it lacks.

    ``tests/test_config.py`` checks that ``_RULES`` names exactly the dataclass fields, so the
    fallback only keeps a concurrent edit from breaking loading.
    """
    table = _RULES[cls]
    out: dict[str, _Rule] = {}
    for f in dataclasses.fields(cls):
        if f.name in table:
            out[f.name] = table[f.name]
        else:
            default = f.default if f.default is not dataclasses.MISSING else None
            out[f.name] = _generic_rule(default)
    return out


class _Names:
    """Turns a field into the key, value and rule text the user wrote, for error messages."""

    def __init__(self, section: str, where: str | None) -> None:
        self.section = section
        self.where = where
        self.keys: dict[str, str] = {}
        self.raw: dict[str, Any] = {}
        cls = next(c for c, s in _SECTION.items() if s == section)
        self.rules = _rules_for(cls)

    def key(self, field: str) -> str:
        name = self.keys.get(field, field)
        return f"{self.section}.{name}" if self.section else name

    def value(self, field: str, si_value: Any) -> str:
        """The value as written in the file, or the SI value with its unit for a speed."""
        if field in self.raw:
            return _show(self.raw[field])
        unit = self.rules[field].unit if field in self.rules else ""
        if _is_number(si_value) and unit == "angular_speed":
            return f"{si_value:.6g} rad/s ({si_value / RAD_S_PER_RPM:.6g} rpm)"
        if _is_number(si_value) and unit == "speed":
            return f"{si_value:.6g} m/s ({si_value * KMH_PER_MS:.6g} km/h)"
        return _show(si_value)

    def range_text(self, field: str, rng: _Range) -> str:
        """The rule's text in the units of the key as written (``[0, 100)`` for a ``_percent`` key)."""
        key = self.keys.get(field, field)
        suffix = key[len(field) :] if key.startswith(field) else ""
        if suffix not in _SUFFIXES:
            return rng.text
        factor = _SUFFIXES[suffix][1](1.0)
        lo = None if rng.lo is None else rng.lo / factor
        hi = None if rng.hi is None else rng.hi / factor
        return _Range(lo, hi, rng.lo_incl, rng.hi_incl).text

    def error(self, text: str) -> ValueError:
        return ValueError(f"{self.where}: {text}" if self.where else text)


def _show(x: Any) -> str:
    if isinstance(x, float):
        return f"{x:.10g}"
    if isinstance(x, (tuple, list)):
        return "[" + ", ".join(_show(v) for v in x) + "]"
    return repr(x) if isinstance(x, str) else str(x)


def _is_number(x: Any) -> bool:
    return isinstance(x, numbers.Real) and not isinstance(x, (bool, np.bool_))


def _number_hint(x: Any) -> str:
    if isinstance(x, str) and re.fullmatch(r"\s*[-+]?(\d+\.?\d*|\.\d+)[eE][-+]?\d+\s*", x):
        return " (PyYAML reads exponent numbers without a decimal point as strings: write e.g. 1.0e-6)"
    return ""


def _check_number(field: str, x: Any, rule: _Rule, names: _Names) -> None:
    shown = names.value(field, x)
    what = names.key(field)
    if not _is_number(x):
        raise names.error(f"{what} must be a number, got {shown} ({type(x).__name__}){_number_hint(x)}")
    if not math.isfinite(float(x)):
        raise names.error(f"{what} must be finite, got {shown}")
    if not rule.range.ok(float(x)):
        raise names.error(f"{what} must {names.range_text(field, rule.range)}, got {shown}")


def _check_field(field: str, value: Any, rule: _Rule, names: _Names) -> None:
    """Type, finiteness and range of one field (SI value)."""
    key = names.key(field)
    if rule.kind == "float":
        _check_number(field, value, rule, names)
    elif rule.kind == "optional_float":
        if value is not None:
            _check_number(field, value, rule, names)
    elif rule.kind == "any_str":
        if not isinstance(value, str):
            raise names.error(f"{key} must be a string, got {names.value(field, value)}")
    elif rule.kind == "choice":
        if not isinstance(value, str) or value not in rule.choices:
            allowed = ", ".join(repr(c) for c in rule.choices)
            raise names.error(f"{key} must be one of {allowed}, got {names.value(field, value)}")
    elif rule.kind == "floats":
        if isinstance(value, (str, bytes, Mapping)) or not isinstance(value, (Sequence, np.ndarray)):
            raise names.error(f"{key} must be a list of numbers, got {names.value(field, value)}")
        seq = list(value)
        if rule.length is not None and len(seq) != rule.length:
            raise names.error(
                f"{key} must have {rule.length} numbers, got {len(seq)}: {names.value(field, value)}"
            )
        if not seq:
            raise names.error(f"{key} must not be empty")
        for x in seq:
            if not _is_number(x):
                raise names.error(
                    f"{key} must be a list of numbers, got {names.value(field, value)}{_number_hint(x)}"
                )
            if not math.isfinite(float(x)):
                raise names.error(f"{key} must be finite, got {names.value(field, value)}")
            if not rule.range.ok(float(x)):
                raise names.error(
                    f"{key} must all {names.range_text(field, rule.range)}, got {names.value(field, value)}"
                )
    elif rule.kind == "torque_table":
        if value is None:
            return
        ok = isinstance(value, (tuple, list)) and len(value) == 2
        ws, ts = (np.asarray(value[0], dtype=object), np.asarray(value[1], dtype=object)) if ok else (0, 0)
        if not ok or ws.ndim != 1 or ts.ndim != 1 or ws.size != ts.size or ws.size < 2:
            raise names.error(f"{key} must be two lists (speeds, torques) of equal length >= 2")
        for x in (*ws, *ts):
            if not _is_number(x) or not math.isfinite(float(x)):
                raise names.error(f"{key} must hold finite numbers, got {_show(x)}")
        if np.any(np.diff(ws.astype(float)) <= 0) or float(ws[0]) < 0:
            raise names.error(f"{key} speeds must be >= 0 and strictly increasing, got {_show(list(ws))}")
    elif rule.kind == "fuel_map":
        if value is None:
            return
        if not isinstance(value, eng.FuelMapTable):
            raise names.error(f"{key} must be a FuelMapTable, got {type(value).__name__}")
        value.validate(names.where or key)


# --------------------------------------------------------------------------------------------
# Cross-field rules
# --------------------------------------------------------------------------------------------


def _cross_vehicle(p: veh.VehicleParams, n: _Names) -> None:
    """No cross-field rules beyond the per-field ones for the vehicle."""


def _cross_engine(p: eng.EngineParams, n: _Names) -> None:
    if not p.max_speed > p.idle_speed:
        raise n.error(
            f"{n.key('idle_speed')} must be below {n.key('max_speed')}, got "
            f"{n.key('idle_speed')}={n.value('idle_speed', p.idle_speed)}, "
            f"{n.key('max_speed')}={n.value('max_speed', p.max_speed)}"
        )
    w = np.linspace(p.idle_speed, p.max_speed, 201)
    t = eng.wot_torque(w, p)
    if np.any(t <= 0):
        k = int(np.argmax(t <= 0))
        src = "torque_table" if p.torque_table is not None else "torque_coefficients_rpm"
        raise n.error(
            f"{n.key(src)} must give a positive WOT torque between idle and max speed, got "
            f"{t[k]:.4g} N·m at {w[k] / RAD_S_PER_RPM:.0f} rpm"
        )
    e = eng.willans_efficiency(np.array([p.idle_speed, p.max_speed]), p)
    if np.any(e <= 0):
        raise n.error(
            f"{n.key('willans_speed_drop')} with {n.key('willans_best_speed')} makes the Willans "
            f"efficiency <= 0 between idle and max speed, got "
            f"{n.key('willans_speed_drop')}={n.value('willans_speed_drop', p.willans_speed_drop)}"
        )


def _cross_cvpst(p: cv.CVPSTParams, n: _Names) -> None:
    if not p.rc_max > p.rc_min:
        raise n.error(
            f"{n.key('rc_max')} must exceed {n.key('rc_min')}, got "
            f"rc_max={_show(p.rc_max)}, rc_min={_show(p.rc_min)}"
        )
    rst1, rst2 = p.step_up_ratios
    if not rst1 > rst2:
        raise n.error(
            f"{n.key('step_up_ratios')} must be decreasing (first step-up gear the lower gear), "
            f"got {_show(list(p.step_up_ratios))}"
        )
    rt_max = float(cv.cvpst_ratio(p.rc_max, p.rg, p.rcg))
    rt_min = float(cv.cvpst_ratio(p.rc_min, p.rg, p.rcg))
    need = rst1 * rt_min / rt_max
    if rst2 < need * (1.0 - 1e-9):
        raise n.error(
            f"{n.key('step_up_ratios')} must meet step-up continuity rst2 >= rst1·rtmin/rtmax "
            f"(eq. 4-31) = {need:.6g} (rtmin={rt_min:.6g}, rtmax={rt_max:.6g}), got rst2={_show(rst2)}; "
            "the thesis program raises rst2 to that value"
        )
    rc = np.linspace(p.rc_min, p.rc_max, 201)
    if p.efficiency_outside == "clamp":
        rc = np.clip(rc, 0.5, 2.0)
    lo, hi = p.efficiency_low, p.efficiency_high
    eta = np.where(rc <= 1.0, (lo[0] * rc + lo[1]) * rc + lo[2], (hi[0] * rc + hi[1]) * rc + hi[2])
    if np.any(eta <= 0) or np.any(eta > 100.0 + 1e-9):
        k = int(np.argmax((eta <= 0) | (eta > 100.0 + 1e-9)))
        raise n.error(
            f"{n.key('efficiency_low')}/{n.key('efficiency_high')} must give an efficiency in (0, 100] % "
            f"between rc_min and rc_max, got {eta[k]:.4g} % at rc={rc[k]:.4g}"
        )


def _cross_gearbox(p: gb.StepGearboxParams, n: _Names) -> None:
    r = np.asarray(p.ratios, dtype=float)
    if np.any(np.diff(r) >= 0):
        raise n.error(f"{n.key('ratios')} must be strictly decreasing (first to top), got {_show(list(r))}")
    if len(p.efficiencies) != len(p.ratios):
        raise n.error(
            f"{n.key('efficiencies')} must have one value per gear ({len(p.ratios)}), "
            f"got {len(p.efficiencies)}: {_show(list(p.efficiencies))}"
        )


def _cross_powertrain(p: Powertrain, n: _Names) -> None:
    if p.launch_speed is not None and not p.launch_speed < p.engine.max_speed:
        raise n.error(
            f"{n.key('launch_speed')} must be below engine.max_speed "
            f"({p.engine.max_speed / RAD_S_PER_RPM:.6g} rpm), got {n.value('launch_speed', p.launch_speed)}"
        )


_CROSS: dict[type, Callable[[Any, _Names], None]] = {
    veh.VehicleParams: _cross_vehicle,
    eng.EngineParams: _cross_engine,
    cv.CVPSTParams: _cross_cvpst,
    gb.StepGearboxParams: _cross_gearbox,
    Powertrain: _cross_powertrain,
}


def _validate(obj: Any, names: _Names) -> None:
    cls = type(obj)
    rules = _rules_for(cls)
    for name, rule in rules.items():
        value = getattr(obj, name)
        if rule.kind == "section":
            if not isinstance(value, _COMPONENTS[name]):
                raise names.error(
                    f"{name} must be a {_COMPONENTS[name].__name__}, got {type(value).__name__}"
                )
            _validate(value, _Names(name, names.where))
        else:
            _check_field(name, value, rule, names)
    _CROSS[cls](obj, names)


def validate(params: P, where: str | None = None) -> P:
    """Check parameters against the same rules the YAML loaders apply; return them unchanged.

    Args:
        params: A :class:`VehicleParams`, :class:`EngineParams`, :class:`CVPSTParams`,
            :class:`StepGearboxParams` or :class:`Powertrain` (its components are checked too).
        where: Prefix for the error message (a file name, or e.g. ``"CVPSTEnv kwargs"``).

    Raises:
        ValueError: naming the field, the value and the rule it breaks.
    """
    cls = type(params)
    if cls not in _RULES:
        raise TypeError(f"validate() takes a parameter dataclass or a Powertrain, got {cls.__name__}")
    _validate(params, _Names(_SECTION[cls], where))
    return params


# --------------------------------------------------------------------------------------------
# YAML → dataclasses
# --------------------------------------------------------------------------------------------


def read_yaml(path: str | Path) -> dict[str, Any]:
    """Read a YAML mapping with ``yaml.safe_load``; ``ValueError`` naming the file on any problem."""
    import yaml

    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ValueError(f"{path}: no such file") from None
    except OSError as exc:
        raise ValueError(f"{path}: cannot read ({exc.strerror or exc})") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ValueError(f"{path}: not valid YAML: {exc}") from None
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise ValueError(f"{path}: must hold a mapping of keys to values, got {type(data).__name__}")
    for k in data:
        if not isinstance(k, str):
            raise ValueError(f"{path}: keys must be strings, got {k!r}")
    return data


def _source(source: Source, base_dir: str | Path | None) -> tuple[dict[str, Any], str, Path]:
    """The mapping, the name used in messages, and the folder relative paths are taken from."""
    if isinstance(source, Mapping):
        where = "config"
        base = Path(base_dir) if base_dir is not None else configs_dir()
        return dict(source), where, base
    path = Path(source)
    return read_yaml(path), str(path), path.parent


def _resolve_key(key: str, rules: Mapping[str, _Rule], names: _Names) -> tuple[str, str]:
    """Map a YAML key to (field, suffix) or raise for an unknown key / misplaced suffix."""
    if key in rules:
        return key, ""
    for suffix, (unit, _, kinds) in _SUFFIXES.items():
        if key.endswith(suffix) and key[: -len(suffix)] in rules:
            field = key[: -len(suffix)]
            if rules[field].unit != unit:
                raise names.error(
                    f"{names.key(key)}: the suffix {suffix} applies only to {kinds}, not to {field}"
                )
            return field, suffix
    special = {"fuel_map_csv": "fuel_map"} if "fuel_map" in rules else {}
    if key in special:
        return special[key], "_csv"
    known = sorted(rules) + (["fuel_map_csv"] if special else [])
    close = difflib.get_close_matches(key, known, n=1)
    hint = f" (did you mean {close[0]}?)" if close else ""
    raise names.error(f"unknown key {names.key(key)}{hint}; known keys: {', '.join(known)}")


def _convert(value: Any, suffix: str, field: str, rule: _Rule, names: _Names) -> Any:
    """Convert a YAML value to the SI value of the field (type errors are left to the rules)."""
    if suffix and suffix in _SUFFIXES:
        conv = _SUFFIXES[suffix][1]
        if rule.kind == "floats" and isinstance(value, list):
            return tuple(conv(x) if _is_number(x) else x for x in value)
        return conv(value) if _is_number(value) else value
    if rule.kind == "float" and _is_number(value):
        return float(value)
    if rule.kind == "floats" and isinstance(value, list):
        return tuple(float(x) if _is_number(x) else x for x in value)
    return value


def _torque_table(value: Any, names: _Names) -> tuple[tuple[float, ...], tuple[float, ...]] | None:
    key = names.key("torque_table")
    if value is None:
        return None
    if not isinstance(value, dict):
        raise names.error(f"{key} must be a mapping {{rpm: [...], torque_nm: [...]}}, got {_show(value)}")
    allowed = {"rpm", "speed", "torque_nm", "torque"}
    extra = set(value) - allowed
    if extra:
        raise names.error(
            f"unknown key {key}.{sorted(extra)[0]}; known keys: rpm or speed, torque_nm or torque"
        )
    if ("rpm" in value) == ("speed" in value) or ("torque_nm" in value) == ("torque" in value):
        raise names.error(f"{key} needs exactly one of rpm/speed and one of torque_nm/torque")
    speeds = value.get("rpm", value.get("speed"))
    torques = value.get("torque_nm", value.get("torque"))
    for name, seq in (("speeds", speeds), ("torques", torques)):
        if not isinstance(seq, list) or not all(_is_number(x) for x in seq):
            raise names.error(f"{key} {name} must be a list of numbers, got {_show(seq)}")
    factor = RAD_S_PER_RPM if "rpm" in value else 1.0
    return tuple(float(x) * factor for x in speeds), tuple(float(x) for x in torques)


def _fuel_map(value: Any, base: Path, names: _Names) -> eng.FuelMapTable | None:
    if value is None:
        return None
    if not isinstance(value, str):
        raise names.error(f"{names.key('fuel_map_csv')} must be a file path, got {_show(value)}")
    path = Path(value) if Path(value).is_absolute() else base / value
    if not path.is_file():
        raise names.error(f"{names.key('fuel_map_csv')}: no such file {path}")
    return eng.FuelMapTable.from_csv(path)


def _build(cls: type[P], data: Mapping[str, Any], where: str, base: Path) -> P:
    """Build one component dataclass from a flat mapping, validated."""
    section = _SECTION[cls]
    rules = _rules_for(cls)
    names = _Names(section, where)
    kwargs: dict[str, Any] = {}
    for key, value in data.items():
        field, suffix = _resolve_key(key, rules, names)
        if field in kwargs:
            raise names.error(f"{names.key(field)} is given twice (as {names.keys[field]} and {key})")
        names.keys[field] = key
        rule = rules[field]
        if rule.kind == "torque_table":
            kwargs[field] = _torque_table(value, names)
        elif rule.kind == "fuel_map":
            kwargs[field] = _fuel_map(value, base, names)
        else:
            names.raw[field] = value
            kwargs[field] = _convert(value, suffix, field, rule, names)
    obj = cls(**kwargs)
    _validate(obj, names)
    return obj


def _component(cls: type[P], source: Source, base_dir: str | Path | None = None) -> P:
    data, where, base = _source(source, base_dir)
    return _build(cls, data, where, base)


def load_vehicle(source: Source, base_dir: str | Path | None = None) -> veh.VehicleParams:
    """Load :class:`VehicleParams` from a component YAML file (e.g. the shipped ``vehicle.yml``) or dict."""
    return _component(veh.VehicleParams, source, base_dir)


def load_engine(source: Source, base_dir: str | Path | None = None) -> eng.EngineParams:
    """Load :class:`EngineParams` from a component YAML file (e.g. the shipped ``engine.yml``) or dict.

    ``base_dir`` is where a relative ``fuel_map_csv`` of a dict is looked for (default: :func:`configs_dir`).
    """
    return _component(eng.EngineParams, source, base_dir)


def load_cvpst(source: Source, base_dir: str | Path | None = None) -> cv.CVPSTParams:
    """Load :class:`CVPSTParams` from a component YAML file (e.g. the shipped ``cvpst.yml``) or dict."""
    return _component(cv.CVPSTParams, source, base_dir)


def load_gearbox(source: Source, base_dir: str | Path | None = None) -> gb.StepGearboxParams:
    """Load :class:`StepGearboxParams` from a component YAML file (the shipped ``five_speed.yml``) or dict."""
    return _component(gb.StepGearboxParams, source, base_dir)


def _section(name: str, value: Any, where: str, base: Path) -> Any:
    cls = _COMPONENTS[name]
    if isinstance(value, str):  # a file, relative to the composed file
        path = Path(value) if Path(value).is_absolute() else base / value
        return _component(cls, path)
    if isinstance(value, dict):
        if "from" in value:
            ref = value["from"]
            if not isinstance(ref, str):
                raise ValueError(f"{where}: {name}.from must be a file path, got {_show(ref)}")
            path = Path(ref) if Path(ref).is_absolute() else base / ref
            below = read_yaml(path)
            over = {k: v for k, v in value.items() if k != "from"}
            _check_no_double(cls, below, over, f"{where} (over {path})")
            return _build(cls, {**below, **over}, f"{where} (over {path})", path.parent)
        return _build(cls, value, where, base)
    if value is None:
        return cls()
    raise ValueError(f"{where}: {name} must be a file name or a mapping, got {_show(value)}")


def _check_no_double(cls: type, base: Mapping[str, Any], over: Mapping[str, Any], where: str) -> None:
    """An override may not give a field under a different spelling than its base (e.g. _rpm vs SI)."""
    rules = _rules_for(cls)
    names = _Names(_SECTION[cls], where)
    base_fields = {_resolve_key(k, rules, names)[0]: k for k in base}
    for k in over:
        field = _resolve_key(k, rules, names)[0]
        if field in base_fields and base_fields[field] != k:
            raise names.error(
                f"{names.key(k)} overrides {base_fields[field]} of the base file: use the same key"
            )


def load_powertrain(
    source: Source | None = None,
    transmission: str | None = None,
    launch: str | None = None,
    base_dir: str | Path | None = None,
) -> Powertrain:
    """Load a :class:`Powertrain` from a composed YAML file or dict (module docstring).

    Args:
        source: Composed file (default shipped ``thesis_vehicle.yml``) or a mapping with sections
            ``vehicle``, ``engine``, ``cvpst``, ``gearbox`` (each a file name, a mapping, or a
            mapping with ``from:``) and the keys ``transmission``, ``launch``, ``launch_speed`` /
            ``launch_speed_rpm``.
        transmission: Override of the file's ``transmission`` ("cvpst" or "step").
        launch: Override of the file's ``launch`` ("clutch" or "rigid").
        base_dir: Folder for relative file names in a mapping (default :func:`configs_dir`).

    Raises:
        ValueError: naming the file, key, value and rule of the first problem found.
    """
    if source is None:
        source = configs_dir() / "thesis_vehicle.yml"
    data, where, base = _source(source, base_dir)
    rules = _rules_for(Powertrain)
    names = _Names("", where)
    kwargs: dict[str, Any] = {}
    for key, value in data.items():
        field, suffix = _resolve_key(key, rules, names)
        if field in kwargs:
            raise names.error(f"{field} is given twice (as {names.keys[field]} and {key})")
        names.keys[field] = key
        if rules[field].kind == "section":
            kwargs[field] = _section(field, value, where, base)
        else:
            names.raw[field] = value
            kwargs[field] = _convert(value, suffix, field, rules[field], names)
    for field, override in (("transmission", transmission), ("launch", launch)):
        if override is not None:
            kwargs[field] = override
            names.keys[field] = field
            names.raw[field] = override
    for field in ("transmission", "launch"):
        if field in kwargs:
            _check_field(field, kwargs[field], rules[field], names)
    if "launch_speed" in kwargs:
        _check_field("launch_speed", kwargs["launch_speed"], rules["launch_speed"], names)
    pt = Powertrain(**kwargs)
    # Components were validated against their own files; this checks the cross-component rules.
    _CROSS[Powertrain](pt, names)
    return pt
