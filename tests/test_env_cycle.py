"""Cycle-v0: the reliability battery of the other envs, braking physics, metrics and the baseline."""

from __future__ import annotations

import copy
import json
import pickle
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import cvpst_gym  # noqa: F401  (registers the ids)
from agents.cycle_baselines import CycleTracker, run_cycles
from cvpst_gym.cycles import load_cycle
from cvpst_gym.envs import CYCLE_ENV_IDS
from cvpst_gym.envs.metrics import cycle_metrics
from cvpst_gym.envs.observation import CYCLE_INFO_KEYS, INFO_KEYS
from cvpst_gym.envs.params import observation_table
from cvpst_gym.envs.vector_env import CVPSTVectorEnv

ID = "cvpst_gym/Cycle-v0"
SHORT = {"cycle": ["udds", "us06"], "window_s": 3.0, "random_offset": True}  # many short episodes


def test_registered_with_json_spec_and_vector_entry_point():
    assert ID in CYCLE_ENV_IDS
    spec = gym.spec(ID)
    assert spec.vector_entry_point is not None
    assert spec.max_episode_steps is None  # a cycle of any length runs to its end
    assert json.loads(spec.to_json())["kwargs"] == spec.kwargs
    env = gym.make(ID).unwrapped
    assert env.observation_space.shape == (18,) and env.params.task.time_limit == 1800.0
    assert isinstance(gym.make_vec(ID, num_envs=2, vectorization_mode="vector_entry_point"), CVPSTVectorEnv)


def test_gymnasium_check_env_warnings_as_errors():
    env = gym.make(ID, render_mode="rgb_array").unwrapped
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        gym_check_env(env, skip_render_check=False)


def test_sb3_check_env_warnings_as_errors():
    env = gym.make(ID).unwrapped
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sb3_check_env(env, warn=True)


def _rollout(env, seed, n):
    obs, info = env.reset(seed=seed)
    rng = np.random.default_rng(0)
    out = [obs]
    for _ in range(n):
        obs, r, term, trunc, info = env.step(rng.uniform(-1, 1, 2).astype(np.float32))
        out.append(np.append(obs, [r, term, trunc, info["fuel_g"], info["cycle_time_s"]]))
        if term or trunc:
            obs, info = env.reset()
            out.append(obs)
    return np.concatenate(out)


def test_seeded_determinism():
    kw = {**SHORT, "randomize": {"grade_percent": [-4, 4], "payload_kg": [0, 300], "wind_kmh": [-20, 20]}}
    a = _rollout(gym.make(ID, **kw), 11, 120)
    b = _rollout(gym.make(ID, **kw), 11, 120)
    c = _rollout(gym.make(ID, **kw), 12, 120)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)


@pytest.mark.parametrize("clone", [pickle, copy])
def test_pickle_and_deepcopy_of_a_running_env(clone):
    env = gym.make(ID, cycle="udds", render_mode="rgb_array")
    env.reset(seed=3)
    rng = np.random.default_rng(5)
    for _ in range(150):
        env.step(rng.uniform(-1, 1, 2))
    env.render()
    twin = pickle.loads(pickle.dumps(env)) if clone is pickle else copy.deepcopy(env)
    for _ in range(30):
        a = rng.uniform(-1, 1, 2)
        o1, r1, t1, u1, i1 = env.step(a)
        o2, r2, t2, u2, i2 = twin.step(a)
        np.testing.assert_array_equal(o1, o2)
        assert (r1, t1, u1, i1["fuel_g"]) == (r2, t2, u2, i2["fuel_g"])


