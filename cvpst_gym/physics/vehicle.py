"""Longitudinal vehicle: road loads and the equation of motion (thesis chapter 3).

Newton (eq. 3-17): ``M a = Fx − Rx − DA − Rhx − W sin θ``. The tractive force ``Fx`` comes from the
engine through the transmission; how the rotating inertias enter is chosen by
``VehicleParams.inertia_model``:

``"mass_factor"`` (the thesis's own program, eq. 3-19 … 3-21)
    ``k M a = Te rtf η / r − R`` with Gillespie's ``k = 1.04 + 0.0025 rtf²``. The engine inertia is
    always counted as if it accelerated with the wheels, even when the ratio changes.

``"inertias"`` (physically consistent, the default for the environments)
    The engine speed is ``ωe = rtf V / r`` (eq. 3-5), so
    ``ω̇e = (rtf a + ṙtf V) / r``. The input shaft delivers ``Te − I_in ω̇e`` through the
    transmission (efficiency η, ratio rtf) and the wheel-side parts (drive shafts, wheels) take
    ``(Id rf² + Iw) a / r²``. Collecting the ``a`` terms:

    ``[M + η I_in rtf² / r² + (Id rf² + Iw) / r²] a = η rtf Te / r − η I_in V ṙtf rtf / r² − R``

    The second term on the right is the ratio-change term: shifting to a lower total ratio
    (ṙtf < 0) releases engine kinetic energy and pushes the car; raising the ratio spins the engine
    up and costs tractive force. When the engine is held at constant speed (stage II of the thesis),
    ``rtf a + ṙtf V = 0`` and the engine inertia drops out entirely. ``I_in`` is the engine inertia
    Ie plus the transmission inertia It while the launch clutch is locked, and It alone while it
    slips (the engine is then held at its launch speed by the clutch controller).

With the defaults, the inertias satisfy Gillespie's identity ``(Ie + It)/r² = 0.0025 M`` and
``(Id rf² + Iw)/r² = 0.04 M`` for the thesis's 800 kg car, so both models have the same mass at
a fixed ratio (up to the factor η on the input side).

Implementation: the functions ending in ``_k`` are the compiled per-car kernels (plain floats and
the flat parameter vector of :func:`pack`, layout ``V_*``); the simulator and the environments call
only those. The functions without the suffix take :class:`VehicleParams` and floats or arrays, for
Python callers (design checks, plots, tests), and evaluate the same kernels element by element.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache, partial

import numpy as np
import numpy.typing as npt

from cvpst_gym.physics.jit import njit_inline
from cvpst_gym.physics.layout import V0, Tail, assemble
from cvpst_gym.physics.vectorize import FloatOrArray, call
from cvpst_gym.rules import EFFICIENCY, FINITE, NON_NEGATIVE, POSITIVE, check, choice, number, param
from cvpst_gym.units import G

ROLLING_MODELS = ("constant", "linear", "pressure")
"""Rolling-resistance models (``VehicleParams.rolling_model``); the index is the kernels' code."""
INERTIA_MODELS = ("mass_factor", "inertias")
"""Inertia models (``VehicleParams.inertia_model``); the index is the kernels' code."""


