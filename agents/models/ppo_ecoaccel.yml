env_id: cvpst_gym/EcoAccel-v0
seed: 1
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
n_timesteps: 2000000
env_kwargs:
  randomize:
    grade_percent:
    - -3
    - 5
    payload_kg:
    - 0
    - 300
    wind_kmh:
    - -20
    - 30
    initial_speed_kmh:
    - 0
    - 30
residual: null
residual_scale:
- 0.5
- 0.5
eval_env_kwargs: {}
config_file: ppo_scratch.yml  # its EcoAccel-v0 section (this run read a copy of it that spelt out gamma 0.99, the default): runs/ppo-eco-g0.99-seed1 (seed 1); final model
wall_time_s: 291.3  # beside a second training run on the 2 cores
timesteps_done: 2002944
