# A design sweep for `cvpst sweep` (agents.sweep): CVPST designs from the thesis's design procedure
# (section 4.3, appendix A; cvpst_gym.design) x controllers. Each trial designs the CVPST, builds the
# car and drives 0-100 km/h (Accel-v0), EcoAccel-v0, and whole UDDS and HWFET (Cycle-v0).
#   cvpst sweep --config sweep_design.yml --out runs/sweep-design
# Results measured on this project's machine: docs/sweeps.md.
kind: design
seed: 0                  # the draw of the designs below
num_samples: 64          # designs drawn from `search` (--num-samples overrides)
include_thesis: true     # the simulated car (cvpst.yml, the thesis's 4.3.3 overdrive redesign) as a design
designs:                 # explicit designs besides the drawn ones (design inputs, YAML units)
  - {name: thesis-procedure, crossover: 0.75, continuity_remedy: lower_rt_min}   # 4.3.3 through the procedure
  - {name: thesis-40pct, belt_share: 0.4}                                         # 4.3.3's 40 % belt share
search:                  # a value, a list (one drawn per design), {uniform: [lo, hi]} or {choice: [...]}
  belt_share: {uniform: [0.3, 0.7]}        # belt torque share at rc_max: the design case 2 of appendix A
  rt_max: {uniform: [2.2, 2.8]}            # largest CVPST ratio
  rto_min: {uniform: [0.6, 0.8]}           # smallest overall ratio (overdrive step-up mode)
  step_up_mode: [overdrive, cruise]
  continuity_remedy: [raise_rst2, lower_rt_min]
  final_drive: {uniform: [3.6, 4.4]}       # the design's and the car's final drive
  belt_torque: [120.0, 150.0]              # belt capacity, N·m (the car's default is 150)
controllers: [redline, ool]   # reach-speed baselines; the cycles are then driven by the cycle tracker
tasks: [accel, ecoaccel, udds, hwfet]
optimal: {effort: 1.0, dp_ratio_points: 21, population: 64}   # used by the `optimal` controller only
trials_per_task: 8       # most trials one Tune task runs in a row (fewer at the end): Tune's cost per task is shared (docs/sweeps.md)
