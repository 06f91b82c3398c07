"""The compiled CycleTracker against its control law worked by hand on Python floats.

The by-hand law below follows the module docstring of :mod:`agents.cycle_baselines` step by step,
on one car at a time, with the physics' Python front-ends (``Powertrain.transmission_ratio``,
``vehicle.road_load``, ``engine.wot_torque``, ...), ``np.interp`` for the best-efficiency line and
NumPy's ``maximum``/``clip``. The compiled tracker must give the same float32 actions and the same
PI integral, bit for bit, on every step of a whole UDDS and on random observations.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import cvpst_gym  # noqa: F401  (registers the ids)
from agents.cycle_baselines import CycleTracker, _clip_k, _interp_k, _maximum_k
from cvpst_gym.envs.params import observation_table
from cvpst_gym.physics import cvpst as cv
from cvpst_gym.physics import engine as eng
from cvpst_gym.physics import vehicle as veh

ID = "cvpst_gym/Cycle-v0"


def unscale(params, obs):
    table = observation_table(params)
    lo, hi = np.array([e.low for e in table]), np.array([e.high for e in table])
    x = np.asarray(obs, dtype=np.float64) * (0.5 * (hi - lo)) + 0.5 * (lo + hi)
    return {e.name: float(v) for e, v in zip(table, x, strict=True)}


def by_hand(params, line, x, integral, seen, kp=1.5, ki=0.3, limit=2.0, h=0.03, idle_margin=0.08):
    """One car's action and new PI integral; ``seen`` counts the branches taken."""
    p, pt = params, params.powertrain
    v_p, e_p, c = pt.vehicle, pt.engine, pt.cvpst
    r, rf, dt, n_gears = v_p.wheel_radius, v_p.final_drive_ratio, p.dt, pt.n_gears
    mass = v_p.total_mass + p.payload
    i_in = e_p.inertia + v_p.transmission_inertia
    speed = np.maximum(x["speed"], 0.0)
    target = np.maximum(x["target_speed"], 0.0)
    target_1s = np.maximum(x["target_speed_1s"], 0.0)
    rc, grade = x["variator_ratio"], x["grade"]
    gear = int(np.clip(np.rint(x["step_up_gear"]), 0, n_gears - 1))

    # 1. demand
    error = target - speed
    a_cmd = (target_1s - target) + kp * error + ki * integral
    rtf = pt.transmission_ratio(rc, gear) * rf
    eta = pt.transmission_efficiency(rc, gear)
    force = veh.effective_mass(rtf, eta, i_in, v_p, mass) * a_cmd + veh.road_load(
        speed, v_p, grade, p.wind, mass
    )

    # 2. ratio
    power = np.maximum(force * speed / eta, 0.0)
    w_best = np.clip(line.speed_for(power), pt.clutch_speed * (1.0 + idle_margin), 0.97 * e_p.max_speed)
    rtf_want = w_best * r / np.maximum(speed, 0.1)
    rtf_lo = pt.transmission_ratio(c.rc_min, gear) * rf
    rtf_hi = pt.transmission_ratio(c.rc_max, gear) * rf
    up = gear < n_gears - 1 and rtf_want < rtf_lo * (1.0 - h)
    down = gear > 0 and rtf_want > rtf_hi * (1.0 + h)
    rtf_goal = rtf_want if (up or down) else np.clip(rtf_want, rtf_lo, rtf_hi)
    input_speed = rtf * speed / r
    slipping = input_speed < pt.clutch_speed * (1.0 - 1e-6)
    rc_goal = c.rc_max if slipping else pt.variator_ratio_for_total(rtf_goal, gear)
    a0 = np.clip((rc_goal - rc) / (p.rc_rate_max * dt), -1.0, 1.0)
    seen["slipping"] += slipping
    if (up or down) and not slipping:
        seen["up" if up else "down"] += 1
        new_gear = gear + 1 if up else gear - 1
        rc_jump = np.clip(pt.variator_ratio_for_total(rtf_lo if up else rtf_hi, new_gear), c.rc_min, c.rc_max)
        rc_new = np.clip(pt.variator_ratio_for_total(rtf_want, new_gear), c.rc_min, c.rc_max)
        if up:
            dist = np.maximum(rc - c.rc_min, 0.0) + np.maximum(rc_jump - rc_new, 1e-3)
        else:
            dist = np.maximum(c.rc_max - rc, 0.0) + np.maximum(rc_new - rc_jump, 1e-3)
        rate = np.clip(dist / (p.rc_rate_max * dt), 0.0, 1.0)
        a0 = -rate if up else rate
    if (rc >= c.rc_max - 1e-6 and gear == 0 and a0 > 0) or (
        rc <= c.rc_min + 1e-6 and gear == n_gears - 1 and a0 < 0
    ):
        a0 = 0.0

    # 3. pedal
    rc_rate = a0 * p.rc_rate_max
    if (rc <= c.rc_min and rc_rate < 0) or (rc >= c.rc_max and rc_rate > 0):
        rc_rate = 0.0
    rtf_rate = cv.cvpst_ratio_derivative(rc, c.rg, c.rcg) * pt.gear_ratio(gear) * rf * rc_rate
    need = force + eta * i_in * speed * rtf_rate * rtf / (r * r)
    w_eng = np.maximum(input_speed, pt.clutch_speed)
    t_wot, t_f = eng.wot_torque(w_eng, e_p), eng.friction_torque(w_eng, e_p)
    torque = need * r / (rtf * eta) if need >= 0 else need * r * eta / rtf
    throttle = (torque + t_f) / (t_wot + t_f) if torque > -t_f else 0.0
    engine_brake = 0.0 if slipping else -t_f * rtf / (r * eta)
    brake_force = 0.0 if throttle > 0 else np.maximum(engine_brake - need, 0.0)
    full = p.task.max_brake_decel * mass
    brake = brake_force / full if full > 0 else 0.0
    stand = target < 0.05 and target_1s < 0.05 and speed < 0.5
    if stand:
        throttle, brake = 0.0, np.maximum(brake, 0.2)
    pedal = np.clip(throttle, 0.0, 1.0) if throttle > 0 else -np.clip(brake, 0.0, 1.0)
    seen["stand"] += stand
    seen["brake"] += pedal < 0
    seen["throttle"] += pedal > 0

    # PI integral, frozen at saturation and standstill
    saturated = (pedal >= 1.0 and error > 0) or (pedal <= -1.0 and error < 0)
    seen["saturated"] += saturated
    if not (saturated or stand):
        integral = integral + error * dt
    return np.array([a0, pedal], dtype=np.float32), float(np.clip(integral, -limit, limit))