def test_vector_equals_scalar_envs_including_autoreset():
    """Sub-envs on different cycles and offsets, vs scalar envs seeded alike, to 1e-9."""
    n, steps = 5, 150
    kw = {**SHORT, "cycle": ["udds", "hwfet", "us06", "wltc_3b"], "randomize": {"grade_percent": [-6, 6]}}
    venv = gym.make_vec(ID, num_envs=n, vectorization_mode="vector_entry_point", **kw)
    envs = [gym.make(ID, **kw) for _ in range(n)]
    vobs, _ = venv.reset(seed=42)
    sobs = np.array([e.reset(seed=42 + i)[0] for i, e in enumerate(envs)])
    np.testing.assert_allclose(vobs, sobs, rtol=0, atol=1e-9)
    rng = np.random.default_rng(0)
    needs_reset = [False] * n
    resets, cycles = 0, set()
    for t in range(steps):
        actions = rng.uniform(-1.2, 1.2, (n, 2))
        vobs, vrew, vterm, vtrunc, vinfo = venv.step(actions)
        for i, env in enumerate(envs):
            if needs_reset[i]:
                obs, info = env.reset()
                rew, term, trunc = 0.0, False, False
                resets += 1
            else:
                obs, rew, term, trunc, info = env.step(actions[i])
            needs_reset[i] = term or trunc
            np.testing.assert_allclose(vobs[i], obs, rtol=0, atol=1e-9, err_msg=f"step {t} env {i}")
            assert abs(vrew[i] - rew) <= 1e-9 and vterm[i] == term and vtrunc[i] == trunc
            for k in (
                "speed_kmh",
                "fuel_g",
                "target_speed_kmh",
                "brake_work_j",
                "cycle_time_s",
                "engine_work_j",
            ):
                assert abs(vinfo[k][i] - info[k]) <= 1e-9 * max(1.0, abs(info[k])), (k, t, i)
            cycles.add(info["cycle_index"])
    assert resets >= n and len(cycles) >= 3


def test_observation_preview_and_layout():
    env = gym.make(ID, cycle="udds").unwrapped
    table = observation_table(env.params)
    assert [e.name for e in table[:12]] == [
        e.name for e in observation_table(gym.make("cvpst_gym/Accel-v0").unwrapped.params)
    ]
    obs, info = env.reset(seed=0, options={"offset_s": 30.0})
    lo = np.array([e.low for e in table])
    hi = np.array([e.high for e in table])
    x = (obs.astype(float) + 1) / 2 * (hi - lo) + lo
    udds = load_cycle("udds")
    for row, ahead in zip(range(12, 16), (1, 2, 5, 10), strict=True):
        assert x[row] == pytest.approx(udds.speed_at(30.0 + ahead), abs=1e-4)
    assert x[7] == pytest.approx(udds.speed_at(30.0), abs=1e-4)
    assert info["speed_kmh"] == pytest.approx(udds.speed_at(30.0) * 3.6)  # starts on the trace
    assert set(INFO_KEYS) | set(CYCLE_INFO_KEYS) <= set(info)


def _brake_run(pedal, steps, offset=200.0):
    env = gym.make(ID, cycle="hwfet").unwrapped
    obs, info = env.reset(seed=0, options={"offset_s": offset})
    infos = [info]
    for _ in range(steps):
        obs, r, term, trunc, info = env.step(np.array([0.0, pedal]))
        infos.append(info)
    return env, infos


def test_full_brake_decelerates_at_its_rating_stops_and_holds():
    env, infos = _brake_run(-1.0, 60)
    v = np.array([i["speed_kmh"] for i in infos]) / 3.6
    decel = -(v[6] - v[1]) / 0.5
    assert 0.8 * 9.80665 < decel < 0.8 * 9.80665 + 1.5  # brake plus road load and engine braking
    assert v[-1] == 0.0 and np.all(v >= 0.0) and np.all(np.diff(v) <= 1e-12)  # stops, never backwards
    assert infos[10]["brake_power_kw"] > 0 and infos[-1]["brake_power_kw"] == 0.0  # holds at rest
    mass = env.params.powertrain.vehicle.total_mass + env.params.payload  # EPA test mass, 800 + 136 kg
    assert env.params.payload == 136.0 and env.params.wind == 0.0  # the cycles' EPA test conditions
    assert infos[10]["pedal"] == -1.0 and infos[10]["brake_force_n"] == pytest.approx(0.8 * 9.80665 * mass)
    _, coast = _brake_run(0.0, 6)
    v_coast = coast[6]["speed_kmh"] / 3.6
    assert v[6] < v_coast - 3.0  # braking slows the car much more than coasting
    assert coast[6]["fuel_rate_gs"] == 0.0  # closed throttle on overrun: fuel cut


