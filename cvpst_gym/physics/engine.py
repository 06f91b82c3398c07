"""Spark-ignition engine: torque curve, part throttle, friction, fuel rate, BSFC, best-efficiency line.

Torque (thesis eq. 3-4 and 6-1): the wide-open-throttle (WOT) curve is the thesis's quadratic in
rpm, ``Te = a N² + b N + c`` with a = −0.000004, b = 0.0329, c = 92.5 (N in rpm, valid 1000 …
3500 rpm), or a table. Part throttle interpolates linearly between the motoring (friction)
torque and the WOT curve: ``Te = −Tf(ω) + u (T_wot(ω) + Tf(ω))`` for throttle ``u`` in [0, 1].

Fuel (the thesis has no fuel data, so this is the project's documented choice): a **Willans-line**
model, Guzzella & Sciarretta, *Vehicle Propulsion Systems*, 3rd ed., Springer 2013, §2.3 and
§3.2. Fuel power is proportional to indicated power,
``ṁf · H_l · e(ω) = (Te + Tf(ω)) ω``, with

* ``H_l = 42.5 MJ/kg`` lower heating value of gasoline (Heywood, *Internal Combustion Engine
  Fundamentals*, 1988, app. D),
* ``e(ω)`` the Willans (indicated) efficiency, 0.39 at its best speed, falling quadratically to
  either side (heat losses at low speed, shorter combustion time at high speed),
* ``Tf(ω)`` friction torque from the Barnes-Moss total friction mean effective pressure for SI
  engines, ``fmep = 97 + 15 (N/1000) + 5 (N/1000)²`` kPa (Heywood 1988, eq. 13.15), over a
  1.6 L displacement (sized so that the thesis's 158.65 N·m is a 12.5 bar BMEP),
* full-load enrichment: above 85 % of WOT torque the fuel rate rises linearly to +15 % at WOT
  (component protection, λ ≈ 0.87),
* idle: at idle speed the engine burns at least ``idle_fuel_rate`` (0.15 g/s ≈ 0.75 L/h), the floor
  fading out linearly by 1.2 × idle speed,
* fuel cut on overrun (throttle closed above idle) and by the rev limiter just above the redline.

The resulting map has a minimum BSFC of about 251 g/kWh near 1900 rpm and 85 % load (a flat bowl
from 1500 to 2500 rpm),
rising to 330–400 g/kWh at 20 % load and to ~280 g/kWh at full load (``cvpst fuel-map`` draws it).
A tabulated map (CSV grid of rpm × N·m → g/s) can be used instead: see :class:`FuelMapTable`.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from functools import lru_cache, partial
from pathlib import Path

import numpy as np
import numpy.typing as npt

from cvpst_gym.physics.jit import njit, njit_inline
from cvpst_gym.physics.layout import E0, Tail, assemble
from cvpst_gym.physics.vectorize import FloatArray, FloatOrArray, call
from cvpst_gym.rules import (
    EFFICIENCY,
    FINITE,
    NON_NEGATIVE,
    POSITIVE,
    Names,
    Rule,
    check,
    number,
    param,
    python_kernel,
    tuple_of,
)
from cvpst_gym.units import RAD_S_PER_RPM

_RPM = RAD_S_PER_RPM
ENGINE_SPEED = number(0.0, unit="angular_speed")
"""The rule of an engine speed: > 0, rad/s (``_rpm`` keys in YAML)."""


@dataclass(frozen=True, slots=True)
class FuelMapTable:
    """Fuel rate tabulated on a grid of engine speed × brake torque, bilinearly interpolated.

    Attributes:
        speeds: Engine speeds of the grid, rad/s, strictly increasing.
        torques: Brake torques of the grid, N·m, strictly increasing.
        fuel_rate: Fuel mass flow, kg/s, shape ``(len(speeds), len(torques))``.
    """

    speeds: tuple[float, ...]
    torques: tuple[float, ...]
    fuel_rate: tuple[tuple[float, ...], ...]

    @classmethod
    def from_csv(cls, path: str | Path) -> FuelMapTable:
        """Read a CSV whose header is ``rpm,<torque N·m>,...`` and whose cells are fuel rate g/s.

        Each row is one engine speed (rpm, first column); each further column one brake torque.
        """
        path = Path(path)
        with path.open(newline="", encoding="utf-8-sig") as fh:
            rows = [r for r in csv.reader(fh) if r and not r[0].startswith("#")]
        if len(rows) < 3 or len(rows[0]) < 3:
            raise ValueError(f"{path}: a fuel map needs a header row and >= 2 rows and >= 2 torque columns")
        try:
            torques = tuple(float(x) for x in rows[0][1:])
            speeds = tuple(float(r[0]) * _RPM for r in rows[1:])
            grid = tuple(tuple(float(x) / 1000.0 for x in r[1:]) for r in rows[1:])
        except ValueError as exc:
            raise ValueError(f"{path}: every cell must be a number ({exc})") from None
        table = cls(speeds, torques, grid)
        table.validate(str(path))
        return table

    def validate(self, where: str = "fuel map") -> None:
        """Check the grid is monotonic, rectangular, finite and non-negative."""
        s, t, f = np.asarray(self.speeds), np.asarray(self.torques), np.asarray(self.fuel_rate)
        if np.any(np.diff(s) <= 0):
            raise ValueError(f"{where}: speeds must be strictly increasing, got {self.speeds}")
        if np.any(np.diff(t) <= 0):
            raise ValueError(f"{where}: torques must be strictly increasing, got {self.torques}")
        if f.shape != (s.size, t.size):
            raise ValueError(f"{where}: fuel_rate must have shape {(s.size, t.size)}, got {f.shape}")
        if not np.all(np.isfinite(f)) or np.any(f < 0):
            raise ValueError(f"{where}: fuel_rate must be finite and >= 0")

    def __call__(self, speed: npt.ArrayLike, torque: npt.ArrayLike) -> FloatOrArray:
        """Fuel rate (kg/s) at engine speed (rad/s) and brake torque (N·m), clamped to the grid."""
        return call(_table_fuel_k, _pack_table(self), speed, torque)


@dataclass(frozen=True, slots=True)
class EngineParams:
    """Engine parameters. SI units; rpm only in the names of the thesis's coefficients."""

    idle_speed: float = param(1000.0 * _RPM, ENGINE_SPEED)
    """Idle speed ωe0, rad/s (thesis 6.1: 1000 rpm)."""
    max_speed: float = param(3500.0 * _RPM, ENGINE_SPEED)
    """Maximum operating speed ("redline") ωemax, rad/s (thesis 6.1: 3500 rpm)."""
    torque_coefficients_rpm: tuple[float, float, float] = param(
        (-0.000004, 0.0329, 92.5), tuple_of(FINITE, 3)
    )
    """WOT torque quadratic (a, b, c) in N·m with engine speed in rpm (thesis eq. 6-1)."""
    torque_table: tuple[tuple[float, ...], tuple[float, ...]] | None = param(None, Rule("torque_table"))
    """Optional WOT curve as (speeds rad/s, torques N·m), linearly interpolated; replaces the
    quadratic when given."""
    displacement: float = param(1.6e-3, POSITIVE)
    """Swept volume, m³ (assumed: makes 158.65 N·m a 12.5 bar BMEP, typical of a 1990s NA SI
    engine). Scales the friction torque."""
    fmep_coefficients_kpa: tuple[float, float, float] = param((97.0, 15.0, 5.0), tuple_of(NON_NEGATIVE, 3))
    """Total friction mep ``k0 + k1 (N/1000) + k2 (N/1000)²`` in kPa (Barnes-Moss, Heywood 1988
    eq. 13.15)."""
    willans_efficiency: float = param(0.39, EFFICIENCY)
    """Peak Willans (indicated) efficiency e (Guzzella & Sciarretta 2013, §3.2: 0.35–0.42 for SI)."""
    willans_best_speed: float = param(2200.0 * _RPM, ENGINE_SPEED)
    """Engine speed of peak Willans efficiency, rad/s (assumed)."""
    willans_speed_drop: float = param(0.12, number(0.0, 1.0, lo_incl=True, unit="fraction"))
    """Relative drop of e at ±100 % speed deviation from the best speed (quadratic, assumed)."""
    lower_heating_value: float = param(42.5e6, POSITIVE)
    """Fuel lower heating value, J/kg (gasoline; Heywood 1988, app. D)."""
    enrichment_onset: float = param(0.85, number(0.0, 1.0, unit="fraction"))
    """Fraction of WOT torque above which the mixture is enriched (assumed)."""
    enrichment_max: float = param(0.15, number(0.0, 1.0, lo_incl=True, hi_incl=True, unit="fraction"))
    """Extra fuel fraction at WOT (λ ≈ 0.87; assumed)."""
    idle_fuel_rate: float = param(0.15e-3, NON_NEGATIVE)
    """Minimum fuel rate at idle speed, kg/s (0.15 g/s ≈ 0.75 L/h, typical for 1.6 L)."""
    fuel_map: FuelMapTable | None = param(None, Rule("fuel_map", cls=FuelMapTable))
    """Optional tabulated fuel map; replaces the Willans model when given."""
    inertia: float = param(0.12, NON_NEGATIVE)
    """Engine + flywheel polar inertia Ie, kg·m² (used in the inertia model; see vehicle.py)."""
    rev_limit_margin: float = param(0.02, number(0.0, 1.0, lo_incl=True, unit="fraction"))
    """The rev limiter cuts fuel above ``max_speed · (1 + rev_limit_margin)`` (70 rpm above the
    3500 rpm redline by default, as production limiters do; assumed). Between the redline and the
    cut the engine still delivers its torque; the environments penalise it from the redline on."""
    accessory_power: float = param(300.0, NON_NEGATIVE)
    """Mechanical power the accessories (alternator, pumps) take from the crankshaft, W; the engine
    supplies it at every speed, engaged or not. 300 W: assumed electrical base load of a 1990s
    compact (lights and fan off); the thesis has none (its variant sets 0)."""

    def __post_init__(self) -> None:
        """Check every field against the rule it declares, then idle < redline and the curves."""
        check(self, "engine", _cross_engine)

    @property
    def fuel_cut_speed(self) -> float:
        """Engine speed above which the rev limiter cuts fuel, rad/s."""
        return self.max_speed * (1.0 + self.rev_limit_margin)


