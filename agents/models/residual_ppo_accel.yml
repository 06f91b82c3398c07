env_id: cvpst_gym/Accel-v0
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
n_timesteps: 1500000
env_wrapper:
- agents.residual.ResidualWrapper:
    base: redline
    scale:
    - 0.5
    - 0.5
env_kwargs:
  reward:
    time: 1.0
residual: redline
residual_scale:
- 0.5
- 0.5
eval_env_kwargs: {}
config_file: ppo.yml  # the shipped config (the run recorded its path, cvpst_gym/configs/ppo.yml); retrained 2026-12-20, seed 0, best eval
eval_freq: 10000
wall_time_s: 736.2
timesteps_done: 1501184
