"""Parameter rules: declared once, in the dataclass field metadata, checked where the data is born.

Every field of a parameter dataclass (:class:`~cvpst_gym.physics.vehicle.VehicleParams`, …,
:class:`~cvpst_gym.powertrain.Powertrain`, :class:`~cvpst_gym.envs.params.EnvParams`) carries its
rule: ``mass: float = param(800.0, POSITIVE)``. The class's ``__post_init__`` calls :func:`check`,
which applies each field's rule and then the class's cross-field rules (``rc_max > rc_min`` …), so
a parameter set built in code, by ``dataclasses.replace``, from env kwargs or from YAML is checked
by the same rule and refused with the same message: one ``ValueError`` naming the field (with its
section, ``vehicle.mass``), the value and the rule, e.g. ``vehicle.mass must be > 0, got -5``.

The YAML loader (:mod:`cvpst_gym.config`) reads the same rules (:func:`rules_of`) to resolve keys
and unit suffixes, and builds the dataclass inside :func:`worded`, which lends the check its
:class:`Names`: the file name, the key as written (``idle_speed_rpm``) and the value as written.
The rule and the check are the same; only the wording of the edge is added.

A check is cheap (plain comparisons; the few curve rules evaluate the physics' own formulas in
Python on a short grid, never a compiled kernel), because ``dataclasses.replace`` runs it.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import numbers
import re
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextvars import ContextVar
from typing import Any

import numpy as np

from cvpst_gym.units import KMH_PER_MS, RAD_S_PER_RPM

__all__ = [
    "ANY",
    "EFFICIENCY",
    "FINITE",
    "NON_NEGATIVE",
    "POSITIVE",
    "Names",
    "Range",
    "Rule",
    "check",
    "choice",
    "instance",
    "integer",
    "number",
    "tuple_of",
    "param",
    "python_kernel",
    "rules_of",
    "section",
    "show",
    "worded",
]


@dataclasses.dataclass(frozen=True)
class Range:
    """An interval rule ``lo < x < hi`` (bounds None = open-ended, ``*_incl`` = closed)."""

    lo: float | None = None
    hi: float | None = None
    lo_incl: bool = False
    hi_incl: bool = False

    def ok(self, x: float) -> bool:
        """Whether ``x`` lies in the interval."""
        if self.lo is not None and not (x >= self.lo if self.lo_incl else x > self.lo):
            return False
        return self.hi is None or (x <= self.hi if self.hi_incl else x < self.hi)

    def scaled(self, factor: float) -> Range:
        """The interval in units ``factor`` times SI (``[0, 100]`` for a fraction in percent)."""
        lo = None if self.lo is None else self.lo / factor
        hi = None if self.hi is None else self.hi / factor
        return Range(lo, hi, self.lo_incl, self.hi_incl)

    @property
    def text(self) -> str:
        """The rule in words: ``be > 0``, ``be in (0, 1]``, ``be finite``."""
        if self.lo is None and self.hi is None:
            return "be finite"
        if self.hi is None:
            return f"be {'>=' if self.lo_incl else '>'} {self.lo:g}"
        if self.lo is None:
            return f"be {'<=' if self.hi_incl else '<'} {self.hi:g}"
        return f"be in {'[' if self.lo_incl else '('}{self.lo:g}, {self.hi:g}{']' if self.hi_incl else ')'}"


ANY_RANGE = Range()


@dataclasses.dataclass(frozen=True)
class Rule:
    """How one dataclass field is typed and checked.

    Attributes:
        kind: ``"float"``, ``"optional_float"``, ``"int"``, ``"choice"``, ``"floats"`` (a tuple of
            numbers), ``"torque_table"``, ``"fuel_map"``, ``"section"`` (a component dataclass of
            the powertrain), ``"instance"`` (any object of ``cls``) or ``"any_str"``.
        range: Range every number (each element, for tuples) must lie in.
        unit: Unit kind, for the YAML suffixes and the messages: ``"speed"`` (m/s),
            ``"angular_speed"`` (rad/s), ``"fraction"`` or "" (none).
        choices: Allowed strings for ``kind="choice"``.
        length: Required tuple length (None = any length >= 1).
        cls: The class (or classes) of a ``"section"``, ``"instance"`` or ``"fuel_map"`` field.
    """

    kind: str
    range: Range = ANY_RANGE
    unit: str = ""
    choices: tuple[str, ...] = ()
    length: int | None = None
    cls: type | tuple[type, ...] | None = None


def number(
    lo: float | None = None,
    hi: float | None = None,
    *,
    lo_incl: bool = False,
    hi_incl: bool = False,
    unit: str = "",
    optional: bool = False,
) -> Rule:
    """A finite number in ``(lo, hi)`` (``*_incl`` closes a bound); ``optional`` also allows None."""
    return Rule("optional_float" if optional else "float", Range(lo, hi, lo_incl, hi_incl), unit)


def tuple_of(rule: Rule | None = None, length: int | None = None) -> Rule:
    """A tuple of numbers, each meeting ``rule``'s range (None: finite), ``length`` long (None: any, >= 1)."""
    rule = rule or number()
    return Rule("floats", rule.range, rule.unit, length=length)


