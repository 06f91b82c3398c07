"""The engine-speed action (:mod:`agents.setpoint`): a target engine speed reached by the ratio controller.

The map must make the engine follow the target it is given, shift the step-up gearbox itself (down
while the car brakes, so that a target above the fuel cut's threshold keeps the cut down to low
speed), refuse bad ranges and non-finite input, and travel with a trained model: a run records
it, its model composes it in ``cvpst evaluate`` as the zoo's wrapper does on one env.
"""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import yaml

import cvpst_gym  # noqa: F401
from agents.cycle_baselines import CycleTracker
from agents.fuel_cut import closed_throttle_by_speed
from agents.setpoint import EngineSpeedAction, EngineSpeedWrapper, full_launch, make_action_map
from agents.train import load_config, train
from cvpst_gym.config import configs_dir
from cvpst_gym.units import RAD_S_PER_RPM as RPM

CYCLE = "cvpst_gym/Cycle-v0"
DEFAULT_SPEC = {"name": "engine_speed", "low_rpm": None, "high_rpm": None, "lookahead": False}


def _drive(cycle: str, a0: float, seconds: float | None = None):
    """Drive ``cycle`` with the tracker's pedal and the constant engine-speed action ``a0``; the trace."""
    from agents.metrics import TRACE_KEYS

    env = gym.make(CYCLE, cycle=cycle)
    params = env.unwrapped.params
    amap, tracker = EngineSpeedAction(params), CycleTracker(params)
    obs, info = env.reset(seed=0)
    rows, state, start = [info], None, np.array([True])
    while True:
        pedal, state = tracker.predict(obs[None], state, start)
        start = np.array([False])
        obs, _, term, trunc, info = env.step(amap.compose(obs[None], np.array([[a0, pedal[0, 1]]]))[0])
        rows.append(info)
        if term or trunc or (seconds is not None and info["time_s"] >= seconds):
            break
    keys = [k for k in (*TRACE_KEYS, "clutch_slipping") if k in rows[0]]
    return amap, {k: np.array([float(r[k]) for r in rows]) for k in keys}


def _plain_episode(model, kwargs, seed):
    """One episode of an ES model through plain SB3 (``policy.predict``) and the wrapper: the last info."""
    from stable_baselines3.common.policies import ActorCriticPolicy

    policy = ActorCriticPolicy.load(str(model))
    env = EngineSpeedWrapper(gym.make(CYCLE, **kwargs))
    obs, _ = env.reset(seed=seed)
    done = False
    while not done:
        action, _ = policy.predict(obs, deterministic=True)
        obs, _, term, trunc, info = env.step(action)
        done = term or trunc
    return info


def test_the_action_spans_the_range_from_low_to_high_rpm():
    params = gym.make(CYCLE).unwrapped.params
    amap = EngineSpeedAction(params, 1200.0, 3000.0)
    w = amap.target_speed(np.array([[-1.0, 0.0], [0.0, 0.0], [1.0, 0.0], [7.0, 0.0]])) / RPM
    assert w == pytest.approx([1200.0, 2100.0, 3000.0, 3000.0])
    default = EngineSpeedAction(params)
    assert default.low == pytest.approx(1.08 * params.powertrain.clutch_speed)
    assert default.high == pytest.approx(0.97 * params.powertrain.engine.max_speed)


@pytest.mark.parametrize("a0, rpm", [(-0.6, 1543.0), (0.2, 2469.0)])
def test_the_engine_follows_the_target_while_the_car_cruises(a0, rpm):
    """HWFET's cruise at ~80-95 km/h: the engine at the commanded speed, through either step-up gear."""
    amap, tr = _drive("hwfet", a0, seconds=300.0)
    target = amap.target_speed(np.array([[a0, 0.0]]))[0] / RPM
    assert target == pytest.approx(rpm, abs=1.0)  # 1080 + (a0 + 1) / 2 · (3395 − 1080)
    cruise = (tr["time_s"] > 60.0) & (tr["speed_kmh"] > 40.0) & (tr["clutch_slipping"] == 0.0)
    assert cruise.sum() > 1000
    # one step of the rate limit is ~0.03 of variator ratio: the engine within 2 % of its target
    err = np.abs(tr["engine_speed_rpm"][cruise] / target - 1.0)
    assert np.median(err) < 0.005 and np.quantile(err, 0.95) < 0.02


