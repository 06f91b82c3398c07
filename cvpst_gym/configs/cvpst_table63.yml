# The CVPST of the gear-size example, thesis table 6-3 (planetary diametral pitch 4, step-up 3).
# Use it with `cvpst: cvpst_table63.yml` in a composed file, or cvpst_gym.config.load_cvpst().
#
# Why rst2 is not table 6-3's 0.484 (31/15 teeth inverted, 15/31): with rg 0.28 and rcg 0.5714
# the CVPST ratio (eq. 4-4) spans rtmax = rt(rc 2.5) = 2.5169 … rtmin = rt(rc 0.5) = 0.8996. After
# the step-up shift at rc_min the variator must jump back so that the total ratio is unchanged
# (eq. 5-13, rt = rtmin·rst1/rst2 ≤ rtmax), which needs rst2 ≥ rst1·rtmin/rtmax (eq. 4-31)
# = 1.5556 · 0.8996 / 2.5169 = 0.5560. With 0.484, 0.484 · 2.5169 = 1.218 < 1.5556 · 0.8996 = 1.399:
# a ratio gap the variator cannot bridge (the 0.46/0.484 belong to the overdrive redesign of 4.3.3,
# rg 0.19, rcg 0.71, cvpst.yml). The thesis program's remedy (appendix A) is to raise rst2
# to the continuity value, done here (rounded up so the check holds).

rg: 0.28                       # sun/ring = 28/100 teeth (7 in / 25 in), table 6-3
rcg: 0.571429                  # counter-shaft/control = 32/56 teeth (8 in / 14 in), table 6-3
rc_max: 2.5                    # thesis table 6-1
rc_min: 0.5                    # thesis 4.3.3 and fig. 5-2
step_up_ratios: [1.555556, 0.556002]  # rst1 = 28/18 teeth (table 6-3); rst2 = rst1·rtmin/rtmax (continuity, see above)
step_up_efficiency: 0.9912     # the program's one eitagear; fitted on the five-speed (docs/calibration.md)
efficiency_low: [-36.091, 69.84, 59.47]    # eq. 5-17, 0.5 ≤ rc ≤ 1.0
efficiency_high: [-4.2592, 7.9364, 89.54]  # eq. 5-17, 1.0 ≤ rc ≤ 2.0
efficiency_outside: extrapolate  # thesis program practice up to rc 2.5
belt_torque_capacity: 150.0    # N·m; thesis: not given; assumed (as cvpst.yml)
rc_rate_max: 4.0               # 1/s; assumed (as cvpst.yml)
