"""The CVPST design equations of thesis section 4.3 (eq. 4-20 … 4-32).

Batch-friendly: plain arithmetic, so floats and NumPy arrays both work. The step-up continuity
bound (eq. 4-30) is the CVPST's own kinematics and lives with it,
:func:`cvpst_gym.physics.cvpst.min_second_step_up_ratio`; it is re-exported here.
"""

from __future__ import annotations

from cvpst_gym.physics.cvpst import cvpst_ratio, min_second_step_up_ratio

__all__ = [
    "continuity_rt_min",
    "crossover_coefficient",
    "crossover_ratio_for_belt_share",
    "cruise_step_up_ratio",
    "first_step_up_ratio",
    "gear_ratios_from_spans",
    "min_second_step_up_ratio",
    "overdrive_step_up_ratio",
    "peak_efficiency_ratio",
    "rt_min_for_crossover",
]


def gear_ratios_from_spans(rt_max, rt_min, rc_max, rc_min):
    """Planetary and counter-shaft gear ratios from the ratio spans (eq. 4-23, 4-24).

    Args:
        rt_max: CVPST ratio wanted at ``rc = rc_max``.
        rt_min: CVPST ratio wanted at ``rc = rc_min``.
        rc_max: largest variator ratio.
        rc_min: smallest variator ratio.

    Returns:
        ``(rg, rcg)``. Not checked: a zero denominator raises ``ZeroDivisionError`` for floats and
        gives ``inf`` for arrays; :func:`design_cvpst` checks the result.
    """
    # eq. 4-23
    rg = (rt_max * rc_min - rc_max * rt_min) / (
        rt_max * rc_min * (rt_min - 1.0) - rt_min * rc_max * (rt_max - 1.0)
    )
    # eq. 4-24
    rcg = (
        rc_max
        * rc_min
        * (rt_max - rt_min)
        / (rt_min * rc_max * (rt_max - 1.0) - rt_max * rc_min * (rt_min - 1.0))
    )
    return rg, rcg


def rt_min_for_crossover(rcm, rt_max, rc_max, rc_min):
    """Smallest CVPST ratio for crossover ratio ``rcm`` with ``rt_max`` kept (eq. 4-25).

    ``rt_min = (rc_min / rc_max) · (rcm + rc_max) / (rcm + rc_min) · rt_max``.
    """
    return rc_min / rc_max * (rcm + rc_max) / (rcm + rc_min) * rt_max  # eq. 4-25


def crossover_ratio_for_belt_share(belt_share, rc_max):
    """Crossover ratio ``rcm = rcg / rg`` for a belt torque share at ``rc = rc_max`` (eq. 4-26).

    ``rcm = rc_max · T_CVT / T_PGT`` with ``T_CVT = share · T_in``, ``T_PGT = T_in − T_CVT``.
    """
    return rc_max * belt_share / (1.0 - belt_share)  # eq. 4-26


def crossover_coefficient(rcm, rc_max, rc_min):
    """Crossover coefficient ``c0 = (rcm − rc_min) / (rc_max − rc_min)`` (inverse of eq. 4-20)."""
    return (rcm - rc_min) / (rc_max - rc_min)


def peak_efficiency_ratio(rg, rcg):
    """CVPST ratio at ``rc = 1``, where its efficiency peaks: ``rth = (1 + rg)/(rg + rcg)``."""
    return cvpst_ratio(1.0, rg, rcg)  # eq. 4-4 at rc = 1 (text before eq. 4-31)


def first_step_up_ratio(rto_max, rt_max):
    """First step-up gear ratio ``rst1 = rto_max / rt_max`` (eq. 4-29)."""
    return rto_max / rt_max


def cruise_step_up_ratio(rg, rcg, engine_max_speed, wheel_radius, max_speed, final_drive):
    """Second step-up ratio that puts the variator at ``rc = 1`` at ``max_speed`` (eq. 4-31).

    ``rst2 = ωemax r (rg + rcg) / (Vmax rf (1 + rg))``: the thesis's form has ``3.6`` because it
    takes Vmax in km/h; here every argument is SI.

    Args:
        rg: sun/ring radius ratio.
        rcg: counter-shaft/control gear ratio.
        engine_max_speed: engine maximum operating speed ωemax, rad/s.
        wheel_radius: wheel radius r, m.
        max_speed: target vehicle speed Vmax, m/s.
        final_drive: final drive ratio rf.
    """
    return (
        engine_max_speed * wheel_radius / (max_speed * final_drive) / (peak_efficiency_ratio(rg, rcg))
    )  # eq. 4-31


def overdrive_step_up_ratio(rto_min, rg, rcg):
    """Second step-up ratio from the smallest overall ratio, ``rst2 = rto_min / rth`` (eq. 4-32)."""
    return rto_min / peak_efficiency_ratio(rg, rcg)  # eq. 4-32


def continuity_rt_min(rst1, rst2, rt_max):
    """CVPST ratio span end that makes eq. 4-30 an equality: ``rt_min = rst2 rt_max / rst1``.

    The thesis's remedy (4.3.3) when the second step-up ratio is too small.
    """
    return rst2 * rt_max / rst1