def test_a_target_above_the_fuel_cut_keeps_the_cut_while_the_car_brakes_to_low_speed():
    """The map shifts down while braking: UDDS's closed-throttle steps at 10-25 km/h get the cut."""
    _, tr = _drive("udds", -1.0)
    low, mid, high = closed_throttle_by_speed(tr)
    assert mid["steps"] > 300 and mid["first_gear"] > 0.8 and mid["cut"] > 0.95
    assert high["cut"] > 0.95
    assert tr["step_up_shifts"][-1] > 20  # it shifts, up and down, by itself


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"low_rpm": 3000.0, "high_rpm": 1200.0}, "must be finite with 0 < low_rpm < high_rpm"),
        ({"low_rpm": float("nan")}, "low_rpm=nan"),
        ({"high_rpm": -5.0}, "high_rpm=-5"),
    ],
)
def test_a_bad_range_is_one_error_naming_both_ends(kwargs, match):
    params = gym.make(CYCLE).unwrapped.params
    with pytest.raises(ValueError, match=match):
        EngineSpeedAction(params, **kwargs)


def test_a_non_finite_observation_or_a_bad_shape_is_refused():
    env = gym.make(CYCLE)
    obs, _ = env.reset(seed=0)
    amap = EngineSpeedAction(env.unwrapped.params)
    bad = obs.copy()
    bad[0] = np.nan
    with pytest.raises(ValueError, match="non-finite observation or action"):
        amap.compose(bad[None], np.zeros((1, 2)))
    with pytest.raises(ValueError, match=r"1 observations need \(1, 2\) actions"):
        amap.compose(obs[None], np.zeros((2, 2)))
    with pytest.raises(ValueError, match="action_map must be"):
        make_action_map({"name": "torque"}, env.unwrapped.params)


def test_the_wrapper_steps_the_env_with_the_composed_action():
    env = EngineSpeedWrapper(gym.make(CYCLE, cycle="udds"))
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros(2, dtype=np.float32))
    plain = gym.make(CYCLE, cycle="udds")
    obs, _ = env.reset(seed=3)
    plain_obs, _ = plain.reset(seed=3)
    rng = np.random.default_rng(0)
    for _ in range(200):
        a = rng.uniform(-1, 1, 2).astype(np.float32)
        expected = env.action_map.compose(plain_obs[None], a[None])[0]
        obs, r, *_ = env.step(a)
        plain_obs, r_plain, *_ = plain.step(expected)
        assert np.array_equal(env.env_action, expected) and np.array_equal(obs, plain_obs) and r == r_plain


@pytest.mark.parametrize(
    "wrapper, match",
    [
        (
            "{agents.setpoint.EngineSpeedWrapper: {low_rpm: 900, idle: 1}}",
            "takes low_rpm, high_rpm and lookahead, got",
        ),
        ("{agents.setpoint.EngineSpeedWrapper: {low_rpm: 0}}", "low_rpm must be a number > 0"),
        ("{agents.setpoint.EngineSpeedWrapper: {low_rpm: 3000, high_rpm: 2000}}", "needs low_rpm < high_rpm"),
        ("{agents.setpoint.EngineSpeedWrapper: {lookahead: 1}}", "lookahead must be true, false or null"),
        ("gymnasium.wrappers.ClipAction", "env_wrapper must be one of"),
    ],
)
def test_a_bad_wrapper_in_a_config_is_one_error_naming_it(wrapper, match, tmp_path):
    cfg = tmp_path / "es.yml"
    cfg.write_text(f"{CYCLE}:\n  n_timesteps: 1000\n  env_wrapper: {wrapper}\n")
    with pytest.raises(ValueError, match=match):
        load_config(cfg, CYCLE, "es")


def test_a_policy_cannot_be_a_residual_and_set_the_engine_speed(tmp_path):
    cfg = tmp_path / "ppo.yml"
    cfg.write_text(
        f"{CYCLE}:\n  env_wrapper: agents.setpoint.EngineSpeedWrapper\n"
        f"agents:\n  {CYCLE}:\n    residual: cycle-tracker\n"
    )
    with pytest.raises(ValueError, match="not both"):
        load_config(cfg, CYCLE, "ppo")


