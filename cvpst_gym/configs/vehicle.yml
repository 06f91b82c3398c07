# The simulated car of the thesis (Lu 1998, section 6.1 and table 6-4 "Remark").
# Component file for cvpst_gym.physics.vehicle.VehicleParams, loaded by cvpst_gym.config.load_vehicle.
# Keys are field names in SI units, or a field name + unit suffix (_kmh, _rpm, _percent);
# see the cvpst_gym.config docstring. These values equal the dataclass defaults (tests/test_config.py).

mass: 800.0                    # kg; thesis 6.1 and table 6-4 remark ("Weight: 800 kg")
payload: 0.0                   # kg; driver/cargo, thesis: not given (program input "driverwt"), 0
frontal_area: 2.013            # m²; thesis: not given; fitted to table 6-4 five-speed row (docs/calibration.md)
drag_coefficient: 0.3          # CD; thesis 6.1 and table 6-4 remark
air_density: null              # kg/m³; null = from pressure and temperature, eq. 3-11
air_pressure: 101325.0         # Pa; eq. 3-11 reference pressure (101.325 kPa)
air_temperature: 15.0          # °C; eq. 3-11 reference temperature (gives 1.225 kg/m³)
wind_speed_kmh: 10             # headwind positive (eq. 3-12); thesis 6.1 and table 6-4 remark: 10 km/h
rolling_model: linear          # "constant" (table 3-1), "linear" (eq. 3-15) or "pressure" (eq. 3-16); fitted: linear fits best (docs/calibration.md)
rolling_coefficient: 0.015     # constant fr; table 3-1, passenger car on concrete
rolling_fo: 0.01               # fo of eq. 3-16 (thesis 3.2.3)
rolling_fs: 0.005              # fs of eq. 3-16 at 30 psi (thesis 3.2.3)
grade_percent: 0.0             # road grade, %; thesis 6.1: level road
hitch_force: 0.0               # N; Rhx of eq. 3-17, thesis: no trailer
wheel_radius: 0.279            # m; thesis table 6-2: 279 mm
final_drive_ratio: 4.0         # rf; thesis tables 6-1, 6-2
final_drive_efficiency: 0.9912 # eitaf; thesis: not given; fitted: sqrt of the fitted eitaf·eitagear 0.9825 (docs/calibration.md)
inertia_model: inertias        # "mass_factor" (eq. 3-19…3-21, the thesis program) or "inertias" (eq. 3-3 + ratio-change term)
transmission_inertia: 0.0357   # It, kg·m²; with Ie 0.12 meets Gillespie (Ie + It) = 0.0025 M r² (eq. 3-20), assumed split
wheel_side_inertia: 2.491      # Id rf² + Iw, kg·m²; Gillespie 0.04 M r² (eq. 3-20)
tyre_friction: 0.9             # peak μ of the driven front tyres, dry asphalt; Wong 2001 table 1.3 (0.8–0.9); null = no grip limit (thesis)
front_weight_share: 0.61       # static share of the weight on the front (driven) axle; assumed, typical FWD compact (0.60–0.63)
cg_height_ratio: 0.19          # CG height / wheelbase h/L for load transfer; assumed, h ≈ 0.5 m, L ≈ 2.6 m
