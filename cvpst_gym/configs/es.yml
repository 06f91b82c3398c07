# Evolution strategies from scratch (agents/es.py: OpenAI-ES, a deterministic tanh MLP policy), in the
# layout of rl-zoo3's files (rl-zoo3 has no ES: cvpst train only).
#   cvpst train --algo es --env cvpst_gym/EcoAccel-v0 --seed 1 --out runs/es-eco-seed1
# Steps are env steps of the population's cars: a generation is (2 x pairs + 1) policies times the
# nominal episode and `episodes` drawn ones. Results: docs/results.md, "Evolution strategies".
default: &default
  policy: MlpPolicy
  normalize: false          # the env scales its observation to [-1, 1]; ES ranks returns
  pairs: 64                 # antithetic directions per generation: 129 policies
  sigma: 0.02               # perturbation of the parameters
  learning_rate: lin_0.01   # Adam's step, decaying to 0 at n_timesteps (the last generations settle)
  weight_decay: 0.005
  episodes: 1               # drawn from env_kwargs per generation (the same for every policy)
  nominal_episode: true     # and the registered start, with the training reward
  policy_kwargs:
    net_arch: [32, 32]

cvpst_gym/EcoAccel-v0:
  <<: *default
  n_timesteps: !!float 4e7  # ~6.5 min a seed beside other runs (docs/results.md: 0.993 +- 0.001 of the front)
  episodes: 4               # with one drawn start a generation, 3 in 10 randomised starts missed the budget
  # The registered reward (progress 1, fuel 0.02/g, miss 1), undiscounted, and randomised draws as
  # ppo_scratch.yml's.
  env_kwargs:
    randomize: {grade_percent: [-3, 5], payload_kg: [0, 300], wind_kmh: [-20, 30], initial_speed_kmh: [0, 30]}

cvpst_gym/Accel-v0:
  <<: *default
  n_timesteps: !!float 4e7  # 4.5-9 min a seed (docs/results.md: 0.999 of the optimum for each of 3 seeds)
  sigma_final: 0.002        # the overspeed penalty is a cliff: a shrinking sigma lets the hold near it
  # The first action is a target engine speed (agents/setpoint.py, its lookahead on, +1 = 3490 rpm:
  # the redline hold is one constant action), and the policy's input carries the symlog of the gap
  # to the target (agents/features.py): the last 3 km/h, where the optimum drops the ratio, are
  # 0.6 % of that entry's scaled range. With both, every seed learns the end-of-run dump (0.999);
  # with the action alone, 0.988 (no dump); the rate-action recipe (0.983) is
  # --hyperparams env_wrapper:null "policy_kwargs:{net_arch: [32, 32]}".
  env_wrapper:
    agents.setpoint.EngineSpeedWrapper: {lookahead: true, high_rpm: 3490}
  policy_kwargs:
    net_arch: [32, 32]
    symlog: [speed_gap]
  # Time paid at 1.0/s, overspeed sharply (as ppo_scratch.yml), and the belt's warning zone free:
  # the target prices time and violations, not the zone (docs/results.md).
  env_kwargs:
    randomize: {grade_percent: [-3, 5], payload_kg: [0, 300], wind_kmh: [-20, 30], initial_speed_kmh: [0, 30]}
    reward: {time: 1.0, overspeed: 10.0, belt: 0.0}
    constraints: {overspeed_margin: 0.002}

# Not an rl-zoo3 key: the evaluation env of the best model's choice, as ppo.yml's.
agents:
  cvpst_gym/Cycle-v0:
    eval_env_kwargs: {cycle: udds}

cvpst_gym/Cycle-v0:
  <<: *default
  # From scratch on UDDS and HWFET windows; US06 and WLTC 3b held out (docs/results.md, "Evolution
  # strategies": 15.4 min a seed alone on the 2 cores, 28-30 min three at a time, with
  # --eval-freq 10000000).
  n_timesteps: !!float 1.5e8
  # The policy's first action is a target engine speed that the ratio controller of agents/setpoint.py
  # reaches (and shifts for): on the rate action no seed learnt to shift down while braking, and three
  # seeds stayed at 0.948 and 0.912 of the optimum on US06 and WLTC 3b. The rate-action recipe is
  # --hyperparams env_wrapper:null.
  env_wrapper: agents.setpoint.EngineSpeedWrapper
  nominal_episode: false    # no nominal start: 50 s windows from random offsets
  episodes: 4               # windows a generation, the same for every policy
  sigma: 0.05
  learning_rate: lin_0.02
  env_kwargs:
    cycle: [udds, hwfet]
    window_s: 50.0
    random_offset: true
    # Fuel at 0.4/g (the registered 0.05/g: tracked, on twice the fuel; 0.2/g: one seed in three
    # threw its energy into the brakes), and the road drawn with grades up to 8 % (without the draw
    # US06's hard accelerations were not tracked, 78 % in band; with grades up to 5 % and fuel at
    # 0.4/g one seed lugged its engine on a slipping clutch there, 87 %): docs/results.md.
    reward: {fuel: 0.4}
    randomize: {grade_percent: [-3, 8], payload_kg: [0, 300], wind_kmh: [-20, 30]}
