"""The powertrain: engine → launch clutch → transmission (CVPST or step gearbox) → final drive → car.

:func:`evaluate` is the one place where the physics modules are composed into the vehicle's
equation of motion. The simulator (:mod:`cvpst_gym.simulator`) and both environments
(:mod:`cvpst_gym.envs`) integrate it with :mod:`cvpst_gym.integrate`; nothing else does physics.

Everything is batch-first: each state and control entry is a scalar or an array with one value
per car, and every output has that shape.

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

from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from cvpst_gym.physics import cvpst as cv
from cvpst_gym.physics import engine as eng
from cvpst_gym.physics import gearbox as gb
from cvpst_gym.physics import ops
from cvpst_gym.physics import vehicle as veh


@dataclass(frozen=True, slots=True)
class Powertrain:
    """The composed vehicle: which transmission, which launch, and every component's parameters."""

    vehicle: veh.VehicleParams = field(default_factory=veh.VehicleParams)
    engine: eng.EngineParams = field(default_factory=eng.EngineParams)
    cvpst: cv.CVPSTParams = field(default_factory=cv.CVPSTParams)
    gearbox: gb.StepGearboxParams = field(default_factory=gb.StepGearboxParams)
    transmission: str = "cvpst"
    """"cvpst" (variator + step-up gearbox) or "step" (the five-speed gearbox)."""
    launch: str = "clutch"
    """"clutch" (slipping launch clutch, engine never below ``launch_speed``) or "rigid" (thesis)."""
    launch_speed: float | None = None
    """Engine speed held while the clutch slips, rad/s; None = the engine's idle speed."""

    def __post_init__(self) -> None:
        """Validate the choices that are not numbers."""
        if self.transmission not in ("cvpst", "step"):
            raise ValueError(
                f"transmission must be 'cvpst' or 'step', got transmission={self.transmission!r}"
            )
        if self.launch not in ("clutch", "rigid"):
            raise ValueError(f"launch must be 'clutch' or 'rigid', got launch={self.launch!r}")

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

    def gear_ratio(self, gear):
        """Ratio of the discrete gear (step-up ratio rst for the CVPST; gear ratio otherwise)."""
        if self.transmission == "cvpst":
            return ops.take(self.cvpst.step_up_ratios, gear)
        return gb.gear_ratio(gear, self.gearbox)

    def transmission_ratio(self, rc, gear):
        """Transmission ratio engine→final-drive input (rt · rst for the CVPST)."""
        if self.transmission == "cvpst":
            c = self.cvpst
            return cv.cvpst_ratio(rc, c.rg, c.rcg) * self.gear_ratio(gear)
        return gb.gear_ratio(gear, self.gearbox)

    def transmission_efficiency(self, rc, gear):
        """Efficiency of transmission and final drive."""
        v = self.vehicle
        if self.transmission == "cvpst":
            eta = cv.cvpst_efficiency(rc, self.cvpst) * self.cvpst.step_up_efficiency
        else:
            eta = gb.gear_efficiency(gear, self.gearbox)
        return eta * v.final_drive_efficiency

    def variator_ratio_for_total(self, total_ratio, gear):
        """Variator ratio giving ``total_ratio`` (engine→wheel) in step-up gear ``gear``."""
        c = self.cvpst
        rt = total_ratio / (self.vehicle.final_drive_ratio * self.gear_ratio(gear))
        return cv.variator_ratio_for(rt, c.rg, c.rcg)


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