def integer(lo: int) -> Rule:
    """An integer (not a bool) ``>= lo``."""
    return Rule("int", Range(lo, None, lo_incl=True))


def choice(*choices: str) -> Rule:
    """One of the strings ``choices``."""
    return Rule("choice", choices=choices)


def section(cls: type) -> Rule:
    """A component of the powertrain (its own section of the YAML file), an instance of ``cls``."""
    return Rule("section", cls=cls)


def instance(*classes: type) -> Rule:
    """Any instance of one of ``classes`` (the object checks itself when it is built)."""
    return Rule("instance", cls=classes)


FINITE = number()
POSITIVE = number(0.0)
NON_NEGATIVE = number(0.0, lo_incl=True)
EFFICIENCY = number(0.0, 1.0, hi_incl=True, unit="fraction")
"""An efficiency: ``0 < η <= 1``."""
ANY = FINITE


def param(default: Any = dataclasses.MISSING, rule: Rule = FINITE, *, factory: Any = None, **kw: Any) -> Any:
    """A dataclass field that declares its rule in its metadata (the module docstring has an example).

    Args:
        default: The default value (or give ``factory``, a default factory).
        rule: The :class:`Rule` the value must meet.
        factory: Default factory, for mutable or composite defaults.
        **kw: Further :func:`dataclasses.field` arguments (``repr``, ``compare`` …).
    """
    if factory is not None:
        return dataclasses.field(default_factory=factory, metadata={"rule": rule}, **kw)
    return dataclasses.field(default=default, metadata={"rule": rule}, **kw)


def _generic_rule(default: Any) -> Rule:
    """A fallback for a field declared without a rule: type and finiteness only.

    ``tests/test_config.py`` checks that every field declares its rule; the fallback only keeps a
    field added in a concurrent edit from breaking loading.
    """
    if isinstance(default, str):
        return Rule("any_str")
    if isinstance(default, tuple):
        return tuple_of()
    if default is None:
        return number(optional=True)
    if isinstance(default, numbers.Real):
        return FINITE
    return Rule("instance", cls=object)


def declared_rule(f: dataclasses.Field[Any]) -> Rule | None:
    """The rule a field declares in its metadata, or None."""
    rule = f.metadata.get("rule")
    return rule if isinstance(rule, Rule) else None


def rules_of(cls: type) -> dict[str, Rule]:
    """The rule of every ``__init__`` field of the dataclass ``cls``, in field order."""
    out: dict[str, Rule] = {}
    for f in dataclasses.fields(cls):
        if not f.init:
            continue
        rule = declared_rule(f)
        if rule is None:
            default = f.default if f.default is not dataclasses.MISSING else None
            rule = _generic_rule(default)
        out[f.name] = rule
    return out


# --------------------------------------------------------------------------------------------
# Wording: the field, the value and the rule
# --------------------------------------------------------------------------------------------


