"""A lower bound on Accel's time to the target: a relaxation that every trajectory of the env obeys.

Every trajectory of the env satisfies three relaxed laws (nominal episode: level road, the task's
wind and payload):

1. **grip:** the tyres carry at most μ N, so ``m a ≤ μ N(a) − R(V)`` — ``a ≤ a_grip(V)``
   (:func:`cvpst_gym.physics.vehicle.grip_acceleration_k`, load transfer included);
2. **power:** the power that reaches the car, ``M' V a + R(V) V`` (``M' = m + I_w / r²``, the
   wheel-side inertia), is at most ``η_max (P_max − P_acc − dE_in/dt)``: the engine's largest
   full-load power up to the rev limiter's cut (above the redline: a controller that overspeeds is
   bounded too) less the accessories, and less what spins up the input-side
   inertia ``E_in = ½ I_in ωe²``, through the best efficiency of any ratio and gear;
3. **stored energy:** ``E_in`` never exceeds its value at the rev limiter's cut and ends at no less than
   ``½ I_in (rtf_min V_T / r)²`` (locked clutch, the smallest total ratio).

Relaxing the coupling between them (any split of the engine's power, free storage while the tyres
limit the car), the fastest trajectory accelerates on ``min(a_grip, a_power)`` and hands all the
energy that can be stored, ``η_max (E_in(redline) − E_in,end)``, to the car at the very end,
where a joule costs the most time. So the time to ``V_T`` is at least the time to the speed that
leaves exactly that energy: :func:`accel_time_bound`. It is a bound, not an estimate: looser than
a dynamic programme (the engine's efficiency, its spin-up and the transmission's real efficiency
are all given away), but no controller of the env can beat it.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from cvpst_gym.physics import engine as eng
from cvpst_gym.physics import vehicle as veh


def accel_time_bound(params: Any, n: int = 20001) -> dict[str, float]:
    """The relaxation's time to the target (module docstring) for the env described by ``params``.

    ``params`` is an env's :class:`cvpst_gym.envs.params.EnvParams`; returns the bound (s) and
    its ingredients (``p_max_w``, ``eta_max``, ``credit_j``, ``v_release_kmh``).
    """
    pt = params.powertrain
    v = pt.vehicle
    e = pt.engine
    task = params.task
    if task.initial_speed != 0.0:
        raise ValueError(f"the bound starts from standstill, got initial_speed={task.initial_speed}")
    m = v.total_mass + params.payload
    m_eff = m + v.wheel_side_inertia / v.wheel_radius**2
    w = np.linspace(e.idle_speed, e.fuel_cut_speed, 2001)
    p_max = float(np.max(w * np.asarray(eng.wot_torque(w, e)))) - e.accessory_power
    rc = np.linspace(pt.cvpst.rc_min, pt.cvpst.rc_max, 401)
    eta_max = max(float(np.max(pt.transmission_efficiency(rc, g))) for g in range(pt.n_gears))
    rtf_min = min(float(pt.transmission_ratio(pt.cvpst.rc_min, g)) for g in range(pt.n_gears))
    rtf_min *= v.final_drive_ratio
    i_in = e.inertia + v.transmission_inertia
    v_t = task.target_speed
    e_end = 0.5 * i_in * (rtf_min * v_t / v.wheel_radius) ** 2
    credit = eta_max * max(0.5 * i_in * e.fuel_cut_speed**2 - e_end, 0.0)
    v_release = float(np.sqrt(max(v_t**2 - 2.0 * credit / m_eff, 0.0)))
    speeds = np.linspace(0.0, v_release, n)
    p = veh.pack(v)
    resist = np.asarray(veh.road_load(speeds, v, grade_percent=0.0, wind=params.wind, mass=m), dtype=float)
    a_grip = np.array([veh.grip_acceleration_k(p, m, 1.0, r, 0.0) for r in resist])
    with np.errstate(divide="ignore"):
        a_power = (eta_max * p_max - resist * speeds) / (m_eff * speeds)
    a = np.minimum(a_grip, np.where(speeds > 0, a_power, np.inf))
    if not np.all(a > 0):
        raise ValueError("the car cannot reach the target under the relaxation (a <= 0 on the way)")
    inv = 1.0 / a
    t = float(np.sum(0.5 * (inv[1:] + inv[:-1]) * np.diff(speeds)))
    # Trapezoid and midpoint rules on this grid agree to < 1e-6 s; the smaller is kept.
    mid = 0.5 * (speeds[1:] + speeds[:-1])
    r_mid = np.asarray(veh.road_load(mid, v, grade_percent=0.0, wind=params.wind, mass=m), dtype=float)
    a_mid = np.minimum(
        np.array([veh.grip_acceleration_k(p, m, 1.0, r, 0.0) for r in r_mid]),
        (eta_max * p_max - r_mid * mid) / (m_eff * mid),
    )
    t_mid = float(np.sum(np.diff(speeds) / a_mid))
    return {
        "time_s": min(t, t_mid),
        "p_max_w": p_max,
        "eta_max": eta_max,
        "credit_j": credit,
        "v_release_kmh": v_release * 3.6,
    }