def test_an_es_run_records_the_map_and_its_model_composes_it_as_the_wrapper_does(tmp_path):
    """A tiny ES run with the map: its config and model carry it; ``ModelAgent`` and the wrapper agree."""
    from agents.load import ModelAgent
    from agents.runner import run_episodes

    run = train(
        CYCLE, algo="es", out=tmp_path / "run", seed=1, timesteps=6_000, progress_bar=False,
        hyperparams=["pairs:2", "episodes:1", "policy_kwargs:{net_arch: [8]}", "learning_rate:0.05",
                     "env_wrapper:agents.setpoint.EngineSpeedWrapper"],
        checkpoint_freq=10**9, eval_freq=10**9, eval_episodes=1,
    )  # fmt: skip
    cfg = yaml.safe_load((run / "config.yml").read_text())
    assert cfg["action_map"] == DEFAULT_SPEC
    model = run / "final_model.zip"
    # the training env's own keywords (without its draws): the observation the policy saw in training
    kwargs = {k: v for k, v in cfg["env_kwargs"].items() if k != "randomize"}
    rec = run_episodes(CYCLE, lambda p: ModelAgent(model, p, algo="es"), 1, 5, kwargs)[0]
    info = _plain_episode(model, kwargs, 5)
    assert rec.summary()["fuel_g"] == pytest.approx(info["fuel_g"], rel=1e-12)
    # without the map the same policy drives another episode: the map is what was applied
    bare = ModelAgent(model, gym.make(CYCLE, **kwargs).unwrapped.params, algo="es")
    bare.action_map = None
    rec_bare = run_episodes(CYCLE, lambda p: bare, 1, 5, kwargs)[0]
    assert rec_bare.summary()["fuel_g"] != pytest.approx(info["fuel_g"], rel=1e-3)


def test_a_ppo_run_with_the_map_exports_a_model_that_composes_it(tmp_path):
    """The SB3 path: ``cvpst train`` wraps the vector env with the map; the exported model carries it."""
    from agents.load import ModelAgent

    cfg = tmp_path / "ppo.yml"
    cfg.write_text(
        f"{CYCLE}:\n  n_steps: 64\n  batch_size: 64\n  n_epochs: 1\n"
        f"  env_kwargs: {{cycle: udds, window_s: 20.0, random_offset: true}}\n"
        f"  env_wrapper: {{agents.setpoint.EngineSpeedWrapper: {{low_rpm: 1100, high_rpm: 3000}}}}\n"
    )
    run = train(
        CYCLE, config=cfg, out=tmp_path / "run", timesteps=256, n_envs=2, eval_freq=10**9,
        eval_episodes=1, progress_bar=False, tensorboard=False, export=tmp_path / "m.zip",
    )  # fmt: skip
    expected = {"name": "engine_speed", "low_rpm": 1100, "high_rpm": 3000, "lookahead": False}
    assert yaml.safe_load((run / "config.yml").read_text())["action_map"] == expected
    params = gym.make(CYCLE).unwrapped.params
    agent = ModelAgent(tmp_path / "m.zip", params)
    assert agent.meta.action_map == expected and agent.action_map is not None
    assert agent.action_map.low / RPM == pytest.approx(1100.0)


def test_the_training_vec_env_steps_the_cars_with_the_composed_action():
    from agents.train import make_vec_env

    kwargs = {"cycle": "udds"}
    spec = DEFAULT_SPEC
    wrapped = make_vec_env(CYCLE, 3, kwargs, 7, action_map=spec)
    plain = make_vec_env(CYCLE, 3, kwargs, 7)
    obs, plain_obs = wrapped.reset(), plain.reset()
    amap = make_action_map(spec, gym.make(CYCLE, **kwargs).unwrapped.params)
    rng = np.random.default_rng(1)
    for _ in range(50):
        a = rng.uniform(-1, 1, (3, 2)).astype(np.float32)
        env_action = amap.compose(plain_obs, a)
        obs, *_ = wrapped.step(a)
        plain_obs, *_ = plain.step(env_action)
        assert np.array_equal(obs, plain_obs)
    assert not np.array_equal(env_action, a)


def test_the_shipped_cycle_model_through_the_wrapper_drives_the_episode_cvpst_evaluate_drives():
    """README's plain-SB3 use of ``es_cycle.zip`` (through the wrapper) against the runner."""
    from agents.load import make_agent
    from agents.model_meta import read_model_meta
    from agents.runner import run_episodes

    path = Path(__file__).resolve().parent.parent / "agents" / "models" / "es_cycle.zip"
    assert read_model_meta(path, "es").action_map == DEFAULT_SPEC  # recorded before lookahead: off
    kwargs = {"cycle": "udds", "window_s": 50.0}
    info = _plain_episode(path, kwargs, 0)
    summary = run_episodes(CYCLE, lambda p: make_agent("es", str(path), p), 1, 0, kwargs)[0].summary()
    assert summary["fuel_g"] == pytest.approx(info["fuel_g"], rel=1e-9) and info["fuel_g"] > 1.0


