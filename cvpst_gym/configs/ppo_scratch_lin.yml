# ppo_scratch.yml's Accel-v0 recipe with the learning rate decaying linearly to 0 over 5 M steps
# (the only two changes). Three seeds: 0.970 +- 0.010 of the optimum, none collapsing (the constant
# rate's seed 2 fell back to 10.19 s after 3.1 M steps); docs/results.md, "PPO from scratch with the
# learning rate decaying to 0".
#   cvpst train --env cvpst_gym/Accel-v0 --config cvpst_gym/configs/ppo_scratch_lin.yml --seed 1
default: &default
  policy: MlpPolicy
  n_envs: 16
  normalize: true
  n_steps: 256            # 16 x 256 = 4096 steps per rollout
  batch_size: 1024
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: lin_3e-4    # linear decay from 3e-4 to 0 over the run
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs:
    net_arch: [64, 64]
    log_std_init: -0.5          # exploration std 0.61 on the [-1, 1] actions
  callback: agents.callbacks.PhysicsMetricsCallback   # cvpst/* metrics (cvpst train always adds it)

cvpst_gym/Accel-v0:
  <<: *default
  n_timesteps: !!float 5e6   # 12 min per seed, two seeds side by side on 2 cores
  # Training starts drawn from agents.evaluate's RANDOMIZE ranges: trained on the nominal start only
  # (seeds 0 and 1), PPO reached 100 km/h in 0/10 and 1/10 randomised episodes at the same nominal
  # time. Time is paid at 1.0/s (as sac.yml) and overspeed sharply: weight 10, and the overspeed
  # degree reaches 1 at 1 % over the redline (35 rpm) instead of the registered 5 %. With the
  # registered reward the faster checkpoints crossed the redline on 2-30 steps (docs/results.md).
  env_kwargs:
    randomize: {grade_percent: [-3, 5], payload_kg: [0, 300], wind_kmh: [-20, 30], initial_speed_kmh: [0, 30]}
    reward: {time: 1.0, overspeed: 10.0}
    constraints: {overspeed_margin: 0.01}
