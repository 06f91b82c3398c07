# The thesis's five-speed gearbox (manual "standard" and automatic share the ratios).
# Component file for cvpst_gym.physics.gearbox.StepGearboxParams, loaded by cvpst_gym.config.load_gearbox.
# These values equal the dataclass defaults (tests/test_config.py).

ratios: [3.875, 2.14, 1.384, 1.000, 0.694]     # first to top; thesis table 6-1 (and 6-2)
efficiencies: [0.9912, 0.9912, 0.9912, 0.9912, 0.9912]  # one eitagear for all gears (thesis program); fitted (docs/calibration.md)