@dataclass(frozen=True, slots=True)
class VehicleParams:
    """Vehicle and road parameters. SI units."""

    mass: float = param(800.0, POSITIVE)
    """Vehicle mass M, kg (thesis 6.1)."""
    payload: float = param(0.0, NON_NEGATIVE)
    """Payload (driver, passengers, cargo), kg; added to the mass (thesis: unknown, 0)."""
    frontal_area: float = param(2.013, POSITIVE)
    """Frontal area A, m² (thesis: unknown; fitted to table 6-4's five-speed row, docs/calibration.md)."""
    drag_coefficient: float = param(0.3, NON_NEGATIVE)
    """Aerodynamic drag coefficient CD (thesis 6.1)."""
    air_density: float | None = param(None, number(0.0, optional=True))
    """Air density ρ, kg/m³; None = from pressure and temperature (eq. 3-11)."""
    air_pressure: float = param(101325.0, POSITIVE)
    """Ambient pressure, Pa (eq. 3-11 reference)."""
    air_temperature: float = param(15.0, number(-273.16))
    """Ambient temperature, °C (eq. 3-11 reference)."""
    wind_speed: float = param(10.0 / 3.6, number(unit="speed"))
    """Wind component against the car, m/s, headwind positive (thesis 6.1: 10 km/h)."""
    rolling_model: str = param("linear", choice(*ROLLING_MODELS))
    """Rolling resistance: "constant" (fr, table 3-1), "linear" (eq. 3-15) or "pressure" (eq. 3-16)."""
    rolling_coefficient: float = param(0.015, number(0.0, 1.0, lo_incl=True))
    """Constant fr for ``rolling_model="constant"`` (table 3-1, passenger car on concrete)."""
    rolling_fo: float = param(0.01, NON_NEGATIVE)
    """fo of eq. 3-16 (thesis: 0.01)."""
    rolling_fs: float = param(0.005, NON_NEGATIVE)
    """fs of eq. 3-16 (thesis: 0.005 at 30 psi)."""
    grade_percent: float = param(0.0, FINITE)
    """Road grade, percent (rise per run × 100); thesis 6.1: level road."""
    hitch_force: float = param(0.0, NON_NEGATIVE)
    """Hitch (trailer) force Rhx, N (thesis: 0)."""
    wheel_radius: float = param(0.279, POSITIVE)
    """Rolling radius r, m (thesis 6.1: 279 mm)."""
    final_drive_ratio: float = param(4.0, POSITIVE)
    """Final drive ratio rf (thesis 6.1)."""
    final_drive_efficiency: float = param(0.9912, EFFICIENCY)
    """Final drive and differential efficiency ``eitaf`` (thesis: unknown; fitted with the gear
    efficiency as the square root of their product 0.9825, docs/calibration.md)."""
    inertia_model: str = param("inertias", choice(*INERTIA_MODELS))
    """"mass_factor" (thesis eq. 3-20) or "inertias" (eq. 3-3 with the ratio-change term)."""
    transmission_inertia: float = param(0.0357, NON_NEGATIVE)
    """It, kg·m² at the transmission input; with Ie = 0.12 the pair meets Gillespie's identity
    ``(Ie + It) = 0.0025 M r²`` for the thesis car (assumed split)."""
    wheel_side_inertia: float = param(2.491, NON_NEGATIVE)
    """``Id rf² + Iw``, kg·m² at the wheels; ``0.04 M r²`` for the thesis car (Gillespie)."""
    tyre_friction: float | None = param(0.9, number(0.0, optional=True))
    """Peak tyre-road friction coefficient μ of the driven (front) wheels; None = no grip limit
    (the thesis's model). 0.9: dry asphalt, upper end of the 0.8–0.9 peak values of Wong,
    *Theory of Ground Vehicles* (2001), table 1.3."""
    front_weight_share: float = param(0.61, number(0.0, 1.0, lo_incl=True, hi_incl=True, unit="fraction"))
    """Static share of the weight on the driven front axle (assumed: typical of a front-engine,
    front-drive compact, 0.60–0.63)."""
    cg_height_ratio: float = param(0.19, NON_NEGATIVE)
    """Centre-of-gravity height over wheelbase h/L, for the load transfer off the front axle when
    accelerating (assumed: h ≈ 0.5 m, L ≈ 2.6 m for a compact)."""

    def __post_init__(self) -> None:
        """Check every field against the rule it declares (:mod:`cvpst_gym.rules`)."""
        check(self, "vehicle")

    @property
    def total_mass(self) -> float:
        """Mass plus payload, kg."""
        return self.mass + self.payload

    @property
    def density(self) -> float:
        """Air density actually used, kg/m³."""
        if self.air_density is not None:
            return self.air_density
        return air_density(self.air_pressure, self.air_temperature)


# The vehicle block of the parameter vector (:mod:`cvpst_gym.physics.layout`, offset V0 = 0).
V_MASS, V_PAYLOAD, V_AERO, V_WIND, V_ROLLING_MODEL, V_FR, V_FO, V_FS = range(V0, V0 + 8)
V_GRADE, V_HITCH, V_RADIUS, V_RF, V_ETA_F, V_INERTIA_MODEL, V_IT, V_IW = range(V0 + 8, V0 + 16)
V_MU, V_FRONT_SHARE, V_CG_RATIO = range(V0 + 16, V0 + 19)
"""Grip: μ (``inf`` = no limit), static front weight share, h/L."""


