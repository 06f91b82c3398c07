"""The drive-cycle environment: the same core as the Accel envs with the cycle task."""

from __future__ import annotations

from typing import Any

from cvpst_gym.envs.accel_env import CVPSTAccelEnv


class CVPSTCycleEnv(CVPSTAccelEnv):
    """Drive the CVPST car (Lu 1998) along a standard drive cycle with throttle and brake.

    ## Description

    The car, powertrain and integration are those of :class:`~cvpst_gym.envs.accel_env.CVPSTAccelEnv`
    (one compiled step, :mod:`cvpst_gym.envs.kernel`); only the task differs
    (:class:`~cvpst_gym.envs.tasks.FollowCycle`): follow a speed trace — EPA UDDS, HWFET, US06 or
    WLTC class 3b (:mod:`cvpst_gym.cycles`; provenance in ``cvpst_gym/data/cycles/PROVENANCE.md``)
    or a user's CSV — with the variator ratio rate and one pedal that is throttle when positive and
    friction brake when negative. Steps are 0.1 s; the trace is interpolated linearly between its
    1 Hz samples. Engine braking and the overrun fuel cut (closed throttle above idle) come from the
    engine model; below idle speed the launch clutch opens and the engine idles. Overspeed protection,
    the shift dwell and the standstill rules (the ratio stays put with the car stopped, the gearbox
    returns to first) are the Accel envs'.

    This class only changes the default ``task`` to ``"cycle"``; ``cvpst_gym/Cycle-v0`` is
    registered with it and with the native vector env :class:`~cvpst_gym.envs.vector_env.CVPSTVectorEnv`
    (``gym.make_vec(..., vectorization_mode="vector_entry_point")``), whose sub-environments may
    each follow a different cycle from a different offset.

    ## Action Space

    ``Box(-1, 1, (2,), float32)``; out-of-range values are clipped, non-finite ones raise ``ValueError``.

    | Num | Action              | Effect                                                               |
    |-----|---------------------|----------------------------------------------------------------------|
    | 0   | variator ratio rate | ``d rc/dt = a₀ · rc_rate_max`` (4 /s), held at the stops              |
    | 1   | pedal               | ``a₁ > 0``: throttle ``a₁``; ``a₁ < 0``: brake force ``−a₁ · 0.8 g · M`` |

    Maximum braking force: ``max_brake_decel_g · g · M`` with M the car's mass including payload,
    0.8 g by default. A passenger car on dry asphalt stops at 0.8–1.0 g (tyre–road friction limits
    it, with ABS); UN R13-H asks at least 6.43 m/s² (0.66 g) of the service brake. 0.8 g is
    therefore a realistic full pedal, and 2.6 × the hardest deceleration any of the four cycles
    demands (US06: 3.08 m/s²), so a controller never runs out of brake on a cycle.

    ## Observation Space

    ``Box(-1, 1, (18,), float32)``; each quantity is mapped affinely from its range to [-1, 1] and
    clipped (never NaN/inf). Rows 0–11 are the Accel envs' (same order and scaling), rows 12–17 the
    cycle's (:func:`cvpst_gym.envs.params.observation_table` gives the table of any configuration):

    | Num | Observation                          | Unit  | Min   | Max  |
    |-----|--------------------------------------|-------|-------|------|
    | 0   | vehicle speed V                      | km/h  | 0     | 297.8 |
    | 1   | acceleration                         | m/s²  | −28.5 | 22.9 |
    | 2   | engine speed                         | rpm   | 0     | 3850 |
    | 3   | variator ratio rc                    | —     | 0.5   | 2.5  |
    | 4   | step-up gear (0 = first)             | —     | 0     | 1    |
    | 5   | total ratio rtf                      | —     | 0     | 15.6 |
    | 6   | last throttle                        | —     | 0     | 1    |
    | 7   | target speed Vt now                  | km/h  | 0     | 200  |
    | 8   | gap to target Vt − V                 | km/h  | −297.8 | 200 |
    | 9   | time left in the episode             | s     | 0     | T    |
    | 10  | belt torque / capacity               | —     | −0.5  | 1.5  |
    | 11  | road grade                           | %     | −20   | 20   |
    | 12  | target speed 1 s ahead               | km/h  | 0     | 200  |
    | 13  | target speed 2 s ahead               | km/h  | 0     | 200  |
    | 14  | target speed 5 s ahead               | km/h  | 0     | 200  |
    | 15  | target speed 10 s ahead              | km/h  | 0     | 200  |
    | 16  | tracking error V − Vt (fine scale)   | km/h  | −20   | 20   |
    | 17  | last brake force / full-pedal force  | —     | 0     | 1    |

    T is the longest episode: ``window_s``, else the longest chosen cycle (1800 s with all four).
    Beyond the end of the trace the preview holds its last sample (standstill).

    ## Rewards

    Per step Δt, with V₁ the speed and Vt the target at the end of the step, b the ±2 km/h band:

    ``r = −w_tr · min((V₁ − Vt)²/b², 25) Δt − w_f Δm_fuel[g]
    − (w_os d_overspeed + w_b d_belt + w_s d_stop) Δt − w_slip [belt slip ended the episode]
    − w_shift n_shifts``

    with w_tr = 1 /s (1 per second at the band's edge, capped at 10 km/h off), w_f = 0.05 /g,
    w_os = w_b = 1 /s, w_s = 0.05 /s, w_slip = 1, w_shift = 0.02 per step-up shift (0.4 g of fuel:
    shift chattering is not free; the 0.5 s dwell bounds only the rate of shifts)
    (:mod:`cvpst_gym.envs.reward`; every term in ``info["reward_<term>"]``; the Accel terms
    progress, time and miss are 0).

    ## Starting State

    At the cycle's time ``offset`` (0 by default; ``random_offset=True`` draws it, the ``offset_s``
    option sets it) at the trace's speed there: at standstill with the variator at ``rc_max`` in
    first gear and the clutch open, or rolling with the engine midway between idle and redline.
    The cycle is the ``cycle`` option, else drawn uniformly from the configured ``cycle`` list.
    Road and load as the Accel envs (``grade_percent``, ``payload_kg``, ``wind_kmh`` options or
    ``randomize``).

    ## Episode End

    Truncated at the end of the trace (or of the ``window_s`` window). Terminated only when the
    belt has slipped for 0.5 s. The spec registers no ``max_episode_steps``: a cycle of any
    length (a user's CSV included) runs to its end.

    ``info`` at every step adds the tracking error, pedal, brake force/power/work, the cycle and its
    time, and the episode metrics so far: fuel in L/100 km and US mpg (0.745 kg/L), tracking RMS,
    fraction of time outside the band, engine efficiency and step-up shift count
    (:mod:`cvpst_gym.envs.metrics`); at the last step they are the episode's.

    ## Arguments

    | Argument            | Default   | Meaning                                                          |
    |---------------------|-----------|------------------------------------------------------------------|
    | `cycle`             | all four  | "udds", "hwfet", "us06", "wltc_3b", a CSV path, or a list        |
    | `window_s`          | None      | episode = a window of this many seconds (training)               |
    | `random_offset`     | False     | start at a random time of the cycle                              |
    | `max_brake_decel_g` | 0.8       | full-pedal brake force / (g · M)                                 |
    | `tracking_band_kmh` | 2.0       | tolerance band ± (metrics, penalty scale)                        |
    | `reward`            | preset    | weight overrides (`tracking`, `fuel`, `overspeed`, ...)          |
    | `powertrain`, ...   | —         | `grade_percent`, `payload_kg`, `wind_kmh`, `constraints`,         |
    |                     |           | `randomize`, `dt`, `n_substeps`, `rc_rate_max`, `render_mode`:    |
    |                     |           | as for Accel-v0                                                  |

    ``reset(options=...)`` keys: ``cycle`` (a name among the env's cycles: the configured ones and
    the four shipped), ``offset_s``, ``grade_percent``, ``payload_kg``, ``wind_kmh``.

    ## Version History

    * v0: Initial version (friction brake in the physics, pedal action, 0/1/2/5/10 s preview).
    """

    def __init__(self, render_mode: str | None = None, **kwargs: Any) -> None:
        """Build the env from :func:`cvpst_gym.envs.params.make_params` keywords (``task="cycle"``)."""
        task = kwargs.setdefault("task", "cycle")
        if task != "cycle":
            raise ValueError(f"CVPSTCycleEnv takes task='cycle' only, got task={task!r}")
        super().__init__(render_mode=render_mode, **kwargs)
