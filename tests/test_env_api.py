"""Gymnasium and SB3 battery on every registered id: checkers, determinism, pickling, options."""

from __future__ import annotations

import copy
import json
import pickle
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import cvpst_gym  # noqa: F401  (registers the ids)
from cvpst_gym.envs import ENV_IDS
from cvpst_gym.envs.baselines import EngineSpeedTracker
from cvpst_gym.envs.observation import INFO_KEYS

IDS = sorted(ENV_IDS)


@pytest.mark.parametrize("env_id", IDS)
def test_registered_with_json_spec(env_id):
    spec = gym.spec(env_id)
    assert spec.vector_entry_point is not None
    assert spec.max_episode_steps is None  # the env's own kwargs decide the episode's length
    back = json.loads(spec.to_json())
    assert back["kwargs"] == spec.kwargs


@pytest.mark.parametrize("env_id", IDS)
def test_gymnasium_check_env_warnings_as_errors(env_id):
    env = gym.make(env_id, render_mode="rgb_array").unwrapped
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        gym_check_env(env, skip_render_check=False)


@pytest.mark.parametrize("env_id", IDS)
def test_sb3_check_env_warnings_as_errors(env_id):
    env = gym.make(env_id).unwrapped
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sb3_check_env(env, warn=True)


def _rollout(env, seed, n, actions_seed=0):
    obs, info = env.reset(seed=seed)
    rng = np.random.default_rng(actions_seed)
    out = [obs]
    for _ in range(n):
        obs, r, term, trunc, info = env.step(rng.uniform(-1, 1, 2).astype(np.float32))
        out.append(np.append(obs, [r, term, trunc, info["fuel_g"]]))
        if term or trunc:
            obs, info = env.reset()
            out.append(obs)
    return np.concatenate(out)


@pytest.mark.parametrize("env_id", IDS)
def test_seeded_determinism(env_id):
    kw = {
        "randomize": {"grade_percent": [-4, 4], "payload_kg": [0, 300], "wind_kmh": [-20, 20]},
        "time_limit_s": 4,
    }
    a = _rollout(gym.make(env_id, **kw), 11, 120)
    b = _rollout(gym.make(env_id, **kw), 11, 120)
    c = _rollout(gym.make(env_id, **kw), 12, 120)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)


def _advance(env, k):
    rng = np.random.default_rng(5)
    return [env.step(rng.uniform(-1, 1, 2)) for _ in range(k)]


@pytest.mark.parametrize("clone", [pickle, copy])
def test_pickle_and_deepcopy_of_a_running_env(clone):
    env = gym.make("cvpst_gym/Accel-v0", render_mode="rgb_array")
    env.reset(seed=3)
    _advance(env, 15)
    env.render()  # a live matplotlib figure must not break cloning
    twin = pickle.loads(pickle.dumps(env)) if clone is pickle else copy.deepcopy(env)
    for (o1, r1, t1, u1, _), (o2, r2, t2, u2, _) in zip(_advance(env, 20), _advance(twin, 20), strict=True):
        np.testing.assert_array_equal(o1, o2)
        assert (r1, t1, u1) == (r2, t2, u2)
    assert twin.render().shape == (360, 640, 3)


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_action_raises(bad):
    env = gym.make("cvpst_gym/Accel-v0").unwrapped
    env.reset(seed=0)
    with pytest.raises(ValueError, match="finite"):
        env.step(np.array([0.0, bad]))


def test_out_of_range_actions_are_clipped():
    a, b = gym.make("cvpst_gym/Accel-v0").unwrapped, gym.make("cvpst_gym/Accel-v0").unwrapped
    a.reset(seed=0)
    b.reset(seed=0)
    for _ in range(30):
        oa, ra, *_ = a.step(np.array([-7.0, 3.0]))
        ob, rb, *_ = b.step(np.array([-1.0, 1.0]))
        np.testing.assert_array_equal(oa, ob)
        assert ra == rb


def test_wrong_action_shape_raises():
    env = gym.make("cvpst_gym/Accel-v0").unwrapped
    env.reset(seed=0)
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros(3))