def fill(params: VehicleParams, head: np.ndarray, tail: Tail) -> None:
    """Write the vehicle's block (layout ``V_*``) of the parameter vector."""
    p = head
    p[V_MASS] = params.mass
    p[V_PAYLOAD] = params.payload
    p[V_AERO] = 0.5 * params.density * params.drag_coefficient * params.frontal_area
    p[V_WIND] = params.wind_speed
    p[V_ROLLING_MODEL] = ROLLING_MODELS.index(params.rolling_model)
    p[V_FR] = params.rolling_coefficient
    p[V_FO] = params.rolling_fo
    p[V_FS] = params.rolling_fs
    p[V_GRADE] = params.grade_percent
    p[V_HITCH] = params.hitch_force
    p[V_RADIUS] = params.wheel_radius
    p[V_RF] = params.final_drive_ratio
    p[V_ETA_F] = params.final_drive_efficiency
    p[V_INERTIA_MODEL] = INERTIA_MODELS.index(params.inertia_model)
    p[V_IT] = params.transmission_inertia
    p[V_IW] = params.wheel_side_inertia
    p[V_MU] = math.inf if params.tyre_friction is None else params.tyre_friction
    p[V_FRONT_SHARE] = params.front_weight_share
    p[V_CG_RATIO] = params.cg_height_ratio


@lru_cache(maxsize=64)
def pack(params: VehicleParams) -> np.ndarray:
    """A parameter vector (:mod:`cvpst_gym.physics.layout`) holding this vehicle."""
    return assemble(partial(fill, params))


def air_density(pressure: float, temperature_c: float) -> float:
    """``ρ = 1.225 (P / 101.325 kPa)(288.16 / (273.16 + T))`` (eq. 3-11), kg/m³."""
    return 1.225 * (pressure / 101325.0) * (288.16 / (273.16 + temperature_c))


# ---------------------------------------------------------------------------------------------
# Kernels (one car, plain floats)
# ---------------------------------------------------------------------------------------------


@njit_inline
def aerodynamic_drag_k(p: np.ndarray, speed: float, wind: float) -> float:
    """``DA = ½ ρ CD A (V + Vw)|V + Vw|`` (eq. 3-9, 3-12), N; ``wind`` NaN = the vehicle's."""
    vw = p[V_WIND] if math.isnan(wind) else wind
    rel = speed + vw
    return p[V_AERO] * rel * abs(rel)


@njit_inline
def rolling_coefficient_k(p: np.ndarray, speed: float) -> float:
    """Rolling resistance coefficient fr (table 3-1, eq. 3-15, eq. 3-16) at speed (m/s)."""
    v_kmh = abs(speed) * 3.6
    model = p[V_ROLLING_MODEL]
    if model == 0.0:
        return p[V_FR]
    if model == 1.0:
        return 0.01 * (1.0 + v_kmh / 160.0)
    return p[V_FO] + 3.24 * p[V_FS] * (v_kmh / 160.0) ** 2.5


@njit_inline
def total_mass_k(p: np.ndarray, mass: float) -> float:
    """The car's mass with payload, kg; ``mass`` NaN = the vehicle's."""
    return p[V_MASS] + p[V_PAYLOAD] if math.isnan(mass) else mass


@njit_inline
def grade_cos_sin_k(p: np.ndarray, grade_percent: float) -> tuple[float, float]:
    """``(cos θ, sin θ)`` of the road angle θ = atan(grade/100); ``grade_percent`` NaN = the vehicle's."""
    grade = p[V_GRADE] if math.isnan(grade_percent) else grade_percent
    if grade == 0.0:
        return 1.0, 0.0
    theta = math.atan(grade / 100.0)
    return math.cos(theta), math.sin(theta)


@njit_inline
def road_load_k(p: np.ndarray, speed: float, grade_percent: float, wind: float, mass: float) -> float:
    """Total resistance ``Rx + DA + Rhx + W sin θ`` (eq. 3-17), N; NaN arguments = the vehicle's."""
    m = total_mass_k(p, mass)
    weight = m * G
    cos_t, sin_t = grade_cos_sin_k(p, grade_percent)
    rolling = rolling_coefficient_k(p, speed) * weight * cos_t
    return rolling + aerodynamic_drag_k(p, speed, wind) + p[V_HITCH] + weight * sin_t


