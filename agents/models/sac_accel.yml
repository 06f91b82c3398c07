env_id: cvpst_gym/Accel-v0
seed: 3
algo: sac
policy: MlpPolicy
n_envs: 4
normalize: true
learning_rate: 0.00073
buffer_size: 300000
learning_starts: 5000
batch_size: 256
gamma: 0.99
tau: 0.02
train_freq: 1
gradient_steps: 4
ent_coef: auto
policy_kwargs:
  net_arch:
  - 128
  - 128
  use_sde: false
callback: agents.callbacks.PhysicsMetricsCallback
n_timesteps: 100000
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
residual: null
residual_scale:
- 0.5
- 0.5
eval_env_kwargs: {}
config_file: sac.yml  # the shipped config; the run copied it unchanged (runs/sweep-sac-accel-time/runs/00002, seed 3, best eval)
wall_time_s: 690.0
timesteps_done: 100000
