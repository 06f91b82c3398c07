"""The powertrain: engine → launch clutch → transmission (CVPST or step gearbox) → final drive → car.

:func:`evaluate` is the one place where the physics modules are composed into the vehicle's
equation of motion. The simulator (:mod:`cvpst_gym.simulator`) and both environments
(:mod:`cvpst_gym.envs`) integrate it with :mod:`cvpst_gym.integrate`; nothing else does physics.

The composition is written once, for one car on plain floats, as the compiled kernel
:func:`evaluate_k` (it writes every output into a row of floats, layout ``O_*``); :func:`evaluate`
is its front-end for Python callers, broadcasting scalars or arrays with one value per car.

Ratio control comes in two modes, per car:

* **rate** — the variator ratio is a state, ``d rc/dt = rc_rate`` (the environments' action);
* **hold** — the engine is held at ``hold_speed`` and the variator ratio follows the vehicle
  speed algebraically, ``rc = rc(rtf = hold_speed · r / V)`` (the thesis's stage II and III).
  The acceleration then follows from the constraint ``rtf a + ṙtf V = 0``.

Launch: ``"rigid"`` ties the engine to the wheels from standstill (the thesis's program; the WOT
quadratic is extrapolated below idle); ``"clutch"`` lets a launch clutch slip while the kinematic
engine speed is below ``launch_speed``, the engine being held there and the clutch passing its
torque (never negative). The clutch locks once the wheels bring the input shaft up to the launch
speed and opens again if they pull it below; the integrators treat that as a discrete mode
(``clutch_locked``) held over each step.

Friction brakes (optional ``brake_force``, N at the tyres, per car): while the car moves the force
opposes the motion and is added to the road load (its power is ``Outputs.brake_power``); at
standstill it is static friction, holding the car against a net forward force up to its size and
never pushing it backwards. Engine braking and the overrun fuel cut need no brake: they come from
the engine model (closed throttle above idle).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from functools import lru_cache, partial
from typing import Any, NamedTuple

import numpy as np
import numpy.typing as npt

from cvpst_gym.physics import cvpst as cv
from cvpst_gym.physics import engine as eng
from cvpst_gym.physics import gearbox as gb
from cvpst_gym.physics import vehicle as veh
from cvpst_gym.physics.cvpst import (
    C_ETA_STEP,
    C_RATIOS_AT,
    C_RC_MAX,
    C_RC_MIN,
    C_RCG,
    C_RG,
    belt_power_share_k,
    cvpst_efficiency_k,
    cvpst_ratio_derivative_k,
    cvpst_ratio_k,
    variator_ratio_for_k,
)  # fmt: skip
from cvpst_gym.physics.engine import (
    E_ACCESSORY,
    E_CUT,
    E_IDLE,
    E_INERTIA,
    engine_torque_cut_k,
    fuel_rate_cut_k,
    fuel_rate_k,
)
from cvpst_gym.physics.gearbox import G_EFFICIENCIES_AT, G_RATIOS_AT, GearIndex
from cvpst_gym.physics.jit import njit, njit_inline
from cvpst_gym.physics.layout import P0, Tail, assemble
from cvpst_gym.physics.vectorize import FloatOrArray
from cvpst_gym.physics.vehicle import (
    V_ETA_F,
    V_INERTIA_MODEL,
    V_IT,
    V_IW,
    V_MU,
    V_RADIUS,
    V_RF,
    acceleration_at_efficiency_k,
    directional_efficiency_k,
    effective_mass_k,
    grip_acceleration_k,
    normal_load_k,
    road_load_k,
    total_mass_k,
)  # fmt: skip
from cvpst_gym.rules import Names, check, choice, number, param, section
from cvpst_gym.units import RAD_S_PER_RPM


@dataclass(frozen=True, slots=True)
class Powertrain:
    """The composed vehicle: which transmission, which launch, and every component's parameters."""

    vehicle: veh.VehicleParams = param(factory=veh.VehicleParams, rule=section(veh.VehicleParams))
    engine: eng.EngineParams = param(factory=eng.EngineParams, rule=section(eng.EngineParams))
    cvpst: cv.CVPSTParams = param(factory=cv.CVPSTParams, rule=section(cv.CVPSTParams))
    gearbox: gb.StepGearboxParams = param(factory=gb.StepGearboxParams, rule=section(gb.StepGearboxParams))
    transmission: str = param("cvpst", choice("cvpst", "step"))
    """"cvpst" (variator + step-up gearbox) or "step" (the five-speed gearbox)."""
    launch: str = param("clutch", choice("clutch", "rigid"))
    """"clutch" (slipping launch clutch, engine never below ``launch_speed``) or "rigid" (thesis)."""
    launch_speed: float | None = param(None, number(0.0, unit="angular_speed", optional=True))
    """Engine speed held while the clutch slips, rad/s; None = the engine's idle speed."""

    def __post_init__(self) -> None:
        """Check every field against the rule it declares, then the launch speed below the redline.

        The components checked themselves when they were built.
        """
        check(self, "", _cross_powertrain)

    @property
    def clutch_speed(self) -> float:
        """Engine speed held while the launch clutch slips, rad/s."""
        return self.engine.idle_speed if self.launch_speed is None else self.launch_speed

    @property
    def n_gears(self) -> int:
        """Number of discrete gears (step-up gears for the CVPST, gears for the step box)."""
        if self.transmission == "cvpst":
            return len(self.cvpst.step_up_ratios)
        return len(self.gearbox.ratios)

    @property
    def packed(self) -> np.ndarray:
        """The flat parameter vectors the kernels read (:func:`pack`)."""
        return pack(self)

    def gear_ratio(self, gear: GearIndex) -> FloatOrArray:
        """Ratio of the discrete gear (step-up ratio rst for the CVPST; gear ratio otherwise)."""
        return _gear_call(gear_ratio_k, self, gear)

    def transmission_ratio(self, rc: npt.ArrayLike, gear: GearIndex) -> FloatOrArray:
        """Transmission ratio engine→final-drive input (rt · rst for the CVPST)."""
        return _gear_call(transmission_ratio_k, self, gear, rc)

    def transmission_efficiency(self, rc: npt.ArrayLike, gear: GearIndex) -> FloatOrArray:
        """Efficiency of transmission and final drive."""
        return _gear_call(transmission_efficiency_k, self, gear, rc)

    def variator_ratio_for_total(self, total_ratio: npt.ArrayLike, gear: GearIndex) -> FloatOrArray:
        """Variator ratio giving ``total_ratio`` (engine→wheel) in step-up gear ``gear``."""
        return _gear_call(variator_ratio_for_total_k, self, gear, total_ratio)