# The engine block of the parameter vector (:mod:`cvpst_gym.physics.layout`); E_TORQUE_AT and
# E_MAP_AT hold where the optional WOT table and fuel map start in the vector's tables.
E_A, E_B, E_C, E_IDLE, E_MAX, E_K0, E_K1, E_K2 = range(E0, E0 + 8)
E_DISPLACEMENT, E_WILLANS, E_WILLANS_SPEED, E_WILLANS_DROP, E_LHV, E_ONSET, E_ENRICH = range(E0 + 8, E0 + 15)
E_IDLE_FUEL, E_INERTIA, E_CUT, E_N_TORQUE, E_TORQUE_AT, E_MAP_AT = range(E0 + 15, E0 + 21)
E_ACCESSORY = E0 + 21


def _pack_table(table: FuelMapTable) -> np.ndarray:
    """A fuel map as ``[n_speeds, n_torques, speeds…, torques…, rates row by row…]``."""
    f = np.asarray(table.fuel_rate, dtype=float).reshape(-1)
    return np.concatenate(([len(table.speeds), len(table.torques)], table.speeds, table.torques, f))


def fill(params: EngineParams, head: np.ndarray, tail: Tail) -> None:
    """Write the engine's block (layout ``E_*``) of the parameter vector, its tables to the tail."""
    head[E_A], head[E_B], head[E_C] = params.torque_coefficients_rpm
    head[E_IDLE] = params.idle_speed
    head[E_MAX] = params.max_speed
    head[E_K0], head[E_K1], head[E_K2] = params.fmep_coefficients_kpa
    head[E_DISPLACEMENT] = params.displacement
    head[E_WILLANS] = params.willans_efficiency
    head[E_WILLANS_SPEED] = params.willans_best_speed
    head[E_WILLANS_DROP] = params.willans_speed_drop
    head[E_LHV] = params.lower_heating_value
    head[E_ONSET] = params.enrichment_onset
    head[E_ENRICH] = params.enrichment_max
    head[E_IDLE_FUEL] = params.idle_fuel_rate
    head[E_INERTIA] = params.inertia
    head[E_CUT] = params.fuel_cut_speed
    head[E_ACCESSORY] = params.accessory_power
    if params.torque_table is not None:
        ws, ts = params.torque_table
        head[E_N_TORQUE] = len(ws)
        head[E_TORQUE_AT] = tail.add(ws)
        tail.add(ts)
    if params.fuel_map is not None:
        head[E_MAP_AT] = tail.add(_pack_table(params.fuel_map))  # [ns, nt, speeds, torques, rates]


