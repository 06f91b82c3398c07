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

Validation. Every field declares its rule once, in its dataclass's field metadata
(:mod:`cvpst_gym.rules`: type, finite, range, unit kind), and each dataclass has a few cross-field
rules (``rc_max > rc_min``, ``idle_speed < max_speed``, gearbox ratios decreasing, step-up
continuity eq. 4-30 …), all checked by the dataclass's own ``__post_init__``. The loaders read
the same rules to resolve keys and unit suffixes, and build each dataclass with the file's wording
(:func:`cvpst_gym.rules.worded`), so parameters built in code (an env's kwargs) are checked exactly
like a file, by the same rule. A violation raises ``ValueError`` naming the file, the key as
written, the value and the rule, e.g. ``my_vehicle.yml: vehicle.mass must be > 0, got -5``
(built in code: ``vehicle.mass must be > 0, got -5``). A loader returns only a fully
validated object; nothing is half-loaded.
"""

from __future__ import annotations

import atexit
import contextlib
import difflib
import functools
from collections.abc import Callable, Mapping
from importlib import resources
from pathlib import Path, PurePath
from typing import Any, TypeVar

from cvpst_gym import rules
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
# The rules: the dataclasses' own (cvpst_gym.rules), worded as the file writes them
# --------------------------------------------------------------------------------------------

_COMPONENTS: dict[str, type] = {
    name: rule.cls
    for name, rule in rules.rules_of(Powertrain).items()
    if rule.kind == "section" and isinstance(rule.cls, type)
}
"""The powertrain's sections and their dataclasses (from :class:`Powertrain`'s field rules)."""
_SECTION: dict[type, str] = {cls: name for name, cls in _COMPONENTS.items()} | {Powertrain: ""}


class _Names(rules.Names):
    """The wording of a file: its name, the keys and values as written, ranges in the key's units."""

    def __init__(self, section: str, where: str | None) -> None:
        cls = next(c for c, s in _SECTION.items() if s == section)
        super().__init__(cls, section, where)

    def factor(self, field: str) -> float:
        key = self.keys.get(field, field)
        suffix = key[len(field) :] if key.startswith(field) else ""
        return _SUFFIXES[suffix][1](1.0) if suffix in _SUFFIXES else 1.0


def _recheck(obj: Any, names: rules.Names) -> None:
    """Run ``obj``'s own check again (its ``__post_init__``) with the wording ``names``."""
    with rules.worded(names):
        obj.__post_init__()


def validate(params: P, where: str | None = None) -> P:
    """Check parameters against their rules again; return them unchanged.

    A parameter dataclass checks itself when it is built, so this only re-runs that check
    (for an object altered behind its back) with ``where`` in front of the message.

    Args:
        params: A :class:`VehicleParams`, :class:`EngineParams`, :class:`CVPSTParams`,
            :class:`StepGearboxParams` or :class:`Powertrain` (its components are checked too).
        where: Prefix for the error message (a file name, or e.g. ``"CVPSTEnv kwargs"``).

    Raises:
        ValueError: naming the field, the value and the rule it breaks.
    """
    cls = type(params)
    if cls not in _SECTION:
        raise TypeError(f"validate() takes a parameter dataclass or a Powertrain, got {cls.__name__}")
    if isinstance(params, Powertrain):
        for name, comp in _COMPONENTS.items():
            value = getattr(params, name)
            if isinstance(value, comp):
                _recheck(value, rules.Names(comp, name, where))
    _recheck(params, rules.Names(cls, _SECTION[cls], where))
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


def _resolve_key(key: str, field_rules: Mapping[str, rules.Rule], names: _Names) -> tuple[str, str]:
    """Map a YAML key to (field, suffix) or raise for an unknown key / misplaced suffix."""
    if key in field_rules:
        return key, ""
    for suffix, (unit, _, kinds) in _SUFFIXES.items():
        if key.endswith(suffix) and key[: -len(suffix)] in field_rules:
            field = key[: -len(suffix)]
            if field_rules[field].unit != unit:
                raise names.error(
                    f"{names.key(key)}: the suffix {suffix} applies only to {kinds}, not to {field}"
                )
            return field, suffix
    special = {"fuel_map_csv": "fuel_map"} if "fuel_map" in field_rules else {}
    if key in special:
        return special[key], "_csv"
    known = sorted(field_rules) + (["fuel_map_csv"] if special else [])
    close = difflib.get_close_matches(key, known, n=1)
    hint = f" (did you mean {close[0]}?)" if close else ""
    raise names.error(f"unknown key {names.key(key)}{hint}; known keys: {', '.join(known)}")