@pytest.mark.parametrize(
    "options, match",
    [
        ({"speed": 3}, "reset option must be one of"),
        ({"grade_percent": float("nan")}, "grade_percent must be a finite number"),
        ({"grade_percent": 45}, r"grade_percent must be a finite number in \[-20, 20\]"),
        ({"payload_kg": -1}, "payload_kg"),
        ({"wind_kmh": "fast"}, "wind_kmh must be a number"),
        ({"initial_speed_kmh": 120}, "initial_speed_kmh must be below target_speed_kmh"),
        ({"target_speed_kmh": True}, "target_speed_kmh must be a number"),
    ],
)
def test_invalid_options_raise(options, match):
    env = gym.make("cvpst_gym/Accel-v0").unwrapped
    with pytest.raises(ValueError, match=match):
        env.reset(seed=0, options=options)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"task": "cruise"}, "task must be one of"),
        ({"reward": {"speed": 1.0}}, "reward key must be one of"),
        ({"reward": {"fuel": -1.0}}, "reward weight fuel must be"),
        ({"randomize": {"grade_percent": [3, -3]}}, "low <= high"),
        ({"randomize": {"initial_speed_kmh": [0, 150]}}, "initial speeds must stay below"),
        ({"dt": 0.0}, "dt must be"),
        ({"n_substeps": 0}, "n_substeps"),
        ({"powertrain": {"vehicle": {"mass": -5}}}, "mass"),
        ({"powertrain": {"transmission": "step"}}, "transmission must be 'cvpst'"),
    ],
)
def test_invalid_kwargs_raise(kwargs, match):
    with pytest.raises(ValueError, match=match):
        gym.make("cvpst_gym/Accel-v0", **kwargs)


def test_options_set_the_start_state():
    env = gym.make("cvpst_gym/EcoAccel-v0").unwrapped
    obs, info = env.reset(
        seed=0,
        options={"initial_speed_kmh": 50, "target_speed_kmh": 120, "grade_percent": 5, "payload_kg": 100},
    )
    assert info["speed_kmh"] == pytest.approx(50)
    assert info["target_speed_kmh"] == pytest.approx(120)
    assert env._state.mass[0] == pytest.approx(900)
    assert obs[11] == pytest.approx(0.25)
    assert 1000 <= info["engine_speed_rpm"] <= 3500


def test_randomization_draws_from_np_random():
    env = gym.make(
        "cvpst_gym/Accel-v0", randomize={"grade_percent": [-5, 5], "target_speed_kmh": [80, 120]}
    ).unwrapped
    draws = set()
    for seed in range(5):
        _, info = env.reset(seed=seed)
        g = env._state.grade[0]
        assert -5 <= g <= 5 and 80 <= info["target_speed_kmh"] <= 120
        draws.add(round(g, 9))
    assert len(draws) == 5
    _, info = env.reset(seed=0, options={"grade_percent": 1.5})
    assert env._state.grade[0] == 1.5


@pytest.mark.parametrize("env_id", IDS)
def test_info_reports_physics_and_reward_terms(env_id):
    env = gym.make(env_id).unwrapped
    obs, info = env.reset(seed=0)
    assert set(INFO_KEYS) <= set(info)
    obs, r, *_, info = env.step(np.array([0.0, 1.0]))
    terms = sum(v for k, v in info.items() if k.startswith("reward_"))
    assert r == pytest.approx(terms, abs=1e-12)
    assert env.observation_space.contains(obs)
    assert info["engine_speed_rpm"] >= 1000 - 1e-9  # the clutch slips: never below idle


@pytest.mark.parametrize("env_id", [*IDS, "cvpst_gym/Cycle-v0"])
def test_info_is_a_new_dict_of_python_scalars_each_step(env_id):
    # The scalar env reuses its step buffers: an info already returned must not change, and each
    # value is the same Python scalar the vector env's car 0 reports.
    env = gym.make(env_id)
    venv = gym.make_vec(env_id, num_envs=1, vectorization_mode="vector_entry_point")
    env.reset(seed=3)
    venv.reset(seed=3)
    kept = []
    for t in range(30):
        a = np.array([np.sin(t), 0.8])
        _, _, _, _, info = env.step(a)
        _, _, _, _, vinfo = venv.step(a[None])
        kept.append((info, dict(info)))
        for k, v in info.items():
            kind = vinfo[k].dtype.kind
            assert type(v) is {"b": bool, "i": int, "f": float}[kind], k
            assert v == vinfo[k][0], k
    assert all(info == snapshot for info, snapshot in kept)
    assert len({id(info) for info, _ in kept}) == len(kept)


def test_render_dashboard_and_fps():
    env = gym.make("cvpst_gym/Accel-v0", render_mode="rgb_array")
    assert env.metadata["render_fps"] == 10
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (360, 640, 3) and frame.dtype == np.uint8
    assert frame.min() < 50 and frame.max() == 255  # ink on a white page


def test_accel_policy_reaches_target_and_terminates():
    env = gym.make("cvpst_gym/Accel-v0")
    pol = EngineSpeedTracker(env.unwrapped.params)
    obs, info = env.reset(seed=0)
    total: dict[str, float] = {}
    for _ in range(300):
        obs, r, term, trunc, info = env.step(pol.predict(obs)[0])
        for k, v in info.items():
            if k.startswith("reward_"):
                total[k] = total.get(k, 0.0) + v
        if term or trunc:
            break
    assert term and not trunc
    assert info["speed_kmh"] >= 100.0
    assert 7.0 < info["time_s"] < 10.5  # thesis table 6-4: 7.9 s (optimistic), five-speed 9.7 s
    assert total["reward_progress"] == pytest.approx(1.0)
    # The last step charges time only up to the located crossing: the time terms price the metric.
    assert info["target_time_s"] < info["time_s"] - 1e-3
    assert total["reward_time"] == pytest.approx(-0.1 * info["target_time_s"], rel=1e-12)
    assert total["reward_stop"] == 0.0  # the tracker never pushes into a stop
    assert total["reward_belt"] < 0.0  # full throttle at low rc loads the belt past 90 % of capacity


