# TD3 hyperparameters in rl-zoo3's format (as ppo.yml and sac.yml).
#   cvpst train --algo td3 --env cvpst_gym/Accel-v0
#   python -m rl_zoo3.train --algo td3 --env cvpst_gym/Accel-v0 --gym-packages cvpst_gym --conf-file cvpst_gym/configs/td3.yml
# From scratch (no `env_wrapper`). The values follow rl-zoo3's TD3 settings for continuous control
# (learning rate 1e-3, a 300k buffer, Gaussian exploration noise of std 0.1 on the [-1, 1] actions:
# `noise_type`/`noise_std`, which cvpst train reads as rl-zoo3 does), SB3's TD3 defaults for the
# target policy (delay 2, smoothing noise 0.2 clipped at 0.5), and sac.yml's n_envs 4 with one
# update per transition. Speed here: ~220 steps/s on one shared core (150k steps 11 min with two runs
# side by side). Runs of these settings: docs/results.md.
default: &default
  policy: MlpPolicy
  n_envs: 4
  normalize: true
  learning_rate: !!float 1e-3
  buffer_size: 300000
  learning_starts: 5000     # ~60 Accel episodes of random actions before the first update
  batch_size: 256
  gamma: 0.99
  tau: 0.005
  train_freq: 1
  gradient_steps: 4         # = n_envs: one update per transition
  noise_type: normal
  noise_std: 0.1
  policy_delay: 2
  target_policy_noise: 0.2
  target_noise_clip: 0.5
  policy_kwargs:
    net_arch: [128, 128]
  callback: agents.callbacks.PhysicsMetricsCallback   # cvpst/* metrics (cvpst train always adds it)

# Not an rl-zoo3 key: the EvalCallback's env of cvpst train, as ppo.yml.
agents:
  cvpst_gym/Cycle-v0:
    eval_env_kwargs: {cycle: udds}

cvpst_gym/Accel-v0:
  <<: *default
  n_timesteps: !!float 2e5
  # Training starts drawn from agents.evaluate's RANDOMIZE ranges and time paid at 1.0/s, as
  # sac.yml. Three seeds of 150k steps (docs/results.md): 9.36 s, 9.29 s and 10.05 s (10 violation
  # steps) at the best checkpoints of their EvalCallbacks, no better than SAC's 9.14-9.29 s.
  env_kwargs:
    randomize: {grade_percent: [-3, 5], payload_kg: [0, 300], wind_kmh: [-20, 30], initial_speed_kmh: [0, 30]}
    reward: {time: 1.0}

cvpst_gym/EcoAccel-v0:
  <<: *default
  n_timesteps: !!float 2e5
  env_kwargs:
    reward: {fuel: 0.1, miss: 5.0}   # as ppo.yml

cvpst_gym/Cycle-v0:
  <<: *default
  n_timesteps: !!float 3e5
  env_kwargs:
    cycle: [udds, hwfet]   # as ppo.yml: 150 s windows of UDDS and HWFET
    window_s: 150.0
    random_offset: true
