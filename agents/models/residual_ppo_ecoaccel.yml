env_id: cvpst_gym/EcoAccel-v0
seed: 0
policy: MlpPolicy
n_envs: 16
normalize: true
n_steps: 128
batch_size: 256
n_epochs: 10
gamma: 0.99
gae_lambda: 0.95
learning_rate: 3.0e-05
clip_range: 0.2
ent_coef: 0.0
max_grad_norm: 0.5
policy_kwargs:
  net_arch:
  - 64
  - 64
  log_std_init: -3.0
n_timesteps: 1000000
env_kwargs:
  reward:
    fuel: 0.1
    miss: 5.0
residual: ool
residual_scale:
- 0.5
- 0.5
config_file: configs/ppo.yml  # trained from a temporary worktree of commit 5bb42b7
stopped_at_timesteps: 580000
best_model_timesteps: 100000
note: 'stopped by hand at 580000 steps: the default-task eval reward had declined
  since its best'