@njit_inline
def normal_load_k(p: np.ndarray, m: float, accel: float, grade_percent: float) -> float:
    """Normal load on the driven front axle, N: static share less the transfer ``(h/L) m (a + g sin θ)``."""
    cos_t, sin_t = grade_cos_sin_k(p, grade_percent)
    hl = p[V_CG_RATIO]
    return max(m * (G * (p[V_FRONT_SHARE] * cos_t - hl * sin_t) - hl * accel), 0.0)


@njit_inline
def grip_acceleration_k(p: np.ndarray, m: float, sign: float, resist: float, grade_percent: float) -> float:
    """Acceleration at the grip limit, ``m a = σ μ N(a) − R`` solved for a (m/s²; σ = ±1 drive/brake)."""
    mu = p[V_MU]
    static = normal_load_k(p, m, 0.0, grade_percent)  # N(a) = N(0) − (h/L) m a
    return (sign * mu * static - resist) / (m * (1.0 + sign * mu * p[V_CG_RATIO]))


@njit_inline
def mass_factor_k(total_ratio: float) -> float:
    """Gillespie's mass factor ``k = 1 + 0.04 + 0.0025 rtf²`` (eq. 3-20)."""
    return 1.04 + 0.0025 * total_ratio * total_ratio


@njit_inline
def directional_efficiency_k(input_torque: float, efficiency: float) -> float:
    """η when the engine drives the wheels, 1/η when the wheels drive the engine (overrun)."""
    return efficiency if input_torque >= 0.0 else 1.0 / efficiency


@njit_inline
def effective_mass_k(
    p: np.ndarray, total_ratio: float, efficiency: float, input_inertia: float, mass: float
) -> float:
    """Mass the tractive force accelerates, kg, for the chosen inertia model (module docstring)."""
    m = total_mass_k(p, mass)
    if p[V_INERTIA_MODEL] == 0.0:
        return mass_factor_k(total_ratio) * p[V_MASS] + (m - p[V_MASS])
    r = p[V_RADIUS]
    return m + (efficiency * input_inertia * total_ratio * total_ratio + p[V_IW]) / (r * r)


@njit_inline
def longitudinal_acceleration_k(
    p: np.ndarray,
    input_torque: float,
    total_ratio: float,
    efficiency: float,
    total_ratio_rate: float,
    input_inertia: float,
    speed: float,
    load: float,
    mass: float,
) -> float:
    """Vehicle acceleration (m/s²) from the torque at the transmission input (eq. 3-3, 3-17, 3-21).

    Args:
        p: Vehicle parameter vector (:func:`pack`).
        input_torque: Torque entering the transmission (engine brake torque, or clutch torque
            while slipping), N·m.
        total_ratio: Total ratio engine→wheel rtf (transmission × final drive).
        efficiency: Total driveline efficiency η (applied as η when driving, 1/η when the wheels
            drive the engine).
        total_ratio_rate: d rtf/dt, 1/s (ignored by the mass-factor model).
        input_inertia: Rotating inertia at the transmission input that moves with the wheels, kg·m².
        speed: Vehicle speed V, m/s.
        load: Road load (and brake force) opposing the motion, N.
        mass: Total mass, kg (NaN = the vehicle's mass plus payload).
    """
    eta = directional_efficiency_k(input_torque, efficiency)
    return acceleration_at_efficiency_k(
        p, input_torque, total_ratio, eta, total_ratio_rate, input_inertia, speed, load, mass
    )  # fmt: skip


@njit_inline
def acceleration_at_efficiency_k(
    p: np.ndarray,
    input_torque: float,
    total_ratio: float,
    efficiency: float,
    total_ratio_rate: float,
    input_inertia: float,
    speed: float,
    load: float,
    mass: float,
) -> float:
    """:func:`longitudinal_acceleration_k` at a given efficiency.

    ``efficiency`` is already the one of the power flow's direction (η or 1/η, chosen by the caller).
    """
    r = p[V_RADIUS]
    eta = efficiency
    drive = input_torque * total_ratio * eta / r
    m_eff = effective_mass_k(p, total_ratio, eta, input_inertia, mass)
    if p[V_INERTIA_MODEL] == 0.0:
        return (drive - load) / m_eff
    ratio_term = eta * input_inertia * speed * total_ratio_rate * total_ratio / (r * r)
    return (drive - ratio_term - load) / m_eff