@lru_cache(maxsize=64)
def pack(params: EngineParams) -> np.ndarray:
    """A parameter vector (:mod:`cvpst_gym.physics.layout`) holding this engine."""
    return assemble(partial(fill, params))


# ---------------------------------------------------------------------------------------------
# Kernels (one operating point, plain floats)
# ---------------------------------------------------------------------------------------------


@njit_inline
def _interp_k(p: np.ndarray, xs: int, ys: int, n: int, x: float) -> float:
    """``np.interp(x, p[xs:xs+n], p[ys:ys+n])``: linear, held at the end values."""
    if x <= p[xs]:
        return p[ys]
    if x >= p[xs + n - 1]:
        return p[ys + n - 1]
    j = 0
    while p[xs + j + 1] < x:
        j += 1
    x0, x1 = p[xs + j], p[xs + j + 1]
    y0, y1 = p[ys + j], p[ys + j + 1]
    return y0 + (x - x0) * ((y1 - y0) / (x1 - x0))


@njit_inline
def _bracket_k(p: np.ndarray, start: int, n: int, x: float) -> int:
    """Index i in [0, n-2] with ``p[start+i] < x <= p[start+i+1]`` (x already clamped to the grid)."""
    i = 0
    while i < n - 2 and p[start + i + 1] < x:
        i += 1
    return i


