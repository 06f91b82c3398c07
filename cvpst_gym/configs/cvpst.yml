# The CVPST of the simulation: the thesis's overdrive redesign (section 4.3.3), the only set whose
# numbers agree with table 6-1 (CVPST ratio 2.51 … 0.74 ≈ "2.5 ~ 0.75", step-up 1.55 and 0.46, and
# step-up continuity 0.46 · 2.51 = 1.155 ≥ 1.55 · 0.74 = 1.146, eq. 4-31).
# The table 6-3 gear set is cvpst_table63.yml.
# Component file for cvpst_gym.physics.cvpst.CVPSTParams, loaded by cvpst_gym.config.load_cvpst.
# These values equal the dataclass defaults (tests/test_config.py).

rg: 0.19                       # sun/ring ratio (eq. 4-1); thesis 4.3.3 overdrive redesign
rcg: 0.71                      # counter-shaft/control gear ratio (eq. 4-1); thesis 4.3.3 overdrive redesign
rc_max: 2.5                    # largest variator ratio; thesis table 6-1
rc_min: 0.5                    # smallest variator ratio; thesis 4.3.3 and fig. 5-2
step_up_ratios: [1.55, 0.46]   # rst1, rst2; thesis table 6-1, eq. 4-28 and 4-32 (overdrive)
step_up_efficiency: 0.9912     # the program's one eitagear; fitted on the five-speed (docs/calibration.md)
efficiency_low: [-36.091, 69.84, 59.47]    # ηt % = a rc² + b rc + c for 0.5 ≤ rc ≤ 1.0; eq. 5-17
efficiency_high: [-4.2592, 7.9364, 89.54]  # ηt % for 1.0 ≤ rc ≤ 2.0; eq. 5-17
efficiency_outside: extrapolate  # beyond 0.5…2.0: "extrapolate" (thesis program, 82.8 % at 2.5) or "clamp"
belt_torque_capacity: 150.0    # N·m at the primary pulley; thesis: not given; assumed small-car metal V-belt
rc_rate_max: 4.0               # |d rc/dt| limit, 1/s (2.5 → 0.5 in 0.5 s); assumed, fast hydraulic actuation
