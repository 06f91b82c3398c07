"""The numerical optimum of each task's nominal episode: the reference every agent is a fraction of.

* :mod:`agents.optimize.replay` — an action sequence driven through the registered env and scored
  with the project's own episode metrics (:mod:`agents.metrics`); a claimed optimum counts only
  as its replay.
* :mod:`agents.optimize.shooting` — Accel-v0 and EcoAccel-v0: cross-entropy shooting on the action
  sequence, started from the best baseline (or agent given with ``--start``), and the EcoAccel
  fuel-vs-time front.
* :mod:`agents.optimize.cycle_dp` — Cycle-v0: dynamic programming over (step-up gear, variator
  ratio, shift dwell) with the cycle's speed trace imposed.
* :mod:`agents.optimize.result` — ``optimum.json`` (and ``front.json``), written atomically.
"""
