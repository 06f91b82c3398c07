# A training sweep for `cvpst sweep` (agents.sweep): algorithm x hyperparameters x seeds. Each trial
# is a `cvpst train` run (its config: the algorithm's file with the trial's hyperparameters over the
# env's section, saved as DIR/runs/<index>.yml), then its best model on the nominal episode.
#   cvpst sweep --config sweep_train.yml --out runs/sweep-train
# Results measured on this project's machine: docs/sweeps.md.
kind: train
env: cvpst_gym/Accel-v0
seed: 0                       # the draw of the hyperparameters
seeds: [1, 2, 3]
timesteps: 30000
eval_episodes: 1              # nominal episodes for the best model (the env is deterministic)
algos:
  ppo: {config: ppo_scratch.yml}
  sac: {config: sac.yml}
search:                       # per algorithm; a value, a list, {uniform: [lo, hi]} or {choice: [...]}
  ppo: {learning_rate: 3.0e-4}
num_samples: 1                # hyperparameter draws per algorithm (each run with every seed)