def _cross_powertrain(p: Powertrain, n: Names) -> None:
    if p.launch_speed is not None and not p.launch_speed < p.engine.max_speed:
        raise n.error(
            f"{n.key('launch_speed')} must be below engine.max_speed "
            f"({p.engine.max_speed / RAD_S_PER_RPM:.6g} rpm), got {n.value('launch_speed', p.launch_speed)}"
        )


# The car's own block of the parameter vector (:mod:`cvpst_gym.physics.layout`).
P_STEP, P_RIGID, P_CLUTCH_SPEED, P_N_GEARS = range(P0, P0 + 4)


def _fill(pt: Powertrain, head: np.ndarray, tail: Tail) -> None:
    head[P_STEP] = float(pt.transmission == "step")
    head[P_RIGID] = float(pt.launch == "rigid")
    head[P_CLUTCH_SPEED] = pt.clutch_speed
    head[P_N_GEARS] = pt.n_gears


_PACKED: dict[int, tuple[Powertrain, np.ndarray]] = {}
"""Vectors already built, by the identity of their (frozen) powertrain: hashing the nested
dataclasses on every call cost the simulator 4 ms per run. The entry holds the powertrain, so its
id cannot be reused while cached."""


def pack(pt: Powertrain) -> np.ndarray:
    """The one flat float64 parameter vector the kernels read (:mod:`cvpst_gym.physics.layout`)."""
    hit = _PACKED.get(id(pt))
    if hit is not None and hit[0] is pt:
        return hit[1]
    if len(_PACKED) >= 256:
        _PACKED.pop(next(iter(_PACKED)))
    p = _pack(pt)
    _PACKED[id(pt)] = (pt, p)
    return p


