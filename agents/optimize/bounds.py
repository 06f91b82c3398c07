"""A lower bound on Accel's time to the target: a relaxation that every trajectory of the env obeys.

Every trajectory of the env satisfies three relaxed laws (nominal episode: level road, the task's
wind and payload):

1. **grip:** the tyres carry at most μ N, so ``m a ≤ μ N(a) − R(V)`` — ``a ≤ a_grip(V)``
   (:func:`cvpst_gym.physics.vehicle.grip_acceleration_k`, load transfer included);
2. **power:** the power that reaches the car, ``M' V a + R(V) V`` (``M' = m + I_w / r²``, the
   wheel-side inertia), is at most ``P_car(V) − η dE_in/dt``, where ``E_in = ½ I_in ωe²`` is the
   input side's rotational energy and ``P_car(V)`` (:func:`car_power_bound`) the most that any
   ratio and gear can pass at the car's speed ``V``:

   * clutch locked (or a rigid launch): the engine turns at the input shaft's speed
     ``ω = rtf(rc, g) V / r``, so ``P_car ≤ max over (rc, g) of η(rc, g) (P_wot(ω) − P_acc)``
     with ``ω`` up to the rev limiter's cut (above the redline: a controller that overspeeds is
     bounded too);
   * clutch slipping (possible while some ratio keeps the input shaft under the launch speed):
     the engine is held at the launch speed ``ω_l`` and the shaft turns slower, so
     ``P_car ≤ η_max (P_wot(ω_l) − P_acc)``;
3. **stored energy:** ``E_in`` never exceeds its value at the rev limiter's cut and ends at no less
   than ``½ I_in (rtf_min V_T / r)²`` (locked clutch, the smallest total ratio), so the input side
   can give the car at most ``C = η_max (E_in(cut) − E_in,end)``.

Without the stored energy the fastest trajectory accelerates on ``a(V) = min(a_grip, a_power)``,
``a_power = (P_car(V) − R V) / (M' V)``: its time ``T_0`` to ``V_T``. A joule the input side gives
back at speed ``V`` where power limits the car shortens the run by at most ``1 / (M' V a_power(V))``
seconds (where the tyres limit it, by nothing), so the bound is ``T_0 − C / min(M' V a_power)``
over the speeds where power limits. It gives away the engine's part-load efficiency, its
spin-up while power limits the car, and every coupling of speed, ratio and gear across time
(the ratio rate limit, the step-up shift): a dynamic programme would be tighter.

**What it assumes.** Energy the input side stores and gives back is credited once, at the best
efficiency. A controller that cycled the engine speed up and down while power limits the car
could in principle store at a worse efficiency than it returns at, and gain the difference
(≤ η_max − η_min of each joule cycled); the bound does not price that (cycling takes the engine off
its best speed, which costs more than it gains, but that is not proven here).

Until 2026-12-15 the power law was the constant ``η_max (P_max − P_acc)`` at every speed (8.107 s
on the nominal episode); :func:`car_power_bound` at the car's speed is 1–8.5 % lower from 55 km/h on.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from cvpst_gym.physics import engine as eng
from cvpst_gym.physics import vehicle as veh


def ratio_extremes(pt: Any, n_ratio: int = 801) -> tuple[float, float]:
    """The best efficiency of any ratio and gear, and the smallest total ratio engine → wheels."""
    rc = np.linspace(pt.cvpst.rc_min, pt.cvpst.rc_max, n_ratio)
    eta_max = max(float(np.max(pt.transmission_efficiency(rc, g))) for g in range(pt.n_gears))
    rtf_min = min(float(np.min(pt.transmission_ratio(rc, g))) for g in range(pt.n_gears))
    return eta_max, rtf_min * pt.vehicle.final_drive_ratio


def car_power_bound(pt: Any, speeds: np.ndarray, n_ratio: int = 801) -> np.ndarray:
    """The most power (W) any ratio and gear can pass to the car at each of ``speeds`` (m/s).

    The module docstring's law 2 without the inertia term: locked, the best of
    ``η(rc, g) (P_wot(ω) − P_acc)`` over ``n_ratio`` variator ratios per gear with the engine at
    the input shaft's speed ``ω`` (no more than the rev limiter's cut); slipping (a clutch launch,
    at speeds where some ratio keeps the shaft under the launch speed),
    ``η_max (P_wot(ω_l) − P_acc)``. The ratio grid's step (0.0025 at 801 ratios) moves the bound
    by under 1e-4 s on the nominal episode.
    """
    v, e = pt.vehicle, pt.engine
    speeds = np.asarray(speeds, dtype=float)
    rc = np.linspace(pt.cvpst.rc_min, pt.cvpst.rc_max, n_ratio)
    best = np.full(speeds.shape, -np.inf)
    for g in range(pt.n_gears):
        rtf = np.asarray(pt.transmission_ratio(rc, g), dtype=float) * v.final_drive_ratio
        eta = np.asarray(pt.transmission_efficiency(rc, g), dtype=float) * np.ones_like(rc)
        for part in np.array_split(np.arange(speeds.size), max(1, speeds.size // 500)):
            w = np.outer(speeds[part], rtf / v.wheel_radius)  # engine = input shaft, locked
            p = eta * (w * np.asarray(eng.wot_torque(w, e), dtype=float) - e.accessory_power)
            p = np.where(w <= e.fuel_cut_speed, p, -np.inf)
            best[part] = np.maximum(best[part], p.max(axis=1))
        # The best power lies at the cut's speed where a ratio reaches it: that ratio exactly.
        with np.errstate(divide="ignore"):
            rc_cut = np.asarray(pt.variator_ratio_for_total(e.fuel_cut_speed * v.wheel_radius / speeds, g))
        rc_cut = np.clip(np.nan_to_num(rc_cut, nan=pt.cvpst.rc_max), pt.cvpst.rc_min, pt.cvpst.rc_max)
        w = np.asarray(pt.transmission_ratio(rc_cut, g)) * v.final_drive_ratio * speeds / v.wheel_radius
        w = np.minimum(w, e.fuel_cut_speed)  # equal where in range; rounding must not cross the cut
        eta = np.asarray(pt.transmission_efficiency(rc_cut, g), dtype=float)
        p = eta * (w * np.asarray(eng.wot_torque(w, e), dtype=float) - e.accessory_power)
        best = np.maximum(best, p)
    if pt.launch == "clutch":
        eta_max, rtf_min = ratio_extremes(pt, n_ratio)
        w_l = pt.clutch_speed
        slip = eta_max * (w_l * float(eng.wot_torque(w_l, e)) - e.accessory_power)
        can_slip = speeds * rtf_min / v.wheel_radius < w_l
        best = np.where(can_slip, np.maximum(best, slip), best)
    return best


def accel_time_bound(params: Any, n: int = 10001) -> dict[str, float]:
    """The relaxation's time to the target (module docstring) for the env described by ``params``.

    ``params`` is an env's :class:`cvpst_gym.envs.params.EnvParams`; returns the bound (s) and
    its ingredients: ``time_without_credit_s`` (``T_0``), ``credit_j`` (``C``),
    ``min_net_power_w`` (the smallest ``M' V a_power`` where power limits), ``eta_max``,
    ``p_max_w`` (the engine's largest full-load power less the accessories) and
    ``p_car_kw_at`` (``P_car`` at 20, 40, …, 100 km/h).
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
    eta_max, rtf_min = ratio_extremes(pt)
    i_in = e.inertia + v.transmission_inertia
    v_t = task.target_speed
    e_end = 0.5 * i_in * (rtf_min * v_t / v.wheel_radius) ** 2
    credit = eta_max * max(0.5 * i_in * e.fuel_cut_speed**2 - e_end, 0.0)
    # One grid of 2n - 1 speeds: its even points for the trapezoid rule, its odd ones the midpoints.
    fine = np.linspace(0.0, v_t, 2 * n - 1)
    p = veh.pack(v)
    resist = np.asarray(veh.road_load(fine, v, grade_percent=0.0, wind=params.wind, mass=m), dtype=float)
    a_grip = np.array([veh.grip_acceleration_k(p, m, 1.0, r, 0.0) for r in resist])
    net = car_power_bound(pt, fine) - resist * fine
    with np.errstate(divide="ignore", invalid="ignore"):
        a_power = np.where(fine > 0, net / (m_eff * fine), np.inf)
    a = np.minimum(a_grip, a_power)
    if not np.all(a > 0):
        raise ValueError("the car cannot reach the target under the relaxation (a <= 0 on the way)")
    inv = 1.0 / a[::2]
    speeds = fine[::2]
    t_trap = float(np.sum(0.5 * (inv[1:] + inv[:-1]) * np.diff(speeds)))
    t_mid = float(np.sum(np.diff(speeds) / a[1::2]))
    t0 = min(t_trap, t_mid)  # the two rules agree to < 1e-6 s on this grid; the smaller is kept
    limited = (fine > 0) & (a_power < a_grip)
    min_net = float(np.min(net[limited])) if np.any(limited) else np.inf
    kmh = (20, 40, 60, 80, 100)
    p_at = car_power_bound(pt, np.array(kmh) / 3.6)
    return {
        "time_s": t0 - credit / min_net,
        "time_without_credit_s": t0,
        "credit_j": credit,
        "min_net_power_w": min_net,
        "eta_max": eta_max,
        "p_max_w": p_max,
        "p_car_kw_at": {f"{k} km/h": float(p_k) / 1e3 for k, p_k in zip(kmh, p_at, strict=True)},
    }
