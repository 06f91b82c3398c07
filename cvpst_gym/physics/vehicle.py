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
"""

from __future__ import annotations

from dataclasses import dataclass

from cvpst_gym.physics import ops
from cvpst_gym.units import G


@dataclass(frozen=True, slots=True)
class VehicleParams:
    """Vehicle and road parameters. SI units."""

    mass: float = 800.0
    """Vehicle mass M, kg (thesis 6.1)."""
    payload: float = 0.0
    """Payload (driver, passengers, cargo), kg; added to the mass (thesis: unknown, 0)."""
    frontal_area: float = 2.013
    """Frontal area A, m² (thesis: unknown; fitted to table 6-4's five-speed row, docs/calibration.md)."""
    drag_coefficient: float = 0.3
    """Aerodynamic drag coefficient CD (thesis 6.1)."""
    air_density: float | None = None
    """Air density ρ, kg/m³; None = from pressure and temperature (eq. 3-11)."""
    air_pressure: float = 101325.0
    """Ambient pressure, Pa (eq. 3-11 reference)."""
    air_temperature: float = 15.0
    """Ambient temperature, °C (eq. 3-11 reference)."""
    wind_speed: float = 10.0 / 3.6
    """Wind component against the car, m/s, headwind positive (thesis 6.1: 10 km/h)."""
    rolling_model: str = "linear"
    """Rolling resistance: "constant" (fr, table 3-1), "linear" (eq. 3-15) or "pressure" (eq. 3-16)."""
    rolling_coefficient: float = 0.015
    """Constant fr for ``rolling_model="constant"`` (table 3-1, passenger car on concrete)."""
    rolling_fo: float = 0.01
    """fo of eq. 3-16 (thesis: 0.01)."""
    rolling_fs: float = 0.005
    """fs of eq. 3-16 (thesis: 0.005 at 30 psi)."""
    grade_percent: float = 0.0
    """Road grade, percent (rise per run × 100); thesis 6.1: level road."""
    hitch_force: float = 0.0
    """Hitch (trailer) force Rhx, N (thesis: 0)."""
    wheel_radius: float = 0.279
    """Rolling radius r, m (thesis 6.1: 279 mm)."""
    final_drive_ratio: float = 4.0
    """Final drive ratio rf (thesis 6.1)."""
    final_drive_efficiency: float = 0.9912
    """Final drive and differential efficiency ``eitaf`` (thesis: unknown; fitted with the gear
    efficiency as the square root of their product 0.9825, docs/calibration.md)."""
    inertia_model: str = "inertias"
    """"mass_factor" (thesis eq. 3-20) or "inertias" (eq. 3-3 with the ratio-change term)."""
    transmission_inertia: float = 0.0357
    """It, kg·m² at the transmission input; with Ie = 0.12 the pair meets Gillespie's identity
    ``(Ie + It) = 0.0025 M r²`` for the thesis car (assumed split)."""
    wheel_side_inertia: float = 2.491
    """``Id rf² + Iw``, kg·m² at the wheels; ``0.04 M r²`` for the thesis car (Gillespie)."""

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


def air_density(pressure, temperature_c):
    """``ρ = 1.225 (P / 101.325 kPa)(288.16 / (273.16 + T))`` (eq. 3-11), kg/m³."""
    return 1.225 * (pressure / 101325.0) * (288.16 / (273.16 + temperature_c))


def aerodynamic_drag(speed, params: VehicleParams, wind=None):
    """Aerodynamic drag ``DA = ½ ρ CD A (V + Vw)²`` (eq. 3-9, 3-12), N.

    Signed, ``(V + Vw)|V + Vw|``, so that a tailwind faster than the car pushes it.
    """
    vw = params.wind_speed if wind is None else wind
    rel = ops.value(speed) + vw
    return (0.5 * params.density * params.drag_coefficient * params.frontal_area) * rel * ops.absolute(rel)


def rolling_coefficient(speed, params: VehicleParams):
    """Rolling resistance coefficient fr (table 3-1, eq. 3-15, eq. 3-16) at speed (m/s)."""
    v_kmh = ops.absolute(ops.value(speed)) * 3.6
    if params.rolling_model == "constant":
        return v_kmh * 0.0 + params.rolling_coefficient
    if params.rolling_model == "linear":
        return 0.01 * (1.0 + v_kmh / 160.0)
    return params.rolling_fo + 3.24 * params.rolling_fs * (v_kmh / 160.0) ** 2.5


def grade_angle(grade_percent):
    """Road angle θ = atan(grade/100), rad."""
    return ops.arctan(ops.value(grade_percent) / 100.0)


def road_load(speed, params: VehicleParams, grade_percent=None, wind=None, mass=None):
    """Total resistance ``Rx + DA + Rhx + W sin θ`` (eq. 3-17), N, at speed (m/s).

    At standstill the integrator keeps a car that cannot overcome the load from rolling back;
    ``grade_percent``, ``wind`` and ``mass`` override the parameters per car (arrays allowed).
    """
    speed = ops.value(speed)
    m = params.total_mass if mass is None else mass
    theta = grade_angle(params.grade_percent if grade_percent is None else grade_percent)
    weight = m * G
    if ops.is_scalar(theta) and theta == 0.0:
        cos_t, sin_t = 1.0, 0.0
    else:
        cos_t, sin_t = ops.cos(theta), ops.sin(theta)
    rolling = rolling_coefficient(speed, params) * weight * cos_t
    return rolling + aerodynamic_drag(speed, params, wind) + params.hitch_force + weight * sin_t


def mass_factor(total_ratio):
    """Gillespie's mass factor ``k = 1 + 0.04 + 0.0025 rtf²`` (eq. 3-20)."""
    rtf = ops.value(total_ratio)
    return 1.04 + 0.0025 * rtf * rtf


def effective_mass(total_ratio, efficiency, input_inertia, params: VehicleParams, mass=None):
    """Mass the tractive force accelerates, kg, for the chosen inertia model (module docstring)."""
    m = params.total_mass if mass is None else mass
    rtf = ops.value(total_ratio)
    if params.inertia_model == "mass_factor":
        return mass_factor(rtf) * params.mass + (m - params.mass)
    r2 = params.wheel_radius**2
    return m + (efficiency * input_inertia * rtf * rtf + params.wheel_side_inertia) / r2


def longitudinal_acceleration(
    input_torque,
    total_ratio,
    efficiency,
    total_ratio_rate,
    input_inertia,
    speed,
    params: VehicleParams,
    grade_percent=None,
    wind=None,
    mass=None,
    load=None,
):
    """Vehicle acceleration (m/s²) from the torque at the transmission input (eq. 3-3, 3-17, 3-21).

    Args:
        input_torque: Torque entering the transmission (engine brake torque, or clutch torque
            while slipping), N·m.
        total_ratio: Total ratio engine→wheel rtf (transmission × final drive).
        efficiency: Total driveline efficiency η (applied as η when driving, 1/η when the wheels
            drive the engine).
        total_ratio_rate: d rtf/dt, 1/s (ignored by the mass-factor model).
        input_inertia: Rotating inertia at the transmission input that moves with the wheels, kg·m².
        speed: Vehicle speed V, m/s.
        params: Vehicle parameters.
        grade_percent: Per-car road grade, percent (None = the vehicle's).
        wind: Per-car wind against the car, m/s (None = the vehicle's).
        mass: Per-car total mass, kg (None = the vehicle's mass plus payload).
        load: The road load (N) if the caller has already computed it.
    """
    r = params.wheel_radius
    eta = directional_efficiency(input_torque, efficiency)
    drive = input_torque * total_ratio * eta / r
    if load is None:
        load = road_load(speed, params, grade_percent, wind, mass)
    m_eff = effective_mass(total_ratio, eta, input_inertia, params, mass)
    if params.inertia_model == "mass_factor":
        return (drive - load) / m_eff
    ratio_term = eta * input_inertia * speed * total_ratio_rate * total_ratio / (r * r)
    return (drive - ratio_term - load) / m_eff


def directional_efficiency(input_torque, efficiency):
    """η when the engine drives the wheels, 1/η when the wheels drive the engine (overrun)."""
    return ops.where(ops.value(input_torque) >= 0.0, efficiency, 1.0 / efficiency)