@lru_cache(maxsize=64)
def _pack(pt: Powertrain) -> np.ndarray:
    return assemble(
        partial(veh.fill, pt.vehicle), partial(eng.fill, pt.engine), partial(cv.fill, pt.cvpst),
        partial(gb.fill, pt.gearbox), partial(_fill, pt),
    )  # fmt: skip


def _gear_call(
    kernel: Callable[..., float], pt: Powertrain, gear: GearIndex, x: npt.ArrayLike | None = None
) -> FloatOrArray:
    """Element-wise ``kernel(P, gear, x)`` for Python callers (ints/floats or arrays)."""
    p = pack(pt)
    if x is None:
        if isinstance(gear, int | np.integer):
            return float(kernel(p, int(gear)))
        g = np.asarray(gear).astype(np.int64)
        return np.array([kernel(p, int(k)) for k in g.reshape(-1)]).reshape(g.shape)
    if isinstance(gear, int | np.integer) and isinstance(x, float | int | np.floating | np.integer):
        return float(kernel(p, int(gear), float(x)))
    gg, xx = np.broadcast_arrays(np.asarray(gear).astype(np.int64), np.asarray(x, dtype=float))
    flat = [kernel(p, int(k), float(v)) for k, v in zip(gg.reshape(-1), xx.reshape(-1), strict=True)]
    return np.array(flat, dtype=float).reshape(gg.shape)


# ---------------------------------------------------------------------------------------------
# Kernels (one car, plain floats)
# ---------------------------------------------------------------------------------------------


@njit_inline
def gear_ratio_k(P: np.ndarray, gear: int) -> float:
    """Ratio of the discrete gear (step-up ratio rst for the CVPST; gear ratio otherwise)."""
    if P[P_STEP] == 0.0:
        return P[int(P[C_RATIOS_AT]) + gear]
    return P[int(P[G_RATIOS_AT]) + gear]


@njit_inline
def transmission_ratio_k(P: np.ndarray, gear: int, rc: float) -> float:
    """Transmission ratio engine→final-drive input (rt · rst for the CVPST, eq. 4-4, 4-27)."""
    if P[P_STEP] == 0.0:
        return cvpst_ratio_k(rc, P[C_RG], P[C_RCG]) * gear_ratio_k(P, gear)
    return P[int(P[G_RATIOS_AT]) + gear]


@njit_inline
def transmission_efficiency_k(P: np.ndarray, gear: int, rc: float) -> float:
    """Efficiency of transmission and final drive."""
    if P[P_STEP] == 0.0:
        eta = cvpst_efficiency_k(P, rc) * P[C_ETA_STEP]
    else:
        eta = P[int(P[G_EFFICIENCIES_AT]) + gear]
    return eta * P[V_ETA_F]


@njit_inline
def variator_ratio_for_total_k(P: np.ndarray, gear: int, total_ratio: float) -> float:
    """Variator ratio giving ``total_ratio`` (engine→wheel) in step-up gear ``gear``."""
    rt = total_ratio / (P[V_RF] * gear_ratio_k(P, gear))
    return variator_ratio_for_k(rt, P[C_RG], P[C_RCG])


@njit_inline
def input_speed_k(P: np.ndarray, speed: float, rc: float, gear: int) -> float:
    """Kinematic speed of the transmission input shaft, ``rtf V / r`` (eq. 3-5), rad/s."""
    rtf = transmission_ratio_k(P, gear, rc) * P[V_RF]
    return rtf * max(speed, 0.0) / P[V_RADIUS]