def test_a_non_finite_action_or_a_bad_recorded_value_is_refused():
    env = gym.make(CYCLE)
    obs, _ = env.reset(seed=0)
    amap = EngineSpeedAction(env.unwrapped.params)
    with pytest.raises(ValueError, match="non-finite observation or action"):
        amap.compose(obs[None], np.array([[np.nan, 0.0]]))  # at rest the kernel's output would be finite
    with pytest.raises(
        ValueError,
        match=r"action_map low_rpm must be a number > 0 \(rpm\) or null \(the default\), got low_rpm=True",
    ):
        make_action_map({"name": "engine_speed", "low_rpm": True}, env.unwrapped.params)


def test_the_shipped_es_config_gives_the_rate_action_back_with_env_wrapper_null():
    from agents.train import parse_hyperparams

    cfg = load_config(configs_dir() / "es.yml", CYCLE, "es")
    assert cfg["action_map"] == DEFAULT_SPEC
    rate = load_config(configs_dir() / "es.yml", CYCLE, "es", parse_hyperparams(["env_wrapper:null"], "es"))
    assert rate["action_map"] is None and {
        k: v for k, v in rate.items() if k not in ("env_wrapper", "action_map")
    } == {k: v for k, v in cfg.items() if k not in ("env_wrapper", "action_map")}
    # the recorded form (null for a default) reads back
    rec = parse_hyperparams(
        ["env_wrapper:{agents.setpoint.EngineSpeedWrapper: {low_rpm: null, high_rpm: 3000}}"], "es"
    )
    assert load_config(configs_dir() / "es.yml", CYCLE, "es", rec)["action_map"]["high_rpm"] == 3000


def test_the_shipped_ppo_scratch_config_documents_its_rate_action_recipe():
    """ppo_scratch.yml's Cycle section: engine-speed action, fuel 0.4/g, 4 M steps.

    Its comment's recipe gives back the rate-action section of before (registered reward, 1 M steps).
    """
    import re

    from agents.train import parse_hyperparams

    path = configs_dir() / "ppo_scratch.yml"
    cfg = load_config(path, CYCLE)
    assert cfg["action_map"] == DEFAULT_SPEC
    assert cfg["env_kwargs"]["reward"] == {"fuel": 0.4} and cfg["n_timesteps"] == 4e6
    text = path.read_text()
    hp = re.search(r'--hyperparams env_wrapper:null "(env_kwargs:\{[^"]+\})"', text)
    steps = re.search(r"--timesteps (\d+)\n", text)
    assert hp is not None and steps is not None, "the comment's recipe moved"
    old = load_config(
        path,
        CYCLE,
        "ppo",
        parse_hyperparams(["env_wrapper:null", hp.group(1), f"n_timesteps:{steps.group(1)}"]),
    )
    assert old["n_timesteps"] == 1e6
    assert old["action_map"] is None and "reward" not in old["env_kwargs"]
    assert old["env_kwargs"] == {"cycle": ["udds", "hwfet"], "window_s": 150.0, "random_offset": True}
    same = ("env_wrapper", "action_map", "env_kwargs", "n_timesteps")
    assert {k: v for k, v in old.items() if k not in same} == {k: v for k, v in cfg.items() if k not in same}


def test_one_end_against_the_others_default_is_checked_before_anything_is_written(tmp_path):
    hp = ["env_wrapper:{agents.setpoint.EngineSpeedWrapper: {low_rpm: 3500}}"]  # above 0.97 x the redline
    with pytest.raises(
        ValueError, match=r"EngineSpeedWrapper: .*low_rpm=3500, high_rpm=3395 \(an end not given"
    ):
        train(
            CYCLE, algo="es", out=tmp_path / "run", seed=1, timesteps=1000, hyperparams=hp, progress_bar=False
        )
    assert not (tmp_path / "run").exists()


def test_a_resume_goes_on_in_the_action_coordinates_it_was_trained_in(tmp_path):
    """A run on the rate action cannot be resumed in engine-speed coordinates (es.yml's section changed)."""
    tiny = ["pairs:2", "episodes:1", "policy_kwargs:{net_arch: [8]}"]
    run = train(
        CYCLE, algo="es", out=tmp_path / "rate", seed=1, timesteps=3_000, progress_bar=False,
        hyperparams=[*tiny, "env_wrapper:null"], checkpoint_freq=10**9, eval_freq=10**9, eval_episodes=1,
    )  # fmt: skip
    with pytest.raises(
        ValueError, match=r"was trained with action_map=None .* got action_map=\{'name': 'engine_speed'"
    ):
        train(CYCLE, algo="es", out=tmp_path / "on", seed=1, timesteps=9_000, progress_bar=False,
              hyperparams=tiny, resume=run / "final_model.zip", eval_episodes=1)  # fmt: skip
    assert not (tmp_path / "on").exists()


