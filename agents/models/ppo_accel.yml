env_id: cvpst_gym/Accel-v0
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
n_timesteps: 5000000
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
  reward:
    time: 1.0
    overspeed: 10.0
  constraints:
    overspeed_margin: 0.01
residual: null
residual_scale:
- 0.5
- 0.5
eval_env_kwargs: {}
config_file: ppo_scratch.yml  # the shipped config, run to 5 M steps: runs/sweep-ppo-accel-sharp/runs/00000 (seed 1, 2.5 M steps), resumed with --timesteps 5000000 (runs/ppo-accel-5m); final model
wall_time_s: 4312.4  # 3,768 s for the first 2.5 M steps beside another training run, 544 s for the rest alone
timesteps_done: 5002656