# Layout of a row of outputs (the fields of :class:`Outputs`, in order).
(
    O_ACCELERATION, O_ENGINE_SPEED, O_ENGINE_TORQUE, O_INPUT_SPEED, O_INPUT_TORQUE, O_THROTTLE,
    O_VARIATOR_RATIO, O_VARIATOR_RATIO_RATE, O_TOTAL_RATIO, O_TOTAL_RATIO_RATE, O_EFFICIENCY,
    O_BELT_TORQUE, O_BELT_POWER_SHARE, O_FUEL_RATE, O_SLIPPING, O_ROAD_LOAD, O_ENGINE_POWER,
    O_TRANSMISSION_LOSS, O_CLUTCH_LOSS, O_BRAKE_POWER, O_TYRE_FORCE, O_GRIP_FORCE, O_TRACTION_CUT,
    O_ACCESSORY_POWER,
) = range(24)  # fmt: skip
N_OUT = 24
CLUTCH_FROM_SPEEDS, CLUTCH_SLIPPING, CLUTCH_LOCKED = -1, 0, 1
"""Launch clutch modes of :func:`evaluate_k`: decide from the speeds, or held slipping or locked."""
REV_CUT_FROM_SPEED, REV_CUT_OFF, REV_CUT_ON = -1, 0, 1
"""Rev-limiter modes of :func:`evaluate_k`: cut above the cut speed, or held off or on (the env's
integrator holds it over a step and locates the switches, with hysteresis: cut at
:attr:`~cvpst_gym.physics.engine.EngineParams.fuel_cut_speed`, resume at the redline)."""