def evaluate(
    pt: Powertrain,
    speed,
    rc,
    gear,
    rc_rate,
    throttle,
    hold_speed=None,
    road: Road | None = None,
    disengaged=None,
    clutch_locked=None,
    brake_force=None,
) -> Outputs:
    """Evaluate the powertrain at one instant.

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
        :class:`Outputs` with the acceleration and every physical quantity of interest.
    """
    road = road or Road()
    v = pt.vehicle
    r = v.wheel_radius
    rf = v.final_drive_ratio
    speed = ops.value(speed)
    throttle = ops.clip(ops.value(throttle), 0.0, 1.0)
    rc = ops.value(rc)
    rc_rate = ops.value(rc_rate)
    is_cvpst = pt.transmission == "cvpst"
    c = pt.cvpst

    holding = None
    if is_cvpst and hold_speed is not None:
        hold_speed = ops.value(hold_speed)
        holding = ops.logical_and(ops.isfinite(hold_speed), speed > 0.0)
        if holding if isinstance(holding, bool | np.bool_) else holding.any():
            want = ops.where(holding, hold_speed, 0.0) * r / ops.maximum(speed, 1e-9)
            rc_hold = pt.variator_ratio_for_total(want, gear)
            # A held ratio beyond a stop is not held: that car stays in rate mode at the stop.
            within = ops.logical_and(rc_hold >= c.rc_min - 1e-12, rc_hold <= c.rc_max + 1e-12)
            holding = ops.logical_and(holding, within)
            rc = ops.where(holding, ops.clip(rc_hold, c.rc_min, c.rc_max), rc)
        else:
            holding = None

    rtf = pt.transmission_ratio(rc, gear) * rf
    eta = pt.transmission_efficiency(rc, gear)
    if is_cvpst:
        rtf_per_rc = cv.cvpst_ratio_derivative(rc, c.rg, c.rcg) * pt.gear_ratio(gear) * rf
    else:
        rtf_per_rc = 0.0
        rc_rate = 0.0

    input_speed = rtf * speed / r
    if pt.launch == "rigid":
        slipping = input_speed < -1.0  # never: a bool (or bool array) of the right kind
        engine_speed = input_speed
        engine_torque = eng.engine_torque(engine_speed, throttle, pt.engine)
    else:
        w_launch = pt.clutch_speed
        if clutch_locked is None:
            slipping = input_speed < w_launch
        else:
            locked = clutch_locked
            if not isinstance(locked, bool) and (np.ndim(locked) == 0 or ops.is_scalar(speed)):
                locked = bool(np.all(locked))
            slipping = ops.logical_not(locked)
        engine_speed = ops.where(slipping, w_launch, input_speed)
        engine_torque = eng.engine_torque(engine_speed, throttle, pt.engine)
        engine_torque = ops.where(slipping, ops.maximum(engine_torque, 0.0), engine_torque)
    if disengaged is not None:
        if ops.is_scalar(speed) and not isinstance(disengaged, bool):
            disengaged = bool(np.all(disengaged))
        slipping = ops.logical_or(slipping, disengaged)
        engine_speed = ops.where(disengaged, ops.maximum(engine_speed, pt.engine.idle_speed), engine_speed)
        engine_torque = ops.where(disengaged, 0.0, engine_torque)
    input_torque = engine_torque
    i_t = v.transmission_inertia
    input_inertia = ops.where(slipping, i_t, pt.engine.inertia + i_t)

    load = veh.road_load(speed, v, road.grade_percent, road.wind, road.mass)
    resist = load
    if brake_force is not None:
        brake = ops.maximum(ops.value(brake_force), 0.0)
        moving = speed > 0.0
        resist = load + ops.where(moving, brake, 0.0)
    rtf_rate = rtf_per_rc * rc_rate
    accel = veh.longitudinal_acceleration(
        input_torque, rtf, eta, rtf_rate, input_inertia, speed, v,
        road.grade_percent, road.wind, road.mass, load=resist,
    )  # fmt: skip
    if brake_force is not None:
        # At standstill the brakes are static friction: they cancel a forward net force up to
        # ``brake`` and leave a backward one alone (the integrators stop a car rolling back).
        eta_dir = veh.directional_efficiency(input_torque, eta)
        m_eff = veh.effective_mass(rtf, eta_dir, input_inertia, v, road.mass)
        held = ops.where(accel > 0.0, ops.maximum(accel - brake / m_eff, 0.0), accel)
        accel = ops.where(moving, accel, held)
    if holding is not None:
        # Engine speed held: rtf a + ṙtf V = 0, so the input inertia drops out (module docstring).
        drive = input_torque * rtf * veh.directional_efficiency(input_torque, eta) / r
        m = v.total_mass if road.mass is None else road.mass
        if v.inertia_model == "mass_factor":
            m_eff = veh.effective_mass(rtf, eta, input_inertia, v, road.mass)
        else:
            m_eff = m + v.wheel_side_inertia / (r * r)
        a_hold = (drive - resist) / m_eff  # holding needs speed > 0: the brake acts in full
        accel = ops.where(holding, a_hold, accel)
        rtf_rate_hold = -rtf * a_hold / ops.maximum(speed, 1e-9)
        rtf_rate = ops.where(holding, rtf_rate_hold, rtf_rate)
        rc_rate = ops.where(holding, rtf_rate_hold / rtf_per_rc, rc_rate)

    fuel = eng.fuel_rate(engine_speed, engine_torque, throttle, pt.engine)
    if disengaged is not None:
        fuel = ops.where(disengaged, eng.fuel_rate(engine_speed, 0.0 * speed, 0.0, pt.engine), fuel)
    # Energy ledger: the torque that passes the transmission is the input torque less what the
    # input-side inertia takes, d(ω_in)/dt = (rtf a + ṙtf V) / r.
    if v.inertia_model == "mass_factor":
        net_input_power = input_torque * input_speed
    else:
        input_accel = (rtf * accel + rtf_rate * speed) / r
        net_input_power = (input_torque - input_inertia * input_accel) * input_speed
    trans_loss = (1.0 - veh.directional_efficiency(input_torque, eta)) * net_input_power
    clutch_loss = ops.where(slipping, input_torque * (engine_speed - input_speed), 0.0)
    if is_cvpst:
        share = cv.belt_power_share(rc, c.rg, c.rcg)
        belt = input_torque * share
    else:
        share = 0.0 * rtf
        belt = 0.0 * rtf
    brake_power = 0.0 * speed if brake_force is None else ops.where(moving, brake, 0.0) * speed
    out = Outputs(
        accel, engine_speed, engine_torque, input_speed, input_torque, throttle,
        rc if is_cvpst else np.nan * rtf, rc_rate, rtf, rtf_rate, eta, belt, share, fuel, slipping,
        load, engine_torque * engine_speed, trans_loss, clutch_loss, brake_power,
    )  # fmt: skip
    if ops.is_scalar(accel):
        return out
    shape = np.shape(accel)
    for x in out:
        if np.shape(x) != shape:
            return Outputs(*(np.broadcast_to(x, shape) for x in out))
    return out