# ---------------------------------------------------------------------------------------------
# Front-ends for Python callers (floats or arrays; the kernels above do the work)
# ---------------------------------------------------------------------------------------------


def _nan(x: npt.ArrayLike | None) -> npt.ArrayLike:
    return np.nan if x is None else x


def aerodynamic_drag(
    speed: npt.ArrayLike, params: VehicleParams, wind: npt.ArrayLike | None = None
) -> FloatOrArray:
    """Aerodynamic drag ``DA = ½ ρ CD A (V + Vw)²`` (eq. 3-9, 3-12), N, signed (a tailwind pushes)."""
    return call(aerodynamic_drag_k, pack(params), speed, _nan(wind))


def rolling_coefficient(speed: npt.ArrayLike, params: VehicleParams) -> FloatOrArray:
    """Rolling resistance coefficient fr (table 3-1, eq. 3-15, eq. 3-16) at speed (m/s)."""
    return call(rolling_coefficient_k, pack(params), speed)


def grade_angle(grade_percent: FloatOrArray) -> FloatOrArray:
    """Road angle θ = atan(grade/100), rad."""
    return (
        np.arctan(grade_percent / 100.0)
        if isinstance(grade_percent, np.ndarray)
        else math.atan(grade_percent / 100.0)
    )


def road_load(
    speed: npt.ArrayLike,
    params: VehicleParams,
    grade_percent: npt.ArrayLike | None = None,
    wind: npt.ArrayLike | None = None,
    mass: npt.ArrayLike | None = None,
) -> FloatOrArray:
    """Total resistance ``Rx + DA + Rhx + W sin θ`` (eq. 3-17), N, at speed (m/s).

    ``grade_percent``, ``wind`` and ``mass`` override the parameters per car (arrays allowed).
    """
    return call(road_load_k, pack(params), speed, _nan(grade_percent), _nan(wind), _nan(mass))


def mass_factor(total_ratio: npt.ArrayLike) -> FloatOrArray:
    """Gillespie's mass factor ``k = 1 + 0.04 + 0.0025 rtf²`` (eq. 3-20)."""
    return call(mass_factor_k, None, total_ratio)


def effective_mass(
    total_ratio: npt.ArrayLike,
    efficiency: npt.ArrayLike,
    input_inertia: npt.ArrayLike,
    params: VehicleParams,
    mass: npt.ArrayLike | None = None,
) -> FloatOrArray:
    """Mass the tractive force accelerates, kg, for the chosen inertia model (module docstring)."""
    return call(effective_mass_k, pack(params), total_ratio, efficiency, input_inertia, _nan(mass))


def longitudinal_acceleration(
    input_torque: npt.ArrayLike,
    total_ratio: npt.ArrayLike,
    efficiency: npt.ArrayLike,
    total_ratio_rate: npt.ArrayLike,
    input_inertia: npt.ArrayLike,
    speed: npt.ArrayLike,
    params: VehicleParams,
    grade_percent: npt.ArrayLike | None = None,
    wind: npt.ArrayLike | None = None,
    mass: npt.ArrayLike | None = None,
    load: npt.ArrayLike | None = None,
) -> FloatOrArray:
    """Vehicle acceleration (m/s²) from the input torque (:func:`longitudinal_acceleration_k`)."""
    if load is None:
        load = road_load(speed, params, grade_percent, wind, mass)
    return call(
        longitudinal_acceleration_k, pack(params), input_torque, total_ratio, efficiency,
        total_ratio_rate, input_inertia, speed, load, _nan(mass),
    )  # fmt: skip


def directional_efficiency(input_torque: npt.ArrayLike, efficiency: npt.ArrayLike) -> FloatOrArray:
    """η when the engine drives the wheels, 1/η when the wheels drive the engine (overrun)."""
    return call(directional_efficiency_k, None, input_torque, efficiency)