def test_standstill_brake_holds_against_throttle_on_a_downhill():
    env = gym.make(ID, cycle="udds", grade_percent=-10.0).unwrapped
    env.reset(seed=0)
    for _ in range(20):
        *_, info = env.step(np.array([0.0, -0.5]))
    assert info["speed_kmh"] == 0.0


def test_energy_balance_with_braking():
    """Engine work = ΔKE + road load + transmission, clutch, brake, shift losses + accessories."""
    env = gym.make(ID, cycle="us06", payload_kg=150.0).unwrapped
    env.reset(seed=0)
    rng = np.random.default_rng(3)
    for k in range(900):
        pedal = 0.8 if (k // 60) % 2 == 0 else -0.6
        *_, info = env.step(np.array([np.clip(rng.normal(0.0, 0.4), -1, 1), pedal]))
    gained = info["kinetic_energy_j"] - info["kinetic_energy0_j"]
    spent = (
        info["engine_work_j"] - info["road_work_j"] - info["transmission_loss_j"] - info["clutch_loss_j"]
        - info["brake_work_j"] - info["shift_loss_j"] - info["accessory_work_j"]
    )  # fmt: skip
    assert info["brake_work_j"] > 0.1 * info["engine_work_j"]
    assert abs(gained - spent) <= 1e-3 * info["engine_work_j"]


@pytest.mark.parametrize(
    "options, match",
    [
        ({"cycle": "nedc"}, "cycle must be one of"),
        ({"offset_s": -1}, "offset_s must be a finite number >= 0"),
        ({"offset_s": 1369.5}, "offset_s must leave room"),
        ({"initial_speed_kmh": 10}, "reset option must be one of"),
    ],
)
def test_invalid_options_raise(options, match):
    env = gym.make(ID, cycle="udds").unwrapped
    with pytest.raises(ValueError, match=match):
        env.reset(seed=0, options=options)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"cycle": "nedc"}, "cycle must be one of"),
        ({"cycle": []}, "non-empty list"),
        ({"time_limit_s": 10}, "does not apply to task='cycle'"),
        ({"window_s": 700.0, "cycle": "us06"}, "window_s must be in"),
        ({"max_brake_decel_g": 5.0}, "max_brake_decel"),
        ({"randomize": {"initial_speed_kmh": [0, 10]}}, "randomize key must be one of"),
        ({"task": "accel"}, "task='cycle' only"),
    ],
)
def test_invalid_kwargs_raise(kwargs, match):
    with pytest.raises(ValueError, match=match):
        gym.make(ID, **kwargs)


def test_cycle_keywords_need_the_cycle_task():
    with pytest.raises(ValueError, match="needs task='cycle'"):
        gym.make("cvpst_gym/Accel-v0", cycle="udds")


def test_metrics_definitions():
    m = cycle_metrics(
        fuel_kg=0.745, distance_m=20e3, time_s=100.0, sq_error=100.0 * (1 / 3.6) ** 2, outside_band_s=5.0,
        engine_work_j=0.3 * 0.745 * 42.5e6, shifts=3,
    )  # fmt: skip
    assert m["fuel_l_per_100km"] == pytest.approx(5.0)
    assert m["fuel_mpg"] == pytest.approx(235.215 / 5.0)
    assert m["tracking_rms_kmh"] == pytest.approx(1.0)
    assert m["outside_band_frac"] == pytest.approx(0.05)
    assert m["engine_efficiency"] == pytest.approx(0.3)
    short = cycle_metrics(1e-3, 5.0, 1.0, 0.0, 0.0, 0.0, 0)  # under 10 m: undefined, reported as 0
    assert short["fuel_l_per_100km"] == 0.0 and short["fuel_mpg"] == 0.0


