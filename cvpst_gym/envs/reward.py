"""Reward: progress, time, fuel and constraint terms, each weighted and each reported in ``info``.

Per step of length Δt, for a car at speed V (before V₀, after V₁), target Vt, start speed Vs:

``r = r_progress + r_time + r_fuel + r_overspeed + r_belt + r_stop + r_slip + r_miss + r_tracking
+ r_shift``

=============  ===========================================================  ==================
term           formula                                                      unit of the weight
=============  ===========================================================  ==================
r_progress     ``w_progress · (min(V₁, Vt) − min(V₀, Vt)) / (Vt − Vs)``     — (sums to 1)
r_time         ``−w_time · Δt_T``  (Δt_T: Δt, or on the step that reaches   1/s
               the target the time up to the located crossing)
r_fuel         ``−w_fuel · Δm_fuel``  (fuel burnt in the step, g)           1/g
r_overspeed    ``−w_overspeed · d_overspeed · Δt``                          1/s
r_belt         ``−w_belt · d_belt · Δt``                                    1/s
r_stop         ``−w_stop · d_stop · Δt``                                    1/s
r_slip         ``−w_slip`` once, when sustained belt slip ends the episode  —
r_miss         ``−w_miss · (1 + max(Vt − V₁, 0) / (Vt − Vs))`` once, when a  —
               budgeted task runs out of time
r_tracking     ``−w_tracking · min((V₁ − Vt)² / b², 25) · Δt`` (drive cycles:  1/s
               b = the ±2 km/h band; capped at 5 bands = 10 km/h)
r_shift        ``−w_shift · n_shifts`` (step-up shifts in the step)            per shift
=============  ===========================================================  ==================

The time term of the step that reaches the target charges only the time up to the located crossing
(``info["target_time_s"]``), so the time terms of an episode sum to exactly ``−w_time ·
time_to_target``: the reward prices the metric the results report, not the number of 0.1 s steps.
With whole steps charged, reaching the target earlier inside the last step earned nothing, and the
end-of-run kinetic-energy dump of the Accel optimum (0.1 s) was visible to an agent only when it
moved the crossing across a step boundary.

The d's are the constraint degrees of :mod:`cvpst_gym.envs.constraints`. :data:`PRESETS` holds the
weights of each task: Accel pays for time (0.1 per second against a total progress of 1), EcoAccel
for fuel (0.02 per gram: a full-throttle 0–100 km/h burns ≈ 40–50 g) and for missing the budget.
Cycle pays for tracking (1 per second at the edge of the band, 0.25 at half of it) and for fuel
(0.05 per gram: the default car burns ≈ 0.3–0.5 g/s on the cycles, so a tracker inside the band
pays about as much for fuel as for its tracking error); progress and time are off.

Shifts are not free. The step-up gearbox shifts with the total ratio held (eq. 5-13), so the model
books no energy for a shift, but a real one wears its synchronisers and interrupts the torque.
Every task pays 0.02 per shift: on the cycle that is the price of 0.4 g of fuel, so a strategy
shifting 684 times on UDDS (an optimum found while shifts were free) pays 13.7, about two thirds of
the fuel term of the whole cycle (≈ 20), for a saving the model prices at a few grams; the shifts
a cycle needs (an upshift and a downshift per acceleration, a few dozen on UDDS) cost about 1. On
Accel it is the time of 0.2 s, against one upshift per run. The dwell
(:attr:`cvpst_gym.envs.params.EnvParams.min_dwell`, 0.5 s) bounds the rate, not the number, of
shifts.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from cvpst_gym.physics.jit import njit_inline

TERMS = ("progress", "time", "fuel", "overspeed", "belt", "stop", "slip", "miss", "tracking", "shift")
"""Reward terms, in the order they are summed and reported (``info["reward_<term>"]``)."""
N_TERMS = len(TERMS)


@dataclass(frozen=True, slots=True)
class RewardWeights:
    """Weights of the reward terms (module docstring)."""

    progress: float = 1.0
    """Weight of the progress toward the target speed (the progress sums to 1 per episode)."""
    time: float = 0.1
    """Penalty per second of episode, 1/s."""
    fuel: float = 0.0
    """Penalty per gram of fuel, 1/g."""
    overspeed: float = 1.0
    """Penalty per second at overspeed degree 1, 1/s."""
    belt: float = 1.0
    """Penalty per second at belt degree 1, 1/s."""
    stop: float = 0.05
    """Penalty per second of full ratio command into a variator stop, 1/s."""
    slip: float = 1.0
    """One-off penalty when sustained belt slip terminates the episode."""
    miss: float = 0.0
    """One-off penalty scale when a budgeted task misses its target (EcoAccel)."""
    tracking: float = 0.0
    """Penalty per second of tracking error at the band's edge (drive cycles), 1/s."""
    shift: float = 0.02
    """Penalty per step-up shift (module docstring: 0.4 g of fuel on the cycle, 0.2 s on Accel)."""

    def __post_init__(self) -> None:
        """Every weight must be a finite number >= 0."""
        for f in fields(self):
            w = getattr(self, f.name)
            if not (isinstance(w, int | float) and np.isfinite(w) and w >= 0):
                raise ValueError(f"reward weight {f.name} must be a finite number >= 0, got {f.name}={w!r}")


PRESETS: dict[str, RewardWeights] = {
    "accel": RewardWeights(),
    "eco_accel": RewardWeights(time=0.0, fuel=0.02, miss=1.0),
    "cycle": RewardWeights(progress=0.0, time=0.0, fuel=0.05, tracking=1.0),
}
"""Default weights per task."""


TRACKING_CAP = 25.0
"""Cap of the normalised squared tracking error (5 bands = 10 km/h off): a car far off the trace
(after a stall or a very slow launch) is not punished without bound."""


def weights_vector(w: RewardWeights) -> np.ndarray:
    """The weights in the order of :data:`TERMS`, as the kernel reads them."""
    return np.array([getattr(w, k) for k in TERMS], dtype=float)


@njit_inline
def reward_terms_k(
    w: np.ndarray,
    dt: float,
    time_dt: float,
    speed_before: float,
    speed_after: float,
    target: float,
    start_speed: float,
    fuel_g: float,
    overspeed: float,
    belt: float,
    stop: float,
    slip_end: bool,
    missed: bool,
    tracking: bool,
    tracking_error: float,
    shifts: float,
    out: np.ndarray,
) -> float:
    """Each weighted term of one car (module docstring) into ``out`` (order :data:`TERMS`); returns the sum.

    ``time_dt`` is the time the time term charges (``dt``, or the time to the crossing on the step
    that reaches the target); ``tracking_error`` is ``(V₁ − Vt) / b``, used where ``tracking``
    (drive cycles); ``shifts`` the step-up shifts in the step.
    """
    span = max(target - start_speed, 1e-6)
    gap = max(target - speed_after, 0.0)
    out[0] = w[0] * ((min(speed_after, target) - min(speed_before, target)) / span)
    out[1] = 0.0 - w[1] * time_dt
    out[2] = -w[2] * fuel_g
    out[3] = -w[3] * dt * overspeed
    out[4] = -w[4] * dt * belt
    out[5] = -w[5] * dt * stop
    out[6] = -w[6] if slip_end else 0.0
    out[7] = -w[7] * (1.0 + gap / span) if missed else 0.0
    out[8] = -w[8] * dt * min(tracking_error * tracking_error, TRACKING_CAP) if tracking else 0.0
    out[9] = -w[9] * shifts
    total = 0.0
    for k in range(N_TERMS):
        total += out[k]
    return total
