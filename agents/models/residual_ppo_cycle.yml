env_id: cvpst_gym/Cycle-v0
seed: 0
algo: ppo
policy: MlpPolicy
n_envs: 16
normalize: true
n_steps: 128
batch_size: 256
n_epochs: 10
gamma: 0.99
gae_lambda: 0.95
learning_rate: 0.0001
clip_range: 0.2
ent_coef: 0.0
max_grad_norm: 0.5
policy_kwargs:
  net_arch:
  - 64
  - 64
  log_std_init: -3.0
callback: agents.callbacks.PhysicsMetricsCallback
n_timesteps: 600000
env_wrapper:
- agents.residual.ResidualWrapper:
    base: cycle-tracker
    scale:
    - 0.5
    - 0.2
env_kwargs:
  cycle:
  - udds
  - hwfet
  window_s: 150.0
  random_offset: true
residual: cycle-tracker
residual_scale:
- 0.5
- 0.2
eval_env_kwargs:
  cycle: udds
config_file: ppo.yml  # the shipped config (the run recorded its path, cvpst_gym/configs/ppo.yml); retrained 2026-12-20, seed 0, best eval
eval_freq: 50000
wall_time_s: 476.2
timesteps_done: 600064
