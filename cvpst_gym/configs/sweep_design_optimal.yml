# Design and control together: the thesis's design and the front designs of sweep_design.yml (the
# redline front, sample-24 and sample-40, and the fastest under ool, sample-4) each driven by its own
# optimum, as `cvpst optimize` finds it (shooting on the 0-100 km/h run, DP over the whole UDDS),
# to see whether the ranking of designs under the baselines holds under optimal control.
#   cvpst sweep --config sweep_design_optimal.yml --out runs/sweep-design-optimal
# A trial here takes minutes, not a second (docs/sweeps.md); effort and grid are below.
kind: design
num_samples: 0
include_thesis: true
designs:
  - {name: sample-24, belt_share: 0.623884, rt_max: 2.53629, rto_min: 0.657684, step_up_mode: overdrive,
     continuity_remedy: raise_rst2, final_drive: 4.2545, belt_torque: 150.0}
  - {name: sample-40, belt_share: 0.66613, rt_max: 2.27644, rto_min: 0.614713, step_up_mode: overdrive,
     continuity_remedy: raise_rst2, final_drive: 4.29508, belt_torque: 150.0}
  - {name: sample-4, belt_share: 0.56825, rt_max: 2.58831, rto_min: 0.723077, step_up_mode: cruise,
     continuity_remedy: raise_rst2, final_drive: 4.39777, belt_torque: 150.0}
controllers: [optimal]
tasks: [accel, udds]
optimal: {effort: 1.0, dp_ratio_points: 21, population: 64}
trials_per_task: 1       # trials of minutes: one per Tune task, so both cores work
