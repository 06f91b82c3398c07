env_id: cvpst_gym/Accel-v0
seed: 1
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
  symlog:
  - speed_gap
n_timesteps: 40000000
sigma_final: 0.002
env_wrapper:
  agents.setpoint.EngineSpeedWrapper:
    lookahead: true
    high_rpm: 3490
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
residual: null
residual_scale:
- 0.5
- 0.5
action_map:
  name: engine_speed
  low_rpm: null
  high_rpm: 3490
  lookahead: true
eval_env_kwargs: {}
config_file: es.yml
eval_freq: 10000000
wall_time_s: 541.0
timesteps_done: 40014026