def _convert(value: Any, suffix: str, field: str, rule: rules.Rule, names: _Names) -> Any:
    """Convert a YAML value to the SI value of the field (type errors are left to the rules)."""
    if suffix and suffix in _SUFFIXES:
        conv = _SUFFIXES[suffix][1]
        if rule.kind == "floats" and isinstance(value, list):
            return tuple(conv(x) if rules.is_number(x) else x for x in value)
        return conv(value) if rules.is_number(value) else value
    if rule.kind == "float" and rules.is_number(value):
        return float(value)
    if rule.kind == "floats" and isinstance(value, list):
        return tuple(float(x) if rules.is_number(x) else x for x in value)
    return value


def _torque_table(value: Any, names: _Names) -> tuple[tuple[float, ...], tuple[float, ...]] | None:
    key = names.key("torque_table")
    if value is None:
        return None
    if not isinstance(value, dict):
        raise names.error(
            f"{key} must be a mapping {{rpm: [...], torque_nm: [...]}}, got {rules.show(value)}"
        )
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
        if not isinstance(seq, list) or not all(rules.is_number(x) for x in seq):
            raise names.error(f"{key} {name} must be a list of numbers, got {rules.show(seq)}")
    factor = RAD_S_PER_RPM if "rpm" in value else 1.0
    return tuple(float(x) * factor for x in speeds), tuple(float(x) for x in torques)


def _fuel_map(value: Any, base: Path, names: _Names) -> eng.FuelMapTable | None:
    if value is None:
        return None
    if not isinstance(value, str):
        raise names.error(f"{names.key('fuel_map_csv')} must be a file path, got {rules.show(value)}")
    path = Path(value) if Path(value).is_absolute() else base / value
    if not path.is_file():
        raise names.error(f"{names.key('fuel_map_csv')}: no such file {path}")
    return eng.FuelMapTable.from_csv(path)


def _build(cls: type[P], data: Mapping[str, Any], where: str, base: Path) -> P:
    """Build one component dataclass from a flat mapping, validated."""
    section = _SECTION[cls]
    field_rules = rules.rules_of(cls)
    names = _Names(section, where)
    kwargs: dict[str, Any] = {}
    for key, value in data.items():
        field, suffix = _resolve_key(key, field_rules, names)
        if field in kwargs:
            raise names.error(f"{names.key(field)} is given twice (as {names.keys[field]} and {key})")
        names.keys[field] = key
        rule = field_rules[field]
        if rule.kind == "torque_table":
            kwargs[field] = _torque_table(value, names)
        elif rule.kind == "fuel_map":
            kwargs[field] = _fuel_map(value, base, names)
        else:
            names.raw[field] = value
            kwargs[field] = _convert(value, suffix, field, rule, names)
    with rules.worded(names):
        return cls(**kwargs)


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
                raise ValueError(f"{where}: {name}.from must be a file path, got {rules.show(ref)}")
            path = Path(ref) if Path(ref).is_absolute() else base / ref
            below = read_yaml(path)
            over = {k: v for k, v in value.items() if k != "from"}
            _check_no_double(cls, below, over, f"{where} (over {path})")
            return _build(cls, {**below, **over}, f"{where} (over {path})", path.parent)
        return _build(cls, value, where, base)
    if value is None:
        return cls()
    raise ValueError(f"{where}: {name} must be a file name or a mapping, got {rules.show(value)}")


def _check_no_double(cls: type, base: Mapping[str, Any], over: Mapping[str, Any], where: str) -> None:
    """An override may not give a field under a different spelling than its base (e.g. _rpm vs SI)."""
    field_rules = rules.rules_of(cls)
    names = _Names(_SECTION[cls], where)
    base_fields = {_resolve_key(k, field_rules, names)[0]: k for k in base}
    for k in over:
        field = _resolve_key(k, field_rules, names)[0]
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
    field_rules = rules.rules_of(Powertrain)
    names = _Names("", where)
    kwargs: dict[str, Any] = {}
    for key, value in data.items():
        field, suffix = _resolve_key(key, field_rules, names)
        if field in kwargs:
            raise names.error(f"{field} is given twice (as {names.keys[field]} and {key})")
        names.keys[field] = key
        if field_rules[field].kind == "section":
            kwargs[field] = _section(field, value, where, base)
        else:
            names.raw[field] = value
            kwargs[field] = _convert(value, suffix, field, field_rules[field], names)
    for field, override in (("transmission", transmission), ("launch", launch)):
        if override is not None:
            kwargs[field] = override
            names.keys[field] = field
            names.raw[field] = override
    # The components checked themselves against their own files; this checks the rest.
    with rules.worded(names):
        return Powertrain(**kwargs)
