# SAC hyperparameters in rl-zoo3's format (as ppo.yml): one section per env id, `default:` merged
# under it (YAML merge keys), `n_timesteps`, `normalize`, `env_kwargs`, `callback`.
#   cvpst train --algo sac --env cvpst_gym/Accel-v0
#   python -m rl_zoo3.train --algo sac --env cvpst_gym/Accel-v0 --gym-packages cvpst_gym --conf-file cvpst_gym/configs/sac.yml
# From scratch (no `env_wrapper`): the policy's action is the env action. The values follow
# rl-zoo3's SAC settings for continuous control (PyBullet: tau 0.02, learning rate 7.3e-4, a 300k
# buffer, one gradient step per transition), with a smaller network and several cars per step:
# with n_envs 4, `train_freq: 1` collects 4 transitions per step and `gradient_steps: 4` keeps one
# update per transition. SB3's replay buffer keeps the raw transitions and normalises each sampled
# batch with VecNormalize's current statistics. Speed here: ~130 steps/s on one shared core
# (200k steps ~25 min). Runs of these settings: docs/results.md.
default: &default
  policy: MlpPolicy
  n_envs: 4
  normalize: true
  learning_rate: !!float 7.3e-4
  buffer_size: 300000
  learning_starts: 5000     # ~60 Accel episodes of random actions before the first update
  batch_size: 256
  gamma: 0.99
  tau: 0.02
  train_freq: 1
  gradient_steps: 4         # = n_envs: one update per transition
  ent_coef: auto
  policy_kwargs:
    net_arch: [128, 128]
  callback: agents.callbacks.PhysicsMetricsCallback   # cvpst/* metrics (cvpst train always adds it)

# Not an rl-zoo3 key (it ignores this section): the EvalCallback's env of cvpst train, as ppo.yml
# (Cycle-v0 selects on the whole UDDS; rl-zoo3: --eval-env-kwargs cycle:"'udds'").
agents:
  cvpst_gym/Cycle-v0:
    eval_env_kwargs: {cycle: udds}

cvpst_gym/Accel-v0:
  <<: *default
  n_timesteps: !!float 2e5
  # Training starts drawn from agents.evaluate's RANDOMIZE ranges, as ppo_scratch.yml (trained on
  # the nominal start only, PPO missed the randomised episodes). Time paid at 1.0/s instead of the
  # registered 0.1/s: the last 0.7 s to the optimum were worth only 0.07 against a progress of 1,
  # and the policy held the engine ~200 rpm under the redline at 97 % throttle. Three seeds of
  # 100k steps (docs/results.md): 9.50 s with the registered reward, 9.2-9.3 s with this one.
  env_kwargs:
    randomize: {grade_percent: [-3, 5], payload_kg: [0, 300], wind_kmh: [-20, 30], initial_speed_kmh: [0, 30]}
    reward: {time: 1.0}

cvpst_gym/EcoAccel-v0:
  <<: *default
  n_timesteps: !!float 2e5
  # Does not learn the task from scratch yet (docs/results.md): after 100k steps no seed reached
  # 100 km/h within the budget, with this section (3 seeds), with gamma 0.999 (1 seed) or with
  # gamma 0.999 and miss 20 (1 seed). The residual PPO of ppo.yml starts on the E-line instead.
  env_kwargs:
    # As ppo.yml: fuel 0.1/g, the miss of the 15 s budget at 5 so that missing it never pays.
    reward: {fuel: 0.1, miss: 5.0}

cvpst_gym/Cycle-v0:
  <<: *default
  n_timesteps: !!float 3e5
  env_kwargs:
    # As ppo.yml: 150 s windows from random offsets of UDDS and HWFET (US06 and WLTC 3b held out).
    cycle: [udds, hwfet]
    window_s: 150.0
    random_offset: true