@njit_inline
def _bilinear_k(p: np.ndarray, start: int, ns: int, nt: int, speed: float, torque: float) -> float:
    """Bilinear lookup in a fuel map stored at ``p[start:]`` (speeds, torques, rates), clamped."""
    s0 = start
    t0 = start + ns
    f0 = start + ns + nt
    x = min(max(speed, p[s0]), p[s0 + ns - 1])
    y = min(max(torque, p[t0]), p[t0 + nt - 1])
    i = _bracket_k(p, s0, ns, x)
    j = _bracket_k(p, t0, nt, y)
    wx = (x - p[s0 + i]) / (p[s0 + i + 1] - p[s0 + i])
    wy = (y - p[t0 + j]) / (p[t0 + j + 1] - p[t0 + j])
    f = f0 + i * nt + j
    return (
        p[f] * (1 - wx) * (1 - wy)
        + p[f + nt] * wx * (1 - wy)
        + p[f + 1] * (1 - wx) * wy
        + p[f + nt + 1] * wx * wy
    )


@njit
def _table_fuel_k(table: np.ndarray, speed: float, torque: float) -> float:
    return _bilinear_k(table, 2, int(table[0]), int(table[1]), speed, torque)


@njit_inline
def wot_torque_k(p: np.ndarray, speed: float) -> float:
    """Wide-open-throttle torque (N·m) at engine speed (rad/s); eq. 3-4 / 6-1 (or the table)."""
    n_table = int(p[E_N_TORQUE])
    if n_table > 0:
        at = int(p[E_TORQUE_AT])
        return _interp_k(p, at, at + n_table, n_table, speed)
    n = speed / _RPM
    return (p[E_A] * n + p[E_B]) * n + p[E_C]


@njit_inline
def friction_torque_k(p: np.ndarray, speed: float) -> float:
    """Friction (motoring) torque Tf ≥ 0, N·m, from the Barnes-Moss fmep (Heywood eq. 13.15)."""
    n = max(speed, 0.0) * (1.0 / (_RPM * 1000.0))
    fmep = ((p[E_K2] * n + p[E_K1]) * n + p[E_K0]) * 1000.0
    return fmep * (p[E_DISPLACEMENT] / (4.0 * math.pi))


