"""``cvpst sweep``: many trials on Ray Tune, on this machine or a cluster.

Two kinds of sweep, each a YAML file (:mod:`agents.sweep.config`):

* **design** (:mod:`agents.sweep.design_trial`): CVPST designs from the thesis's design procedure
  (:func:`cvpst_gym.design.design_cvpst`) × controllers; each trial designs the transmission,
  builds the car and drives the 0–100 km/h run, the EcoAccel run and the UDDS and HWFET cycles
  with the controller. A design the procedure's rules refuse is a *rejected* trial with its reason.
* **train** (:mod:`agents.sweep.train_trial`): algorithm × hyperparameters × seeds; each trial is a
  ``cvpst train`` run whose best model is then scored on the nominal episode.

:mod:`agents.sweep.tune_runner` runs the trials on Ray Tune (an embedded local Ray by default,
a cluster with ``--address``), resumes an interrupted sweep, and :mod:`agents.sweep.report` writes
the tables and figures.
"""