@njit
def evaluate_k(
    P: np.ndarray,
    speed: float,
    rc: float,
    gear: int,
    rc_rate: float,
    throttle: float,
    hold_speed: float,
    grade: float,
    wind: float,
    mass: float,
    disengaged: bool,
    clutch_mode: int,
    brake_force: float,
    out: np.ndarray,
    rev_cut: int = REV_CUT_FROM_SPEED,
) -> float:
    """The powertrain of one car at one instant; writes :class:`Outputs` into ``out``, returns a.

    Arguments as :func:`evaluate`, one car each: NaN ``hold_speed`` = rate mode; NaN ``grade``,
    ``wind``, ``mass`` = the vehicle's; ``clutch_mode`` one of ``CLUTCH_*``; ``brake_force`` 0 = none;
    ``rev_cut`` one of ``REV_CUT_*`` (the rev limiter decided from the engine speed, or held).
    """
    pv = pe = pc = pp = P  # the blocks of the one parameter vector
    r = pv[V_RADIUS]
    rf = pv[V_RF]
    throttle = min(max(throttle, 0.0), 1.0)
    is_cvpst = pp[P_STEP] == 0.0
    inertias = pv[V_INERTIA_MODEL] != 0.0
    grip_limited = inertias and math.isfinite(pv[V_MU])

    holding = False
    if is_cvpst and math.isfinite(hold_speed) and speed > 0.0:
        want = hold_speed * r / max(speed, 1e-9)
        rc_hold = variator_ratio_for_total_k(P, gear, want)
        rc_min, rc_max = pc[C_RC_MIN], pc[C_RC_MAX]
        # A held ratio beyond a stop is not held: that car stays in rate mode at the stop.
        if rc_hold >= rc_min - 1e-12 and rc_hold <= rc_max + 1e-12:
            holding = True
            rc = min(max(rc_hold, rc_min), rc_max)

    rtf = transmission_ratio_k(P, gear, rc) * rf
    eta = transmission_efficiency_k(P, gear, rc)
    if is_cvpst:
        rtf_per_rc = cvpst_ratio_derivative_k(rc, pc[C_RG], pc[C_RCG]) * gear_ratio_k(P, gear) * rf
    else:
        rtf_per_rc = 0.0
        rc_rate = 0.0

    input_speed = rtf * speed / r
    if pp[P_RIGID] == 1.0:
        slipping = False
        engine_speed = input_speed
    else:
        w_launch = pp[P_CLUTCH_SPEED]
        if clutch_mode == CLUTCH_FROM_SPEEDS:
            slipping = input_speed < w_launch
        else:
            slipping = clutch_mode == CLUTCH_SLIPPING
        engine_speed = w_launch if slipping else input_speed
    if disengaged:
        slipping = True
        engine_speed = max(engine_speed, pe[E_IDLE])
    # The accessories take their power from the crankshaft at every speed (below idle, a rigid
    # launch's crawl, their torque is that at idle).
    accessory_torque = pe[E_ACCESSORY] / max(engine_speed, pe[E_IDLE])
    if rev_cut == REV_CUT_FROM_SPEED:
        cut = engine_speed > pe[E_CUT]
    else:
        cut = rev_cut == REV_CUT_ON
    if disengaged:
        engine_torque = accessory_torque  # the idle governor carries the accessories
        input_torque = 0.0
    else:
        engine_torque = engine_torque_cut_k(pe, engine_speed, throttle, cut)
        input_torque = engine_torque - accessory_torque
        if slipping and input_torque < 0.0:  # a slipping clutch passes no negative torque
            input_torque = 0.0
            engine_torque = accessory_torque
    i_t = pv[V_IT]
    input_inertia = i_t if slipping else pe[E_INERTIA] + i_t

    m = total_mass_k(pv, mass)
    load = road_load_k(pv, speed, grade, wind, mass)
    moving = speed > 0.0
    brake = max(brake_force, 0.0)
    resist = load + brake if moving else load
    rtf_rate = rtf_per_rc * rc_rate
    # The direction power flows through the transmission decides whether it loses η or 1/η: the
    # sign of the torque it passes, T − I_in ω̇_in, which (solving the equation of motion for it)
    # is the sign of ``(T − I_in V ṙtf / r) M0 + I_in (rtf / r) R`` whatever the efficiency used.
    if inertias:
        m0 = m + pv[V_IW] / (r * r)
        q = input_torque - input_inertia * speed * rtf_rate / r
        eta_dir = eta if q * m0 + input_inertia * (rtf / r) * resist >= 0.0 else 1.0 / eta
    else:
        eta_dir = directional_efficiency_k(input_torque, eta)
    accel = acceleration_at_efficiency_k(
        pv, input_torque, rtf, eta_dir, rtf_rate, input_inertia, speed, resist, mass
    )  # fmt: skip
    static_hold = False
    if brake > 0.0 and not moving and accel > 0.0:
        # At standstill the brakes are static friction: they cancel a forward net force up to
        # ``brake`` and leave a backward one alone (the integrators stop a car rolling back).
        m_eff = effective_mass_k(pv, rtf, eta_dir, input_inertia, mass)
        accel = max(accel - brake / m_eff, 0.0)
        static_hold = True
    if holding:
        # Engine speed held: rtf a + ṙtf V = 0, so the input inertia drops out (module docstring).
        eta_dir = directional_efficiency_k(input_torque, eta)
        drive = input_torque * rtf * eta_dir / r
        if not inertias:
            m_eff = effective_mass_k(pv, rtf, eta, input_inertia, mass)
        else:
            m_eff = m + pv[V_IW] / (r * r)
        accel = (drive - resist) / m_eff  # holding needs speed > 0: the brake acts in full

    # Tyre grip at the driven wheels (module docstring): the force they must carry, against μ
    # times the normal load the load transfer leaves on them. Beyond it traction control takes
    # engine torque away (or, braking, gives it back) until the tyres carry exactly μ N.
    tyre_force = m * accel + resist
    grip_force = math.inf
    traction_cut = 0.0
    if grip_limited and not static_hold:
        grip_force = pv[V_MU] * normal_load_k(pv, m, accel, grade)
        if abs(tyre_force) > grip_force:
            sign = 1.0 if tyre_force > 0.0 else -1.0
            accel = grip_acceleration_k(pv, m, sign, resist, grade)
            grip_force = pv[V_MU] * normal_load_k(pv, m, accel, grade)
            tyre_force = sign * grip_force
            # The input torque that gives exactly this acceleration (the equation of motion
            # solved for the torque; the flow direction, and so η, keeps its sign).
            if holding:
                m_eff = m + pv[V_IW] / (r * r)
                wanted = (m_eff * accel + resist) * r / (rtf * eta_dir)
            else:
                m_eff = effective_mass_k(pv, rtf, eta_dir, input_inertia, mass)
                ratio_term = eta_dir * input_inertia * speed * rtf_rate * rtf / (r * r)
                wanted = (m_eff * accel + ratio_term + resist) * r / (rtf * eta_dir)
            traction_cut = input_torque - wanted
            input_torque = wanted
            engine_torque = engine_torque - traction_cut
    if holding:
        rtf_rate = -rtf * accel / max(speed, 1e-9)
        rc_rate = rtf_rate / rtf_per_rc

    if disengaged:
        fuel = fuel_rate_k(pe, engine_speed, engine_torque, 0.0)
    else:
        fuel = fuel_rate_cut_k(pe, engine_speed, engine_torque, throttle, cut)
    # Energy ledger: the torque that passes the transmission is the input torque less what the
    # input-side inertia takes, d(ω_in)/dt = (rtf a_w + ṙtf V_w) / r.
    if not inertias:
        net_input_power = input_torque * input_speed
    else:
        input_accel = (rtf * accel + rtf_rate * speed) / r
        net_input_power = (input_torque - input_inertia * input_accel) * input_speed
    out[O_ACCELERATION] = accel
    out[O_ENGINE_SPEED] = engine_speed
    out[O_ENGINE_TORQUE] = engine_torque
    out[O_INPUT_SPEED] = input_speed
    out[O_INPUT_TORQUE] = input_torque
    out[O_THROTTLE] = throttle
    out[O_VARIATOR_RATIO] = rc if is_cvpst else np.nan
    out[O_VARIATOR_RATIO_RATE] = rc_rate
    out[O_TOTAL_RATIO] = rtf
    out[O_TOTAL_RATIO_RATE] = rtf_rate
    out[O_EFFICIENCY] = eta
    share = belt_power_share_k(rc, pc[C_RG], pc[C_RCG]) if is_cvpst else 0.0
    out[O_BELT_TORQUE] = input_torque * share
    out[O_BELT_POWER_SHARE] = share
    out[O_FUEL_RATE] = fuel
    out[O_SLIPPING] = 1.0 if slipping else 0.0
    out[O_ROAD_LOAD] = load
    out[O_ENGINE_POWER] = engine_torque * engine_speed
    out[O_TRANSMISSION_LOSS] = (1.0 - eta_dir) * net_input_power
    out[O_CLUTCH_LOSS] = input_torque * (engine_speed - input_speed) if slipping else 0.0
    out[O_BRAKE_POWER] = brake * speed if moving else 0.0
    out[O_TYRE_FORCE] = tyre_force
    out[O_GRIP_FORCE] = grip_force
    out[O_TRACTION_CUT] = traction_cut
    out[O_ACCESSORY_POWER] = accessory_torque * engine_speed
    return accel