@njit_inline
def engine_torque_k(p: np.ndarray, speed: float, throttle: float) -> float:
    """Brake torque ``Te = −Tf + u (T_wot + Tf)`` (N·m); above the rev limiter's cut only ``−Tf``."""
    return engine_torque_cut_k(p, speed, throttle, speed > p[E_CUT])


@njit_inline
def engine_torque_cut_k(p: np.ndarray, speed: float, throttle: float, rev_cut: bool) -> float:
    """:func:`engine_torque_k` with the rev limiter's fuel cut given (``rev_cut``: only ``−Tf``).

    The integrators hold the cut as a mode over a step and locate where it switches: it cuts at
    :attr:`EngineParams.fuel_cut_speed` and resumes at the redline (:attr:`EngineParams.max_speed`).
    """
    u = min(max(throttle, 0.0), 1.0)
    tf = friction_torque_k(p, speed)
    if rev_cut:
        return -tf
    return -tf + u * (wot_torque_k(p, speed) + tf)


@njit_inline
def willans_efficiency_k(p: np.ndarray, speed: float) -> float:
    """Willans (indicated) efficiency e(ω), quadratic in speed about its best point."""
    best = p[E_WILLANS_SPEED]
    dev = (speed - best) * (1.0 / best)
    return p[E_WILLANS] * (1.0 - p[E_WILLANS_DROP] * dev * dev)


@njit_inline
def fuel_rate_k(p: np.ndarray, speed: float, torque: float, throttle: float) -> float:
    """Fuel mass flow (kg/s) at engine speed (rad/s), brake torque (N·m) and throttle.

    ``throttle`` NaN asks for a steady operating point (throttle taken as open); a closed throttle
    above idle is overrun: fuel cut. Above the rev limiter's cut speed: fuel cut.
    """
    return fuel_rate_cut_k(p, speed, torque, throttle, max(speed, 0.0) > p[E_CUT])


@njit_inline
def fuel_rate_cut_k(p: np.ndarray, speed: float, torque: float, throttle: float, rev_cut: bool) -> float:
    """:func:`fuel_rate_k` with the rev limiter's fuel cut given (``rev_cut``: no fuel)."""
    w = max(speed, 0.0)
    at = int(p[E_MAP_AT])
    if at > 0:
        mf = _bilinear_k(p, at + 2, int(p[at]), int(p[at + 1]), w, torque)
    else:
        tf = friction_torque_k(p, w)
        indicated = max(torque + tf, 0.0) * w
        mf = indicated / (willans_efficiency_k(p, w) * p[E_LHV])
        load = torque / max(wot_torque_k(p, w), 1e-6)
        onset = p[E_ONSET]
        enrich = min(max((load - onset) * (1.0 / (1.0 - onset)), 0.0), 1.0) * p[E_ENRICH]
        mf = mf * (1.0 + enrich)
    # Idle governor floor: the full idle fuel rate at idle speed, fading out linearly by 1.2 × idle
    # so that the map stays continuous (a step here would distort the best-efficiency line).
    idle = p[E_IDLE]
    at_idle = w <= idle * 1.02
    fade = min(max((1.2 * idle - w) * (1.0 / (0.2 * idle)), 0.0), 1.0)
    mf = max(mf, p[E_IDLE_FUEL] * fade)
    cut = rev_cut
    if not math.isnan(throttle):
        cut = cut or (throttle <= 0.0 and not at_idle)
    return 0.0 if cut else mf


@njit
def _fuel_grid_k(p: np.ndarray, speed: np.ndarray, torque: np.ndarray, out: np.ndarray) -> None:
    for i in range(speed.size):
        out[i] = fuel_rate_k(p, speed[i], torque[i], np.nan)


@njit
def _wot_grid_k(p: np.ndarray, speed: np.ndarray, out: np.ndarray) -> None:
    for i in range(speed.size):
        out[i] = wot_torque_k(p, speed[i])