configs = st.fixed_dictionaries(
    {
        "cycle": st.sampled_from(["udds", "hwfet", "us06", "wltc_3b", ["udds", "wltc_3b"]]),
        "window_s": st.sampled_from([None, 5.0, 20.0]),
        "random_offset": st.booleans(),
        "max_brake_decel_g": st.floats(0.0, 1.5),
        "grade_percent": st.floats(-20.0, 20.0),
        "payload_kg": st.floats(0.0, 2000.0),
        "wind_kmh": st.floats(-150.0, 150.0),
        "dt": st.sampled_from([0.05, 0.1, 0.25]),
        "rc_rate_max": st.floats(0.1, 20.0),
        "powertrain": st.fixed_dictionaries(
            {"vehicle": st.fixed_dictionaries({"mass": st.floats(400.0, 3000.0)})}
        ),
    }
)


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(cfg=configs, seed=st.integers(0, 2**31 - 1), mode=st.sampled_from(["uniform", "bang", "extreme"]))
def test_random_configs_and_actions_stay_finite_and_in_bounds(cfg, seed, mode):
    n, steps = 8, 150
    venv = gym.make_vec(ID, num_envs=n, vectorization_mode="vector_entry_point", **cfg)
    obs, _ = venv.reset(seed=seed)
    assert obs.dtype == np.float32 and venv.observation_space.contains(obs)
    rng = np.random.default_rng(seed)
    for _ in range(steps):
        if mode == "uniform":
            a = rng.uniform(-1, 1, (n, 2))
        elif mode == "bang":
            a = rng.choice([-1.0, 1.0], (n, 2))
        else:
            a = rng.choice([-1e6, -1.0, 0.0, 1.0, 1e6], (n, 2))
        obs, rew, term, trunc, info = venv.step(a)
        assert np.all(np.isfinite(obs)) and venv.observation_space.contains(obs) and np.all(np.isfinite(rew))
        assert np.all(info["speed_kmh"] >= 0) and np.all(np.isfinite(info["fuel_g"]))
        assert np.all(info["engine_speed_rpm"] >= 1000.0 - 1e-6) and np.all(info["brake_work_j"] >= 0)


def test_baseline_tracks_hwfet_within_band():
    """The PI + feedforward tracker on the best-efficiency line: ≥ 98 % of HWFET within ±2 km/h."""
    m = run_cycles(("hwfet",))["hwfet"]
    assert m["time_s"] == pytest.approx(765.0)
    assert 1.0 - m["outside_band_frac"] >= 0.98
    assert m["tracking_rms_kmh"] < 1.0
    assert abs(m["distance_m"] - load_cycle("hwfet").distance) < 50.0
    assert 3.0 < m["fuel_l_per_100km"] < 8.0 and 0.2 < m["engine_efficiency"] < 0.39


def test_baseline_predict_interface_and_state():
    env = gym.make(ID, cycle="udds")
    pol = CycleTracker(env.unwrapped.params)
    obs, _ = env.reset(seed=0, options={"offset_s": 20.0})
    a, state = pol.predict(obs, None, np.array([True]))
    assert a.shape == (2,) and a.dtype == np.float32 and env.action_space.contains(a)
    batch, state2 = pol.predict(np.stack([obs, obs]), None, np.array([True, True]))
    assert batch.shape == (2, 2) and state2[0].shape == (2,)
    with pytest.raises(ValueError, match="drive-cycle env"):
        CycleTracker(gym.make("cvpst_gym/Accel-v0").unwrapped.params)


@pytest.mark.slow
def test_baseline_tracks_every_cycle_within_band():
    results = run_cycles()
    for name, m in results.items():
        assert 1.0 - m["outside_band_frac"] >= 0.98, (name, m)


def test_a_long_user_cycle_runs_to_its_end(tmp_path):
    """A 3000 s user cycle is not cut at the longest shipped cycle's 1800 s, scalar or vector."""
    t = np.arange(0.0, 3001.0)
    csv = tmp_path / "long.csv"
    csv.write_text("time_s,speed_mps\n" + "\n".join(f"{a:g},{0.0:g}" for a in t) + "\n")
    env = gym.make(ID, cycle=str(csv))
    env.reset(seed=0)
    steps, trunc = 0, False
    while not trunc:
        *_, trunc, info = env.step(np.array([0.0, -0.1]))
        steps += 1
    assert steps == 30000 and info["time_s"] == pytest.approx(3000.0)
    venv = gym.make_vec(ID, num_envs=2, vectorization_mode="vector_entry_point", cycle=str(csv))
    assert venv.max_episode_steps is None
