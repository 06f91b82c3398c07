env_id: cvpst_gym/Cycle-v0
seed: 3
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
n_timesteps: 4000000
env_kwargs:
  cycle:
  - udds
  - hwfet
  window_s: 150.0
  random_offset: true
  reward:
    fuel: 0.4
env_wrapper: agents.setpoint.EngineSpeedWrapper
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
config_file: ppo_scratch.yml
hyperparams:
- env_wrapper:agents.setpoint.EngineSpeedWrapper
- 'env_kwargs:{cycle: [udds, hwfet], window_s: 150.0, random_offset: true, reward:
  {fuel: 0.4}}'
eval_freq: 1000000
wall_time_s: 801.1
timesteps_done: 4001792
