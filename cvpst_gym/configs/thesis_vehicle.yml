# The whole thesis car: the composed file loaded by cvpst_gym.config.load_powertrain().
# Each section names a component file (relative to this file), or is an inline mapping, or an inline
# mapping with `from: file.yml` whose keys override that file's, e.g.
#   vehicle: {from: vehicle.yml, mass: 900}
# A variant with the table 6-3 gear set is one line: `cvpst: cvpst_table63.yml`.

vehicle: vehicle.yml           # thesis 6.1
engine: engine.yml             # thesis eq. 6-1 + the project's Willans fuel model
cvpst: cvpst.yml               # thesis 4.3.3 overdrive redesign (table 6-1)
gearbox: five_speed.yml        # thesis table 6-1
transmission: cvpst            # "cvpst" or "step" (the five-speed); load_powertrain(transmission=...) overrides
launch: clutch                 # "clutch" (slipping launch clutch) or "rigid" (the thesis program); Powertrain default
launch_speed_rpm: null         # engine speed held while the clutch slips; null = idle speed
