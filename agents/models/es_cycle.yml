env_id: cvpst_gym/Cycle-v0
seed: 2
algo: es
policy: MlpPolicy
normalize: false
pairs: 64
sigma: 0.05
learning_rate: lin_0.02
weight_decay: 0.005
episodes: 4
nominal_episode: false
policy_kwargs:
  net_arch:
  - 32
  - 32
n_timesteps: 150000000
env_wrapper: agents.setpoint.EngineSpeedWrapper
env_kwargs:
  cycle:
  - udds
  - hwfet
  window_s: 50.0
  random_offset: true
  reward:
    fuel: 0.4
  randomize:
    grade_percent:
    - -3
    - 8
    payload_kg:
    - 0
    - 300
    wind_kmh:
    - -20
    - 30
residual: null
residual_scale:
- 0.5
- 0.5
action_map:
  name: engine_speed
  low_rpm: null
  high_rpm: null
eval_env_kwargs:
  cycle: udds
config_file: es.yml
eval_freq: 10000000
wall_time_s: 923.8
timesteps_done: 150156000