def test_lookahead_holds_a_constant_target_through_the_launch_and_the_upshift():
    # Without it the variator stays at its largest ratio until the engine is past the target, the
    # next step runs into the rev limiter (3,570 rpm), and the upshift at the first gear's stop
    # waits for 3 % more than the target; with it the engine stays within the in-step peak of it.
    ahead, lag = full_launch(3490.0, True), full_launch(3490.0, False)
    assert ahead["top_rpm"] <= 3490.0 + 10.0 and ahead["violations"] == 0 and ahead["time_s"] < 8.9
    assert lag["top_rpm"] >= 3560.0 and lag["violations"] > 10 and lag["time_s"] > ahead["time_s"] + 0.5
    # the end-of-run dump as a rule: the target to the floor for the last ~2.5 km/h gains ~0.1 s
    dumped = full_launch(3490.0, True, 97.5)
    assert dumped["violations"] == 0 and dumped["time_s"] < ahead["time_s"] - 0.05


@pytest.mark.parametrize("kmh", [20.0, 24.2, 26.1, 28.3])
def test_lookahead_holds_the_target_from_a_rolling_start(kmh):
    # A rolling start leaves the car coasting with the engine at 2,250 rpm; at full pedal the map
    # raises the ratio at its full rate while the engine's inertia takes power from the wheels. At
    # the observation's acceleration the speed at the end of the step came out low, the ratio high,
    # and the engine ran into the rev limiter (3,570 rpm) on these starts; at the acceleration the
    # car has with the engine held at the target it stays at the in-step peak of it.
    env = EngineSpeedWrapper(gym.make("cvpst_gym/Accel-v0"), high_rpm=3490.0, lookahead=True)
    _, info = env.reset(seed=0, options={"initial_speed_kmh": kmh})
    assert info["engine_speed_rpm"] < 2300.0
    top, violations = 0.0, 0
    for _ in range(20):
        _, _, term, trunc, info = env.step(np.array([1.0, 1.0], dtype=np.float32))
        top = max(top, float(info["engine_speed_max_rpm"]))
        violations += int(info["constraint_overspeed"] > 0)
        assert not (term or trunc)
    env.close()
    assert top <= 3490.0 + 10.0 and violations == 0
    assert info["engine_speed_rpm"] == pytest.approx(3490.0, abs=3.0)  # and it holds it (3,488-3,489 at 2 s)


def test_the_launch_table_refuses_a_dump_outside_the_action_range(capsys):
    from agents.setpoint import main

    with pytest.raises(SystemExit) as exc:
        main(["--dump-to", "2"])
    assert exc.value.code == 2 and "--dump-to must lie in [-1, 1] (an action), got --dump-to 2" in (
        capsys.readouterr().err
    )


def test_a_shallow_dump_ramp_gains_where_a_deep_dump_one_step_early_loses():
    # docs/results.md: the floor from 97.2 km/h (one step before 97.4) costs ~1 s; a ramp to 0 does not
    hold = full_launch(3490.0, True)["time_s"]
    assert full_launch(3490.0, True, 97.2)["time_s"] > hold + 0.5
    assert full_launch(3490.0, True, 97.0, 0.0, 3.0)["time_s"] < hold - 0.03


def test_lookahead_travels_with_the_record_and_an_old_record_reads_as_without_it(tmp_path):
    from agents.model_meta import read_model_meta, recorded_action_map
    from agents.setpoint import action_map_spec

    params = gym.make(CYCLE).unwrapped.params
    spec = action_map_spec({"lookahead": True, "high_rpm": 3490})
    assert make_action_map(spec, params).lookahead and make_action_map(spec, params).kwargs()["lookahead"]
    old = {"name": "engine_speed", "low_rpm": None, "high_rpm": None}
    assert not make_action_map(old, params).lookahead and recorded_action_map(old) == DEFAULT_SPEC
    assert action_map_spec({"lookahead": None}) == DEFAULT_SPEC
    # a shipped model recorded before the key existed compares equal to today's config (a --resume)
    path = Path(__file__).resolve().parent.parent / "agents" / "models" / "es_cycle.zip"
    assert read_model_meta(path, "es").action_map == DEFAULT_SPEC
    from agents.train import _check_resume_action_map

    _check_resume_action_map(path, load_config(configs_dir() / "es.yml", CYCLE, "es"))
    with pytest.raises(ValueError, match="was trained with action_map"):
        _check_resume_action_map(path, {"action_map": spec})
