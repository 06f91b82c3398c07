env_id: cvpst_gym/Cycle-v0
seed: 2
algo: ppo
policy: MlpPolicy
n_envs: 16
normalize: true
n_steps: 256
batch_size: 1024
n_epochs: 10
gamma: 0.99
gae_lambda: 0.95
learning_rate: 0.0003
clip_range: 0.2
ent_coef: 0.0
max_grad_norm: 0.5
policy_kwargs:
  net_arch:
  - 64
  - 64
  log_std_init: -0.5
callback: agents.callbacks.PhysicsMetricsCallback
n_timesteps: 1000000
env_kwargs:
  cycle:
  - udds
  - hwfet
  window_s: 150.0
  random_offset: true
residual: null
residual_scale:
- 0.5
- 0.5
eval_env_kwargs:
  cycle: udds
config_file: ppo_scratch.yml  # the shipped config, its Cycle section (the sweep set 1M steps); trained at commit 3a2f862 by cvpst sweep (runs/sweep-ppo-cycle, trial 00001), seed 2, the best whole-UDDS evaluation (1M steps)
wall_time_s: 352.3
timesteps_done: 1003520
