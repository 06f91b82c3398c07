# PPO hyperparameters in rl-zoo3's format: one section per env id, `default:` merged under it
# (YAML merge keys, so rl-zoo3 sees the merged section too), `n_timesteps`, `normalize`, `env_kwargs`,
# `env_wrapper`, `callback`. Both commands train the same residual agent from this file:
#   cvpst train --config ppo.yml --env cvpst_gym/Accel-v0
#   python -m rl_zoo3.train --algo ppo --env cvpst_gym/Accel-v0 --gym-packages cvpst_gym --conf-file cvpst_gym/configs/ppo.yml
# PPO acts as a residual on a baseline, env action = clip(baseline(obs) + scale * ppo_action, -1, 1)
# (agents/residual.py): rl-zoo3 wraps each env in `env_wrapper`; cvpst train reads the same key and
# applies it to the native vector env (ResidualVecEnv).
# Evaluation (agents.evaluate, the EvalCallback) uses the registered env's default task; for the
# Accel envs `env_kwargs` here only reshape the training reward (weights of cvpst_gym.envs.reward),
# for Cycle-v0 they pick the training cycles and windows (agents.evaluate: whole cycles).
default: &default
  policy: MlpPolicy
  n_envs: 16
  normalize: true
  n_steps: 128            # 16 x 128 = 2048 steps (25 Accel episodes) per rollout
  batch_size: 256
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: !!float 1e-4   # fine-tuning around the baseline (residual)
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs:
    net_arch: [64, 64]
    log_std_init: -3.0          # exploration std 0.05 (x residual scale 0.5) around the baseline
  callback: agents.callbacks.PhysicsMetricsCallback   # cvpst/* metrics (cvpst train always adds it)

# Not an rl-zoo3 key (it ignores this section): the EvalCallback's env of cvpst train. Cycle-v0's
# model selection is on the whole UDDS (a training cycle; US06 and WLTC 3b stay held out of training
# and selection); rl-zoo3: --eval-env-kwargs cycle:"'udds'".
agents:
  cvpst_gym/Cycle-v0:
    eval_env_kwargs: {cycle: udds}

cvpst_gym/Accel-v0:
  <<: *default
  n_timesteps: !!float 1.5e6
  env_wrapper:
    - agents.residual.ResidualWrapper: {base: redline, scale: [0.5, 0.5]}
  env_kwargs:
    # 1/s instead of 0.1/s: a 0.1 s gain is then worth 0.1 (not 0.01) against the progress of 1.
    # The other weights stay at their defaults: heavier overspeed/belt penalties (tried: 20/s)
    # taught the stochastic policy to keep a margin below the redline and lose ~0.7 s.
    reward: {time: 1.0}

cvpst_gym/EcoAccel-v0:
  <<: *default
  n_timesteps: !!float 1e6
  env_wrapper:
    - agents.residual.ResidualWrapper: {base: ool, scale: [0.5, 0.5]}
  learning_rate: !!float 3e-5     # at 1e-4 the deterministic policy drifted off the E-line after 50k steps
  env_kwargs:
    # fuel 0.1/g (a 1 g saving is worth 0.1 against the progress of 1), the miss of the 15 s budget
    # at 5 so that missing it never pays for the fuel it saves.
    reward: {fuel: 0.1, miss: 5.0}

cvpst_gym/Cycle-v0:
  <<: *default
  n_timesteps: !!float 6e5   # ~7 min on one shared core (training budget 20 min)
  env_wrapper:   # residual on the PI + feedforward tracker (agents/cycle_baselines.py)
    - agents.residual.ResidualWrapper: {base: cycle-tracker, scale: [0.5, 0.2]}
  env_kwargs:
    # 150 s windows from random offsets of UDDS and HWFET (US06 and WLTC 3b held out); reward as
    # registered (tracking 1/s at the ±2 km/h band edge, fuel 0.05/g).
    cycle: [udds, hwfet]
    window_s: 150.0
    random_offset: true
