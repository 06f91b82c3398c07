# The simulated engine (Lu 1998, eq. 6-1 and section 6.1) with the project's Willans fuel model
# (the thesis has no fuel data; see the cvpst_gym.physics.engine docstring for the references).
# Component file for cvpst_gym.physics.engine.EngineParams, loaded by cvpst_gym.config.load_engine.
# These values equal the dataclass defaults (tests/test_config.py).

idle_speed_rpm: 1000           # ωe0; thesis 6.1 ("1000~3500 rpm")
max_speed_rpm: 3500            # ωemax, the "redline"; thesis 6.1 and table 6-2
torque_coefficients_rpm: [-0.000004, 0.0329, 92.5]  # WOT Te = a N² + b N + c, N in rpm; eq. 6-1
torque_table: null             # optional tabulated WOT curve {rpm: [...], torque_nm: [...]}; null = eq. 6-1
displacement: 0.0016           # m³; assumed 1.6 L: 158.65 N·m is then a 12.5 bar BMEP (engine.py docstring)
fmep_coefficients_kpa: [97.0, 15.0, 5.0]  # friction mep k0 + k1 N/1000 + k2 (N/1000)², kPa; Heywood 1988 eq. 13.15
willans_efficiency: 0.39       # peak indicated efficiency; Guzzella & Sciarretta 2013 §3.2 (0.35–0.42 for SI)
willans_best_speed_rpm: 2200   # speed of peak Willans efficiency; assumed
willans_speed_drop: 0.12       # relative drop of e at ±100 % speed deviation; assumed
lower_heating_value: 42.5e+6   # J/kg, gasoline; Heywood 1988 app. D
enrichment_onset: 0.85         # fraction of WOT torque where enrichment starts; assumed
enrichment_max: 0.15           # extra fuel at WOT (λ ≈ 0.87); assumed
idle_fuel_rate: 0.00015        # kg/s (0.15 g/s ≈ 0.75 L/h at idle, typical of 1.6 L); assumed
fuel_map_csv: null             # optional CSV (rpm × N·m → g/s, relative to this file); null = Willans model
inertia: 0.12                  # Ie, kg·m², engine + flywheel; assumed (Gillespie split, vehicle.yml)
rev_limit_margin: 0.02         # rev limiter cuts fuel 2 % (70 rpm) above max_speed; assumed, as production limiters
accessory_power: 300.0         # W taken by alternator and pumps at every speed; assumed 1990s compact base load; thesis: none