def _cross_engine(p: EngineParams, n: Names) -> None:
    """Idle below the redline; WOT torque and Willans efficiency positive between them.

    The curves are the kernels' own formulas, run as Python (:func:`~cvpst_gym.rules.python_kernel`)
    on a 201-point grid: cheap, and no compiled code is loaded while a dataclass is built.
    """
    if not p.max_speed > p.idle_speed:
        raise n.error(
            f"{n.key('idle_speed')} must be below {n.key('max_speed')}, got "
            f"{n.key('idle_speed')}={n.value('idle_speed', p.idle_speed)}, "
            f"{n.key('max_speed')}={n.value('max_speed', p.max_speed)}"
        )
    vector = assemble(partial(fill, p))
    w = np.linspace(p.idle_speed, p.max_speed, 201)
    wot = python_kernel(wot_torque_k)
    t = np.array([wot(vector, x) for x in w.tolist()])
    if np.any(t <= 0):
        k = int(np.argmax(t <= 0))
        src = "torque_table" if p.torque_table is not None else "torque_coefficients_rpm"
        raise n.error(
            f"{n.key(src)} must give a positive WOT torque between idle and max speed, got "
            f"{t[k]:.4g} N·m at {w[k] / RAD_S_PER_RPM:.0f} rpm"
        )
    willans = python_kernel(willans_efficiency_k)
    if min(willans(vector, p.idle_speed), willans(vector, p.max_speed)) <= 0:
        raise n.error(
            f"{n.key('willans_speed_drop')} with {n.key('willans_best_speed')} makes the Willans "
            f"efficiency <= 0 between idle and max speed, got "
            f"{n.key('willans_speed_drop')}={n.value('willans_speed_drop', p.willans_speed_drop)}"
        )


# ---------------------------------------------------------------------------------------------
# Front-ends for Python callers (floats or arrays; the kernels above do the work)
# ---------------------------------------------------------------------------------------------


def wot_torque(speed: npt.ArrayLike, params: EngineParams = EngineParams()) -> FloatOrArray:
    """Wide-open-throttle torque (N·m) at engine speed ``speed`` (rad/s); eq. 3-4 / 6-1.

    Below idle the quadratic is extrapolated, as the thesis's program does for its rigid launch;
    the table, if given, is held at its end values.
    """
    if np.size(speed) > 64:  # grids (the best-efficiency line, maps): one compiled loop
        w = np.ascontiguousarray(speed, dtype=np.float64)
        out = np.empty(w.size)
        _wot_grid_k(pack(params), w.reshape(-1), out)
        return out.reshape(w.shape)
    return call(wot_torque_k, pack(params), speed)


def friction_torque(speed: npt.ArrayLike, params: EngineParams = EngineParams()) -> FloatOrArray:
    """Friction (motoring) torque Tf ≥ 0, N·m, from the Barnes-Moss fmep (Heywood eq. 13.15)."""
    return call(friction_torque_k, pack(params), speed)


def engine_torque(
    speed: npt.ArrayLike, throttle: npt.ArrayLike, params: EngineParams = EngineParams()
) -> FloatOrArray:
    """Brake torque (N·m) at ``speed`` (rad/s) and ``throttle`` in [0, 1].

    ``Te = −Tf + u (T_wot + Tf)``: the motoring torque at closed throttle, WOT at full throttle.
    Above the rev limiter's cut (``EngineParams.fuel_cut_speed``) the engine only motors.
    """
    return call(engine_torque_k, pack(params), speed, throttle)


def willans_efficiency(speed: npt.ArrayLike, params: EngineParams = EngineParams()) -> FloatOrArray:
    """Willans (indicated) efficiency e(ω), quadratic in speed about its best point."""
    return call(willans_efficiency_k, pack(params), speed)