@njit
def _evaluate_batch_k(
    P: np.ndarray,
    speed: np.ndarray,
    rc: np.ndarray,
    gear: np.ndarray,
    rc_rate: np.ndarray,
    throttle: np.ndarray,
    hold: np.ndarray,
    grade: np.ndarray,
    wind: np.ndarray,
    mass: np.ndarray,
    disengaged: np.ndarray,
    clutch: np.ndarray,
    brake: np.ndarray,
    out: np.ndarray,
) -> None:
    for i in range(speed.size):
        evaluate_k(
            P, speed[i], rc[i], gear[i], rc_rate[i], throttle[i], hold[i], grade[i], wind[i], mass[i],
            disengaged[i], clutch[i], brake[i], out[i],
        )  # fmt: skip


@dataclass(slots=True)
class Road:
    """Per-car road and load conditions that vary between episodes (None = the vehicle's value)."""

    grade_percent: np.ndarray | float | None = None
    wind: np.ndarray | float | None = None
    mass: np.ndarray | float | None = None


class Outputs(NamedTuple):
    """Everything the powertrain computes at one instant, one value per car (SI units)."""

    acceleration: np.ndarray
    engine_speed: np.ndarray
    engine_torque: np.ndarray
    input_speed: np.ndarray
    input_torque: np.ndarray
    throttle: np.ndarray
    variator_ratio: np.ndarray
    variator_ratio_rate: np.ndarray
    total_ratio: np.ndarray
    total_ratio_rate: np.ndarray
    efficiency: np.ndarray
    belt_torque: np.ndarray
    belt_power_share: np.ndarray
    fuel_rate: np.ndarray
    slipping: np.ndarray
    road_load: np.ndarray
    engine_power: np.ndarray
    transmission_loss_power: np.ndarray
    clutch_loss_power: np.ndarray
    brake_power: np.ndarray
    """Power the friction brakes dissipate, W (≥ 0; 0 at standstill, where they only hold)."""
    tyre_force: np.ndarray
    """Longitudinal force the driven tyres carry, ``M a + R``, N (drive positive)."""
    grip_force: np.ndarray
    """Most force the driven tyres can carry, ``μ N``, N (``inf`` without a grip limit)."""
    traction_cut: np.ndarray
    """Input torque traction control takes away to keep the tyres at μ N, N·m (0 within grip)."""
    accessory_power: np.ndarray
    """Power the accessories take from the crankshaft, W."""

    @classmethod
    def from_rows(cls, rows: np.ndarray, scalar: bool = False) -> Outputs:
        """Outputs from kernel rows ``(n, N_OUT)`` (layout ``O_*``); floats for one scalar car."""
        if scalar:
            v: list[Any] = [float(x) for x in rows[0]]  # floats (one bool), not the arrays declared
            v[O_SLIPPING] = bool(v[O_SLIPPING])
            return cls(*v)
        cols = [rows[:, k] for k in range(N_OUT)]
        cols[O_SLIPPING] = cols[O_SLIPPING] != 0.0
        return cls(*cols)


