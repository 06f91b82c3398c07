# Plain PPO from scratch on Accel-v0 (no residual baseline), rl-zoo3's format as ppo.yml.
#   cvpst train --config ppo_scratch.yml --env cvpst_gym/Accel-v0 --out runs/scratch-accel
#   python -m rl_zoo3.train --algo ppo --env cvpst_gym/Accel-v0 --gym-packages cvpst_gym --conf-file cvpst_gym/configs/ppo_scratch.yml
# No `env_wrapper` on Accel and EcoAccel: the policy's action is the env action (Cycle-v0's section
# acts in engine-speed coordinates, below). Evaluation (agents.evaluate, the
# EvalCallback) uses the registered default task; `env_kwargs` only change the training episodes.
# Results and the runs that were tried: docs/results.md, "PPO from scratch (Accel-v0)".
default: &default
  policy: MlpPolicy
  n_envs: 16
  normalize: true
  n_steps: 256            # 16 x 256 = 4096 steps per rollout
  batch_size: 1024
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: !!float 3e-4
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs:
    net_arch: [64, 64]
    log_std_init: -0.5          # exploration std 0.61 on the [-1, 1] actions
  callback: agents.callbacks.PhysicsMetricsCallback   # cvpst/* metrics (cvpst train always adds it)

# Not an rl-zoo3 key (it ignores this section): the EvalCallback's env of cvpst train, as ppo.yml
# (Cycle-v0 selects on the whole UDDS; rl-zoo3: --eval-env-kwargs cycle:"'udds'").
agents:
  cvpst_gym/Cycle-v0:
    eval_env_kwargs: {cycle: udds}

cvpst_gym/Accel-v0:
  <<: *default
  n_timesteps: !!float 2.5e6  # 13 min alone on 2 cores (docs/results.md: 8.990-9.120 s over 3 seeds)
  # The shipped ppo_accel.zip is seed 1 run on to 5 M steps (--timesteps 5000000: 8.859 s); at 5 M
  # seed 3 reached 8.891 s but seed 2 fell back to 10.19 s after 3.1 M, so 2.5 M stays the default.
  # Training starts drawn from agents.evaluate's RANDOMIZE ranges: trained on the nominal start only
  # (seeds 0 and 1), PPO reached 100 km/h in 0/10 and 1/10 randomised episodes at the same nominal
  # time. Time is paid at 1.0/s (as sac.yml) and overspeed sharply: weight 10, and the overspeed
  # degree reaches 1 at 1 % over the redline (35 rpm) instead of the registered 5 %. With the
  # registered reward the faster checkpoints crossed the redline on 2-30 steps (docs/results.md).
  env_kwargs:
    randomize: {grade_percent: [-3, 5], payload_kg: [0, 300], wind_kmh: [-20, 30], initial_speed_kmh: [0, 30]}
    reward: {time: 1.0, overspeed: 10.0}
    constraints: {overspeed_margin: 0.01}

cvpst_gym/EcoAccel-v0:
  <<: *default
  n_timesteps: !!float 2e6  # ~5 min per seed, two seeds side by side on 2 cores
  # The registered reward (fuel 0.02/g, miss 1) and randomised training starts, as Accel's. PPO
  # reaches 100 km/h from scratch here, where SAC and TD3 did not (docs/results.md): at ~9.3 s
  # with ~36 g, 0.98 of the front; it does not find the slower, leaner runs of the front's flat
  # end (fuel 0.05/g or gamma 0.999 went the same way in single-seed pilots).
  env_kwargs:
    randomize: {grade_percent: [-3, 5], payload_kg: [0, 300], wind_kmh: [-20, 30], initial_speed_kmh: [0, 30]}

cvpst_gym/Cycle-v0:
  <<: *default
  n_timesteps: !!float 4e6    # 13-14 min a seed, two runs side by side on the 2 cores (--eval-freq 1000000)
  # The policy's first action is a target engine speed (agents/setpoint.py, as es.yml's Cycle
  # section), and fuel is priced at 0.4/g as there: three seeds reached 0.929 and 0.918 of the DP
  # optimum on the held-out US06 and WLTC 3b, against 0.908 and 0.857 on the rate action with the
  # registered reward at 1 M steps (docs/results.md). That recipe: --timesteps 1000000
  # --hyperparams env_wrapper:null "env_kwargs:{cycle: [udds, hwfet], window_s: 150.0, random_offset: true}".
  env_wrapper: agents.setpoint.EngineSpeedWrapper
  env_kwargs:
    # As ppo.yml: 150 s windows from random offsets of UDDS and HWFET (US06 and WLTC 3b held out).
    cycle: [udds, hwfet]
    window_s: 150.0
    random_offset: true
    reward: {fuel: 0.4}