def fuel_rate(
    speed: npt.ArrayLike,
    torque: npt.ArrayLike,
    throttle: npt.ArrayLike | None = None,
    params: EngineParams = EngineParams(),
) -> FloatOrArray:
    """Fuel mass flow (kg/s) at engine speed (rad/s) and brake torque (N·m).

    Args:
        speed: Engine speed, rad/s.
        torque: Brake torque, N·m (negative when motoring).
        throttle: Throttle in [0, 1], or None when only a steady operating point is asked for
            (then the throttle is taken as open). A closed throttle above idle is overrun: fuel cut.
        params: Engine parameters.
    """
    p = pack(params)
    if throttle is None and (np.size(speed) > 64 or np.size(torque) > 64):  # maps and grids
        w, t = np.broadcast_arrays(np.asarray(speed, dtype=float), np.asarray(torque, dtype=float))
        out = np.empty(w.size)
        _fuel_grid_k(p, np.ascontiguousarray(w).reshape(-1), np.ascontiguousarray(t).reshape(-1), out)
        return out.reshape(w.shape)
    return call(fuel_rate_k, p, speed, torque, np.nan if throttle is None else throttle)


def bsfc(speed: npt.ArrayLike, torque: npt.ArrayLike, params: EngineParams = EngineParams()) -> FloatArray:
    """Brake specific fuel consumption, g/kWh, where the engine delivers power (else ``inf``)."""
    speed = np.asarray(speed, dtype=float)
    torque = np.asarray(torque, dtype=float)
    power = speed * torque
    mf = fuel_rate(speed, torque, None, params)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        out = mf * 3.6e9 / power
    return np.where(power > 0, out, np.inf)


@dataclass(frozen=True, slots=True)
class OperatingLine:
    """The best-efficiency operating line: for each engine power, the speed and torque of least fuel.

    Built once per engine by :func:`best_efficiency_line`; calls are array-in, array-out.

    Attributes:
        power: Engine brake power grid, W (increasing, from 0 to the maximum power).
        speed: Best engine speed for each power, rad/s.
        torque: Best brake torque for each power, N·m.
    """

    power: np.ndarray
    speed: np.ndarray
    torque: np.ndarray

    def speed_for(self, power: FloatOrArray) -> FloatOrArray:
        """Best engine speed (rad/s) for the requested brake power (W), clipped to the line."""
        return np.interp(power, self.power, self.speed)

    def torque_for(self, power: FloatOrArray) -> FloatOrArray:
        """Best brake torque (N·m) for the requested power (W), clipped to the line."""
        return np.interp(power, self.power, self.torque)


def max_power(params: EngineParams = EngineParams(), n: int = 501) -> tuple[float, float]:
    """Largest WOT power (W) between idle and redline, and the speed (rad/s) where it occurs."""
    w = np.linspace(params.idle_speed, params.max_speed, n)
    p = w * wot_torque(w, params)
    k = int(np.argmax(p))
    return float(p[k]), float(w[k])


@lru_cache(maxsize=32)
def best_efficiency_line(
    params: EngineParams = EngineParams(), n_power: int = 200, n_speed: int = 400
) -> OperatingLine:
    """Compute the least-fuel operating line between idle and redline (the CVT "E-line").

    For each power on a grid, every engine speed at which the WOT curve can deliver it is tried and
    the one with the smallest fuel rate kept. Vectorised over a (power × speed) grid. Computed once
    per engine and grid (a few ms; every cycle baseline builds one): the line's arrays are
    read-only, shared by its callers.
    """
    p_max, _ = max_power(params)
    powers = np.linspace(0.0, p_max, n_power)
    speeds = np.linspace(params.idle_speed, params.max_speed, n_speed)
    pw, sp = np.meshgrid(powers, speeds, indexing="ij")
    tq = pw / sp
    feasible = tq <= wot_torque(sp, params) + 1e-9
    mf = np.where(feasible, fuel_rate(sp, tq, None, params), np.inf)
    k = np.argmin(mf, axis=1)
    best_speed = speeds[k]
    # A monotone line is what a controller can track: where the optimum dips (only below ~1 kW,
    # where the idle floor fades out) take the lowest optimum at any higher power.
    best_speed = np.minimum.accumulate(best_speed[::-1])[::-1]
    line = OperatingLine(powers, best_speed, powers / best_speed)
    for a in (line.power, line.speed, line.torque):
        a.flags.writeable = False
    return line