class Names:
    """How a field, its value and its rule are worded in a message.

    The plain wording (parameters built in code) is ``section.field``, the value in SI with
    the unit for a speed. The YAML loader fills :attr:`keys` and :attr:`raw` with the keys and
    values as written in the file and sets :attr:`where` to the file name; a subclass may say a
    range in the units of a suffixed key (:meth:`factor`).
    """

    def __init__(self, cls: type, section: str, where: str | None = None) -> None:
        """Wording for the fields of ``cls``, whose section is ``section`` ("" = top level)."""
        self.cls = cls
        self.section = section
        self.where = where
        self.keys: dict[str, str] = {}
        self.raw: dict[str, Any] = {}
        self.rules = rules_of(cls)

    def key(self, field: str) -> str:
        """The field as written (``vehicle.mass``, ``engine.idle_speed_rpm``)."""
        name = self.keys.get(field, field)
        return f"{self.section}.{name}" if self.section else name

    def value(self, field: str, si_value: Any) -> str:
        """The value as written in the file, or the SI value with its unit for a speed."""
        if field in self.raw:
            return show(self.raw[field])
        unit = self.rules[field].unit if field in self.rules else ""
        if is_number(si_value) and unit == "angular_speed":
            return f"{si_value:.6g} rad/s ({si_value / RAD_S_PER_RPM:.6g} rpm)"
        if is_number(si_value) and unit == "speed":
            return f"{si_value:.6g} m/s ({si_value * KMH_PER_MS:.6g} km/h)"
        return show(si_value)

    def factor(self, field: str) -> float:
        """How many SI units one unit of the key as written is (1 for an SI key)."""
        return 1.0

    def range_text(self, field: str, rng: Range) -> str:
        """The rule's text in the units of the key as written (``[0, 100)`` for a ``_percent`` key)."""
        factor = self.factor(field)
        return rng.text if factor == 1.0 else rng.scaled(factor).text

    def error(self, text: str) -> ValueError:
        """The ``ValueError`` for ``text``, prefixed with the file name if there is one."""
        return ValueError(f"{self.where}: {text}" if self.where else text)


_WORDING: ContextVar[Names | None] = ContextVar("cvpst_gym_rules_wording", default=None)


@contextlib.contextmanager
def worded(names: Names) -> Iterator[None]:
    """Word the checks of ``names.cls`` objects built in this block with ``names`` (the YAML edge)."""
    token = _WORDING.set(names)
    try:
        yield
    finally:
        _WORDING.reset(token)


def show(x: Any) -> str:
    """A value as a message shows it (floats to 10 digits, lists in brackets, strings quoted)."""
    if isinstance(x, float):
        return f"{x:.10g}"
    if isinstance(x, (tuple, list)):
        return "[" + ", ".join(show(v) for v in x) + "]"
    return repr(x) if isinstance(x, str) else str(x)


def is_number(x: Any) -> bool:
    """A real number that is not a bool (NumPy numbers included)."""
    return isinstance(x, numbers.Real) and not isinstance(x, (bool, np.bool_))


def _number_hint(x: Any) -> str:
    if isinstance(x, str) and re.fullmatch(r"\s*[-+]?(\d+\.?\d*|\.\d+)[eE][-+]?\d+\s*", x):
        return " (PyYAML reads exponent numbers without a decimal point as strings: write e.g. 1.0e-6)"
    return ""


# --------------------------------------------------------------------------------------------
# The check
# --------------------------------------------------------------------------------------------


def check(obj: Any, section: str, cross: Callable[[Any, Names], None] | None = None) -> None:
    """Check every field of ``obj`` against its rule, then the cross-field rules ``cross``.

    Called by the dataclasses' ``__post_init__``. Inside :func:`worded` for ``type(obj)``, the
    messages use the YAML edge's wording; otherwise the plain one (``section.field``).

    Raises:
        ValueError: naming the field, the value and the rule of the first broken rule.
    """
    names = _WORDING.get()
    if names is None or names.cls is not type(obj):
        names = Names(type(obj), section)
    for name, rule in names.rules.items():
        check_field(name, getattr(obj, name), rule, names)
    if cross is not None:
        cross(obj, names)


