env_id: cvpst_gym/EcoAccel-v0
seed: 1
algo: es
policy: MlpPolicy
normalize: false
pairs: 64
sigma: 0.02
learning_rate: lin_0.01
weight_decay: 0.005
episodes: 4
nominal_episode: true
policy_kwargs:
  net_arch:
  - 32
  - 32
n_timesteps: 40000000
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
n_envs: 16
residual: null
residual_scale:
- 0.5
- 0.5
eval_env_kwargs: {}
config_file: es.yml  # the shipped config (the run recorded its path); runs/es-eco-k4-seed1 (seed 1), whose --hyperparams below are the values es.yml now ships; final model
hyperparams:
- episodes:4
- n_timesteps:4e7
eval_freq: 10000
wall_time_s: 384.3
timesteps_done: 40067393