def evaluate(
    pt: Powertrain,
    speed: npt.ArrayLike,
    rc: npt.ArrayLike,
    gear: npt.ArrayLike,
    rc_rate: npt.ArrayLike,
    throttle: npt.ArrayLike,
    hold_speed: npt.ArrayLike | None = None,
    road: Road | None = None,
    disengaged: npt.ArrayLike | None = None,
    clutch_locked: npt.ArrayLike | None = None,
    brake_force: npt.ArrayLike | None = None,
) -> Outputs:
    """Evaluate the powertrain at one instant (the front-end of :func:`evaluate_k`).

    Args:
        pt: The powertrain.
        speed: Vehicle speed V, m/s (≥ 0).
        rc: Variator ratio (ignored for the step gearbox and for cars in hold mode).
        gear: Discrete gear index (int array): step-up gear for the CVPST, gear for the step box.
        rc_rate: Commanded d rc/dt, 1/s (rate mode; the caller has already zeroed it at a stop).
        throttle: Throttle in [0, 1].
        hold_speed: Engine speed to hold, rad/s, per car; NaN or None = rate mode.
        road: Per-car grade, wind and mass overrides.
        disengaged: Per car, True while a shift interrupts the torque (clutch open): no torque
            reaches the transmission and the engine idles.
        clutch_locked: Per car, the launch clutch's state as a discrete mode (the integrators
            freeze it over a step so that lock-up is an event, not a kink inside a step). None =
            decide from the speeds: slipping while the input shaft is below the launch speed.
        brake_force: Per car, the friction brakes' force at the tyres, N (≥ 0; None = no brake).
            While the car moves it opposes the motion, added to the road load; at standstill it
            holds the car against up to that much net forward force and never pushes it backwards.

    Returns:
        :class:`Outputs` with the acceleration and every physical quantity of interest: floats
        when every argument is a scalar, else arrays of the broadcast shape.
    """
    road = road or Road()
    nan = np.nan
    args = [
        speed, rc, gear, rc_rate, throttle, nan if hold_speed is None else hold_speed,
        nan if road.grade_percent is None else road.grade_percent, nan if road.wind is None else road.wind,
        nan if road.mass is None else road.mass, False if disengaged is None else disengaged,
        CLUTCH_FROM_SPEEDS if clutch_locked is None else clutch_locked,
        0.0 if brake_force is None else brake_force,
    ]  # fmt: skip
    scalar = all(np.ndim(a) == 0 and not isinstance(a, np.ndarray) for a in args)
    arrays = np.broadcast_arrays(*(np.asarray(a) for a in args))
    shape = arrays[0].shape
    f = [np.array(a, dtype=float).reshape(-1) for a in arrays]
    gear_i = np.array(arrays[2], dtype=np.int64).reshape(-1)
    dis = np.array(arrays[9], dtype=bool).reshape(-1)
    if clutch_locked is None:
        clutch = np.full(gear_i.size, CLUTCH_FROM_SPEEDS, dtype=np.int64)
    else:
        clutch = np.array(arrays[10], dtype=bool).reshape(-1).astype(np.int64)
    rows = np.empty((gear_i.size, N_OUT))
    _evaluate_batch_k(
        pack(pt), f[0], f[1], gear_i, f[3], f[4], f[5], f[6], f[7], f[8], dis, clutch, f[11], rows
    )
    if scalar:
        return Outputs.from_rows(rows, scalar=True)
    out = Outputs.from_rows(rows)
    return Outputs(*(x.reshape(shape) for x in out))