def _check_number(field: str, x: Any, rule: Rule, names: Names) -> None:
    shown = names.value(field, x)
    what = names.key(field)
    if not is_number(x):
        raise names.error(f"{what} must be a number, got {shown} ({type(x).__name__}){_number_hint(x)}")
    if not math.isfinite(float(x)):
        raise names.error(f"{what} must be finite, got {shown}")
    if not rule.range.ok(float(x)):
        raise names.error(f"{what} must {names.range_text(field, rule.range)}, got {shown}")


def _check_floats(field: str, value: Any, rule: Rule, names: Names) -> None:
    key = names.key(field)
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
        if not is_number(x):
            raise names.error(
                f"{key} must be a list of numbers, got {names.value(field, value)}{_number_hint(x)}"
            )
        if not math.isfinite(float(x)):
            raise names.error(f"{key} must be finite, got {names.value(field, value)}")
        if not rule.range.ok(float(x)):
            raise names.error(
                f"{key} must all {names.range_text(field, rule.range)}, got {names.value(field, value)}"
            )


def _check_torque_table(field: str, value: Any, names: Names) -> None:
    key = names.key(field)
    shape_error = names.error(f"{key} must be two lists (speeds, torques) of equal length >= 2")
    if not (isinstance(value, (tuple, list)) and len(value) == 2):
        raise shape_error
    ws, ts = np.asarray(value[0], dtype=object), np.asarray(value[1], dtype=object)
    if ws.ndim != 1 or ts.ndim != 1 or ws.size != ts.size or ws.size < 2:
        raise shape_error
    for x in (*ws, *ts):
        if not is_number(x) or not math.isfinite(float(x)):
            raise names.error(f"{key} must hold finite numbers, got {show(x)}")
    if np.any(np.diff(ws.astype(float)) <= 0) or float(ws[0]) < 0:
        raise names.error(f"{key} speeds must be >= 0 and strictly increasing, got {show(list(ws))}")


def _check_object(field: str, value: Any, rule: Rule, names: Names) -> None:
    classes = rule.cls if isinstance(rule.cls, tuple) else (rule.cls,)
    if not isinstance(value, tuple(c for c in classes if c is not None)):
        wanted = " or ".join(c.__name__ for c in classes if c is not None)
        raise names.error(f"{names.key(field)} must be a {wanted}, got {type(value).__name__}")


def check_field(field: str, value: Any, rule: Rule, names: Names) -> None:
    """Type, finiteness and range of one field (SI value); ``ValueError`` worded by ``names``."""
    key = names.key(field)
    if rule.kind == "float" or (rule.kind == "optional_float" and value is not None):
        _check_number(field, value, rule, names)
    elif rule.kind == "int":
        if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Integral):
            raise names.error(f"{key} must be an integer, got {names.value(field, value)}")
        if not rule.range.ok(float(value)):
            raise names.error(f"{key} must {rule.range.text}, got {names.value(field, value)}")
    elif rule.kind == "any_str":
        if not isinstance(value, str):
            raise names.error(f"{key} must be a string, got {names.value(field, value)}")
    elif rule.kind == "choice":
        if not isinstance(value, str) or value not in rule.choices:
            allowed = ", ".join(repr(c) for c in rule.choices)
            raise names.error(f"{key} must be one of {allowed}, got {names.value(field, value)}")
    elif rule.kind == "floats":
        _check_floats(field, value, rule, names)
    elif rule.kind == "torque_table" and value is not None:
        _check_torque_table(field, value, names)
    elif rule.kind == "fuel_map" and value is not None:
        _check_object(field, value, rule, names)
        value.validate(names.where or key)
    elif rule.kind in ("section", "instance"):
        _check_object(field, value, rule, names)


def python_kernel(kernel: Callable[..., float]) -> Callable[..., float]:
    """The Python source of a compiled kernel (``py_func``), to evaluate it without Numba.

    The curve rules call the physics' own formulas this way: the same source as the simulation,
    without compiling or loading machine code while a dataclass is built.
    """
    return getattr(kernel, "py_func", kernel)