def new_seen():
    return dict.fromkeys(("slipping", "up", "down", "stand", "brake", "throttle", "saturated"), 0)


def test_whole_udds_equals_the_law_by_hand():
    """Every step of a whole UDDS: the compiled action and integral are the by-hand ones, bit for bit."""
    env = gym.make(ID, cycle="udds")
    params = env.unwrapped.params
    pol = CycleTracker(params)
    obs, _ = env.reset(seed=0)
    state, start, integral, seen, steps = None, np.array([True]), 0.0, new_seen(), 0
    while True:
        a, state = pol.predict(obs, state, start)
        want, integral = by_hand(params, pol.line, unscale(params, obs), integral, seen)
        assert np.array_equal(a, want) and state[0][0] == integral, (steps, a, want, state[0][0], integral)
        start = np.array([False])
        obs, _, term, trunc, info = env.step(a)
        steps += 1
        if term or trunc:
            break
    assert steps == 13_690
    assert all(seen[k] > 0 for k in ("slipping", "up", "stand", "brake", "throttle")), (
        seen
    )  # no "down" on UDDS
    # and the metrics of docs/results.md (cvpst evaluate, UDDS, cycle-tracker; since the standstill
    # rules, issue 10: the gearbox returns to first at each stop). Since the idle margin cleared the
    # overrun fuel-cut threshold (issue 11; 1.02 → 1.08 × idle): 4.99 → 4.68 L/100 km, 32 → 38 shifts.
    assert round(float(info["fuel_l_per_100km"]), 2) == 4.68 and info["shift_count"] == 38
    assert round(float(info["tracking_rms_kmh"]), 3) == 0.300


