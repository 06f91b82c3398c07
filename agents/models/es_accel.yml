env_id: cvpst_gym/Accel-v0
seed: 3
algo: es
policy: MlpPolicy
normalize: false
pairs: 64
sigma: 0.02
learning_rate: lin_0.01
weight_decay: 0.005
episodes: 1
nominal_episode: true
policy_kwargs:
  net_arch:
  - 32
  - 32
n_timesteps: 40000000
sigma_final: 0.002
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
    belt: 0.0
  constraints:
    overspeed_margin: 0.002
n_envs: 16
residual: null
residual_scale:
- 0.5
- 0.5
eval_env_kwargs: {}
config_file: es.yml  # the shipped config (the run recorded its path): its Accel section as shipped; runs/es-accel-sf-seed3 (seed 3); final model
eval_freq: 10000
wall_time_s: 300.3
timesteps_done: 40005025