def test_eco_accel_misses_budget_with_penalty():
    env = gym.make("cvpst_gym/EcoAccel-v0")
    env.reset(seed=0)
    for _ in range(200):
        obs, r, term, trunc, info = env.step(np.array([0.0, -1.0]))  # throttle closed: never moves
        if term or trunc:
            break
    assert trunc and not term
    assert info["time_s"] == pytest.approx(15.0)
    assert info["reward_miss"] == pytest.approx(-2.0)


@pytest.mark.parametrize("kmh", [0.5, 2.0, 5.0, 6.5, 8.0, 30.0, 90.0])
def test_rolling_start_picks_a_sensible_ratio(kmh):
    """A rolling start at any speed gets a valid ratio: rc_max in first gear below ~6 km/h (where no
    ratio reaches mid-range engine speed), never the top gear at rc_min with a slipping clutch."""
    from cvpst_gym.envs import state as core

    pt = gym.make("cvpst_gym/Accel-v0").unwrapped.params.powertrain
    rc, gear = core.initial_ratio(pt, np.array([kmh / 3.6]))
    assert pt.cvpst.rc_min <= rc[0] <= pt.cvpst.rc_max
    if kmh < 6.0:
        assert gear[0] == 0 and rc[0] == pytest.approx(pt.cvpst.rc_max)
    rtf = pt.transmission_ratio(rc, gear)[0] * pt.vehicle.final_drive_ratio
    w = rtf * kmh / 3.6 / pt.vehicle.wheel_radius
    assert w <= pt.engine.max_speed


@pytest.mark.parametrize(
    ("kwargs", "seconds"), [({"time_limit_s": 30.0}, 30.0), ({"time_limit_s": 4.0, "dt": 0.05}, 4.0)]
)
def test_time_limit_and_dt_kwargs_decide_the_episode(kwargs, seconds):
    """EcoAccel with a 30 s budget runs 30 s (the registration once cut it at 15 s); dt sets the steps."""
    env = gym.make("cvpst_gym/EcoAccel-v0", **kwargs)
    env.reset(seed=0)
    steps, trunc, info = 0, False, {}
    while not trunc:
        _, _, term, trunc, info = env.step(np.array([0.0, -1.0]))  # closed throttle: never arrives
        assert not term
        steps += 1
    assert steps == round(seconds / kwargs.get("dt", 0.1))
    assert info["time_s"] == pytest.approx(seconds) and info["reward_miss"] < 0


def _docstring_table(cls) -> list[tuple[int, str, float | None, float | None]]:
    rows = []
    for line in cls.__doc__.split("## Observation Space")[1].split("##")[0].splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) == 5 and cells[0].isdigit():
            lo, hi = (None if c == "T" else float(c.replace("−", "-")) for c in cells[3:5])
            rows.append((int(cells[0]), cells[2], lo, hi))
    return rows


@pytest.mark.parametrize(
    ("cls_path", "env_id"),
    [("cvpst_gym.envs.accel_env:CVPSTAccelEnv", "cvpst_gym/Accel-v0"),
     ("cvpst_gym.envs.cycle_env:CVPSTCycleEnv", "cvpst_gym/Cycle-v0")],
)  # fmt: skip
def test_class_docstring_observation_table_is_the_env_table(cls_path, env_id):
    """Every row of the docstring's observation table is the env's own entry, in display units."""
    import importlib

    from cvpst_gym.envs.params import observation_table

    module, name = cls_path.split(":")
    cls = getattr(importlib.import_module(module), name)
    entries = observation_table(gym.make(env_id).unwrapped.params)
    rows = _docstring_table(cls)
    assert [r[0] for r in rows] == list(range(len(entries)))
    scale = {"m/s": ("km/h", 3.6), "rad/s": ("rpm", 60 / (2 * np.pi))}
    for (k, unit, lo, hi), e in zip(rows, entries, strict=True):
        shown, factor = scale.get(e.unit, (e.unit, 1.0))
        assert unit.replace("—", "-").replace("m/s²", "m/s2") == shown, (k, unit, e)
        for printed, value in ((lo, e.low), (hi, e.high)):
            if printed is not None:
                assert printed == pytest.approx(value * factor, abs=0.051), (k, printed, value * factor)