def test_random_batch_equals_the_law_by_hand():
    """Random observations and integrals in one batch (saturation, both shifts, odd states)."""
    env = gym.make(ID, cycle="udds")
    params = env.unwrapped.params
    pol = CycleTracker(params)
    rng = np.random.default_rng(0)
    obs = rng.uniform(-1.0, 1.0, (3000, env.observation_space.shape[0])).astype(np.float32)
    obs[:200, 4] = rng.choice([-1.0, 1.0], 200)  # gears exactly on their values, as the env gives them
    names = [e.name for e in observation_table(params)]
    for name in ("speed", "target_speed", "target_speed_1s"):  # standing still, and about to
        obs[200:400, names.index(name)] = -1.0 + rng.uniform(0.0, 1e-3, 200)
    integral = rng.uniform(-2.5, 2.5, 3000)
    given = integral.copy()
    a, state = pol.predict(obs, (integral,))
    assert np.array_equal(integral, given)  # the caller's state is not written
    seen = new_seen()
    for i in range(len(obs)):
        want, want_int = by_hand(params, pol.line, unscale(params, obs[i]), float(integral[i]), seen)
        assert np.array_equal(a[i], want) and state[0][i] == want_int, (i, a[i], want)
    assert all(v > 0 for v in seen.values()), seen  # every branch
    single, s1 = pol.predict(obs[7], (integral[7:8],))
    assert np.array_equal(single, a[7]) and s1[0][0] == state[0][7]


def test_numpy_semantics_of_the_scalar_helpers():
    line = eng.best_efficiency_line()
    xp, fp = line.power, line.speed
    xs = np.concatenate([xp, 0.5 * (xp[1:] + xp[:-1]), [-1.0, -0.0, xp[-1] + 1.0, np.inf, -np.inf]])
    xs = np.concatenate([xs, np.random.default_rng(1).uniform(-1e3, xp[-1] * 1.1, 2000)])
    for x in xs:
        assert _interp_k(xp, fp, x) == np.interp(x, xp, fp), x
    assert np.isnan(_interp_k(xp, fp, np.nan))
    for a, b in ((1.0, 2.0), (2.0, 1.0), (0.0, -0.0), (1.0, 1.0), (np.nan, 1.0), (1.0, np.nan)):
        got, want = _maximum_k(a, b), np.maximum(a, b)
        assert (np.isnan(got) and np.isnan(want)) or got == want  # == : the sign of a zero aside
        for lo, hi in ((0.0, 1.0), (-1.0, 1.0), (1.5, 1.5), (2.5, 3.0)):
            got, want = _clip_k(a, lo, hi), np.clip(a, lo, hi)
            assert (np.isnan(got) and np.isnan(want)) or got == want


def test_state_is_not_written_in_place():
    env = gym.make(ID, cycle="udds")
    pol = CycleTracker(env.unwrapped.params)
    obs, _ = env.reset(seed=0, options={"offset_s": 30.0})
    given = (np.array([0.7]),)
    _, state = pol.predict(obs, given, np.array([True]))
    assert given[0][0] == 0.7 and state[0][0] != 0.7 and state[0] is not given[0]
    with pytest.raises(ValueError, match="drive-cycle env"):
        CycleTracker(gym.make("cvpst_gym/Accel-v0").unwrapped.params)


def test_closed_loop_drives_the_same_episodes_as_predict():
    """The compiled closed loop (what ``cvpst evaluate`` runs for the tracker) records the episodes
    ``predict`` + ``env.step`` give, bit for bit, for cars whose episodes end at different steps."""
    from agents.load import make_agent
    from agents.runner import run_episodes

    kwargs = {"cycle": ["hwfet", "us06"]}  # 7,650 and 6,000 steps: the cars end apart

    def factory(p):
        return make_agent("cycle-tracker", None, p, None)

    fast = run_episodes(ID, factory, 3, 4, kwargs)
    slow = run_episodes(ID, factory, 3, 4, kwargs, compiled=False)
    lengths = {r.n_steps for r in fast}
    assert len(lengths) == 2, lengths  # both cycles drawn, so both ends are exercised
    for a, b in zip(fast, slow, strict=True):
        ta, tb = a.trace(), b.trace()
        assert a.n_steps == b.n_steps
        for k in ta:
            np.testing.assert_array_equal(ta[k], tb[k], err_msg=k)
        assert a.summary() == b.summary()


def test_closed_loop_names_a_non_finite_state():
    """A state that is not finite stops the compiled loop with the env step's own error."""
    venv = gym.make_vec(ID, num_envs=2, vectorization_mode="vector_entry_point", cycle="udds")
    obs, info = venv.reset(seed=0)
    env = venv.unwrapped
    env.kernel_state().S[0, 1] = np.nan  # car 1's speed
    tracker = CycleTracker(env.params)
    trace = np.zeros((2, 1, 20))  # car, quantity, step
    with pytest.raises(ValueError, match="non-finite speed for car 1"):
        tracker.closed_loop(env, obs, ["speed_kmh"], trace)
