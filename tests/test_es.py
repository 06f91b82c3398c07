"""Evolution strategies (``cvpst train --algo es``, :mod:`agents.es`): the policy, the update, a run.

The NumPy forward pass of the population must be the saved SB3 policy's deterministic action; the
update must climb (a sign or scale error would not); a run must write the SB3 run layout, evaluate
through ``cvpst evaluate`` and the curves, resume to the very numbers of an uninterrupted run, and
refuse what it cannot run with one error naming the option.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from agents import algos, es
from agents.load import ModelAgent
from agents.train import train
from cvpst_gym import cli

ECO = "cvpst_gym/EcoAccel-v0"
MODELS = Path(__file__).resolve().parent.parent / "agents" / "models"
TINY = ["pairs:3", "episodes:1", "policy_kwargs:{net_arch: [8]}", "learning_rate:0.02"]
"""A generation of 7 policies on two episodes, one hidden layer: a run of a few generations takes seconds."""


def _spaces():
    import gymnasium as gym

    import cvpst_gym  # noqa: F401

    env = gym.make_vec(ECO, num_envs=1, vectorization_mode="vector_entry_point").unwrapped
    return env.single_observation_space, env.single_action_space


def test_the_defaults_cover_every_es_key():
    assert set(es.DEFAULTS) == set(algos.ES_KEYS)
    assert algos.algo_class("es") is es.ES
    assert "es" in algos.ALGOS and algos.default_config("es").is_file()


def test_the_numpy_forward_pass_is_the_saved_policys_deterministic_action(tmp_path):
    obs_space, act_space = _spaces()
    mlp = es.MLP((obs_space.shape[0], 16, 8, 2))
    rng = np.random.default_rng(3)
    theta = rng.normal(size=mlp.size) * 1.5  # large weights: the clip at the box's ends is exercised
    policy = mlp.to_policy(theta, es.make_policy(obs_space, act_space, [16, 8]))
    policy.save(str(tmp_path / "p.zip"))
    loaded = es.ES.load(tmp_path / "p.zip")
    obs = rng.uniform(-1, 1, size=(50, obs_space.shape[0])).astype(np.float32)
    ours = mlp.act(np.repeat(theta[None], 50, axis=0), obs)
    theirs, _ = loaded.predict(obs, deterministic=True)
    assert np.abs(ours).max() == 1.0  # some actions sit on the box's end
    # torch computes in float32, NumPy in float64: a few float32 ulps of sums of up to ~30 (a wrong
    # layer, transpose or activation is off by O(0.1-1))
    np.testing.assert_allclose(ours, theirs, atol=1e-5)
    np.testing.assert_allclose(mlp.from_policy(loaded), theta, rtol=1e-6, atol=1e-7)  # float32 round trip


def test_centred_ranks_span_minus_half_to_half_in_order():
    r = es.centred_ranks(np.array([3.0, -1.0, 10.0, 0.5]))
    np.testing.assert_array_equal(r, np.array([2, 0, 3, 1]) / 3 - 0.5)


def test_the_noise_scale_is_constant_or_shrinks_geometrically_to_its_final_value():
    assert es.noise_scale(0.02, None, 0.7) == 0.02
    assert es.noise_scale(0.02, 0.002, 0.0) == 0.02
    assert es.noise_scale(0.02, 0.002, 1.0) == pytest.approx(0.002)
    assert es.noise_scale(0.02, 0.002, 0.5) == pytest.approx(np.sqrt(0.02 * 0.002))
    assert es.noise_scale(0.02, 0.002, 1.5) == pytest.approx(0.002)  # a resumed run past its end


def test_the_update_climbs_a_concave_function():
    """:func:`agents.es.es_gradient` and Adam, as `train_es` runs them, on f(θ) = −|θ − c|²."""
    rng = np.random.default_rng(0)
    c = rng.normal(size=20)
    opt = es.Optimizer.start(np.zeros(20), rng)
    pairs, sigma = 16, 0.05
    for _ in range(400):
        eps = opt.rng.standard_normal((pairs, 20))
        thetas = np.concatenate([opt.theta + sigma * eps, opt.theta - sigma * eps])
        opt.step(es.es_gradient(-((thetas - c) ** 2).sum(axis=1), eps, sigma), 0.02)
    assert np.abs(opt.theta - c).max() < 0.1  # from |c| ~ 1: a wrong sign would run away


def test_ties_get_their_mean_rank_and_a_tied_population_does_not_move():
    np.testing.assert_array_equal(
        es.centred_ranks(np.array([1.0, 5.0, 1.0, 0.0])), np.array([1.5, 3, 1.5, 0]) / 3 - 0.5
    )
    eps = np.random.default_rng(1).standard_normal((4, 6))
    np.testing.assert_array_equal(es.es_gradient(np.full(8, -2.5), eps, 0.1), np.zeros(6))


def test_a_rollout_returns_each_cars_episode_return_as_a_scalar_env_gives_it():
    """Car i of :func:`agents.es._rollout` against ``gym.make`` stepped by hand with policy i, seed i."""
    import gymnasium as gym

    import cvpst_gym  # noqa: F401

    kw = {"randomize": {"payload_kg": [0, 100], "initial_speed_kmh": [0, 30]}}
    venv = gym.make_vec(ECO, num_envs=3, vectorization_mode="vector_entry_point", **kw).unwrapped
    mlp = es.MLP((venv.single_observation_space.shape[0], 32, 32, 2))
    rng = np.random.default_rng(4)
    shipped = mlp.from_policy(es.ES.load(MODELS / "es_ecoaccel.zip"))
    # the shipped policy reaches 100 km/h (cars 0 and 1, at different steps); a fresh one does not
    # in the 15 s budget (car 2): the steps after an episode's end must not count
    thetas = np.stack([shipped, shipped, mlp.init(rng)])
    seeds = [3, 11, 12]
    returns, steps = es._rollout(venv, lambda obs: mlp.act(thetas, obs), seeds)
    total, lengths = 0, []
    for i in range(3):
        env = gym.make(ECO, **kw)
        obs, _ = env.reset(seed=seeds[i])
        ret, done, length = 0.0, False, 0
        while not done:
            obs, r, term, trunc, _ = env.step(mlp.act(thetas[i : i + 1], obs[None])[0])
            ret += r
            length += 1
            done = term or trunc
        total += length
        assert returns[i] == pytest.approx(ret, rel=1e-12, abs=1e-12)
        lengths.append(length)
    assert lengths[0] != lengths[1] and lengths[2] == 150 and max(lengths[:2]) < 150
    assert steps == total  # the steps after a car's episode ended are not counted


def _train(out, timesteps, *extra, resume=None):
    return train(
        ECO, algo="es", out=out, seed=2, timesteps=timesteps, hyperparams=[*TINY, *extra], resume=resume,
        checkpoint_freq=3_000, eval_freq=3_000, eval_episodes=1, progress_bar=False,
    )  # fmt: skip


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    return _train(tmp_path_factory.mktemp("es") / "run", 8_000)


def test_a_run_writes_the_sb3_layout_and_its_models_evaluate(run, capsys):
    cfg = yaml.safe_load((run / "config.yml").read_text())
    assert cfg["algo"] == "es" and cfg["pairs"] == 3 and cfg["normalize"] is False
    assert cfg["timesteps_done"] >= 8_000
    checkpoints = sorted((run / "checkpoints").glob("es_*_steps.zip"))
    assert len(checkpoints) >= 2 and all(es.es_state_path(c).is_file() for c in checkpoints)
    assert not [p for p in run.rglob(".*") if p.is_file()]  # no temporaries left
    rows = (run / "progress.csv").read_text().splitlines()
    assert rows[0].split(",") == list(es.PROGRESS_COLUMNS) and len(rows) > 3
    assert all(np.isfinite(float(x)) for row in rows[1:] for x in row.split(",")[:6])
    agent = ModelAgent(run / "final_model.zip", _params(), algo="es")
    assert agent.meta.algo == "es" and agent.meta.obs_normalization is None
    assert cli.main(["evaluate", "--env", ECO, "--agents", f"es:{run}", "--episodes", "1",
                     "--random-episodes", "0", "--out", str(run.parent / "ev")]) == 0  # fmt: skip
    assert "es (" in capsys.readouterr().out


def _params():
    from cvpst_gym.envs.params import make_params

    return make_params(task="eco_accel")


def test_curves_read_the_es_checkpoints(run):
    from agents.curves import checkpoints, run_curve

    assert [p.name.split("_")[0] for _, p in checkpoints(run)] == ["es"] * len(checkpoints(run))
    curve = run_curve(run, ECO)
    assert len(curve["checkpoints"]) == len(checkpoints(run))
    assert all(np.isfinite(c["fuel_g"]) for c in curve["checkpoints"])


def test_a_resumed_run_ends_where_an_uninterrupted_one_does(tmp_path):
    whole = _train(tmp_path / "whole", 9_000)
    part = _train(tmp_path / "part", 4_000)
    resumed = _train(tmp_path / "part", 9_000, resume=part / "final_model.zip")
    a = es.Optimizer.load(whole / "final_state.npz")
    b = es.Optimizer.load(resumed / "final_state.npz")
    assert a.generation == b.generation and a.timesteps == b.timesteps
    np.testing.assert_array_equal(a.theta, b.theta)
    np.testing.assert_array_equal(a.v, b.v)
    saved = [es.ES.load(r / "final_model.zip").state_dict() for r in (whole, resumed)]
    assert all(np.array_equal(saved[0][k].numpy(), saved[1][k].numpy()) for k in saved[0])  # value head too


def test_a_run_interrupted_inside_a_generation_resumes_to_the_uninterrupted_numbers(tmp_path, monkeypatch):
    whole = _train(tmp_path / "whole", 9_000)
    returns, calls = es.Population.returns, []

    def interrupted(self, *args):
        calls.append(1)
        if len(calls) == 3:  # inside the third generation's rollout
            raise KeyboardInterrupt
        return returns(self, *args)

    monkeypatch.setattr(es.Population, "returns", interrupted)
    with pytest.raises(KeyboardInterrupt, match="interrupted_model.zip"):
        _train(tmp_path / "part", 9_000)
    monkeypatch.setattr(es.Population, "returns", returns)
    part = tmp_path / "part"
    assert es.Optimizer.load(part / "interrupted_state.npz").generation == 2
    resumed = _train(part, 9_000, resume=part / "interrupted_model.zip")
    a, b = es.Optimizer.load(whole / "final_state.npz"), es.Optimizer.load(resumed / "final_state.npz")
    assert a.generation == b.generation and a.timesteps == b.timesteps and a.best == b.best
    np.testing.assert_array_equal(a.theta, b.theta)
    rows = (part / "progress.csv").read_text().splitlines()
    assert [r.split(",")[0] for r in rows[1:]] == [str(g) for g in range(1, a.generation + 1)]


def test_a_running_es_run_keeps_its_progress_on_disk(tmp_path, monkeypatch):
    """Between checkpoints, ``progress.csv`` already holds every committed generation (as SB3's does)."""
    monkeypatch.setattr(es, "PROGRESS_EVERY_S", 0.0)
    gradient, seen = es.es_gradient, []

    def watched(*args):
        path = tmp_path / "run" / "progress.csv"
        rows = path.read_text().splitlines()[1:] if path.is_file() else []
        seen.append([r.split(",")[0] for r in rows])
        return gradient(*args)

    monkeypatch.setattr(es, "es_gradient", watched)
    train(ECO, algo="es", out=tmp_path / "run", seed=2, timesteps=6_000, hyperparams=TINY,
          checkpoint_freq=10**9, eval_freq=10**9, eval_episodes=1, progress_bar=False)  # fmt: skip
    assert len(seen) >= 3 and seen == [[str(g) for g in range(1, k + 1)] for k in range(len(seen))]


@pytest.mark.parametrize(
    ("extra", "kwargs", "match"),
    [
        (["pairs:0"], {}, "pairs must be an integer >= 1"),
        (["sigma:-1"], {}, "sigma must be"),
        (["sigma_final:0"], {}, "sigma_final must be"),
        (
            ["sigma_final:0.5"],
            {},
            r"with --hyperparams pairs:3 .* sigma_final:0.5: sigma_final must be <= sigma",
        ),
        (["normalize:true"], {}, "normalize must be false for es"),
        (["policy:CnnPolicy"], {}, "es trains an MlpPolicy"),
        (["policy_kwargs:{net_arch: [0]}"], {}, "net_arch must be a list of integers >= 1"),
        (["policy_kwargs:{net_arch: [8], log_std_init: 0}"], {}, "may only set net_arch"),
        (["episodes:0", "nominal_episode:false"], {}, "needs an episode per generation"),
        (["nominal_episode:2"], {}, "nominal_episode must be true or false"),
        (["env_kwargs:{bogus: 1}"], {}, "env_kwargs must be keywords of"),
        ([], {"n_envs": 4}, "--n-envs does not apply to --algo es"),
        (["n_envs:4"], {}, "^--hyperparams: n_envs does not apply to algo es"),
        (["callback:agents.callbacks.PhysicsMetricsCallback"], {}, "^--hyperparams: callback does not apply"),
        (["n_steps:64"], {}, "'n_steps' is not a key of a es config section"),
    ],
)
def test_bad_es_input_is_one_error_naming_it_and_nothing_is_written(extra, kwargs, match, tmp_path):
    out = tmp_path / "run"
    with pytest.raises(ValueError, match=match):
        train(
            ECO, algo="es", out=out, timesteps=1000, hyperparams=[*TINY, *extra], progress_bar=False, **kwargs
        )
    assert not out.exists()


def test_resume_needs_the_state_beside_the_model_and_the_same_net_arch(run, tmp_path):
    model = tmp_path / "m.zip"
    model.write_bytes((run / "final_model.zip").read_bytes())
    out = tmp_path / "o"
    cases = [
        (model, TINY, 10**6, "m_state.npz is missing"),
        (run / "final_model.zip", TINY, 10, "must exceed the"),
        (
            run / "final_model.zip",
            [*TINY, "policy_kwargs:{net_arch: [16]}"],
            10**6,
            r"net_arch and symlog must give as many, got net_arch=\[16\], symlog=None",
        ),
    ]
    for resume, hyper, steps, match in cases:
        with pytest.raises(ValueError, match=match):
            train(
                ECO, algo="es", out=out, timesteps=steps, hyperparams=hyper, resume=resume, progress_bar=False
            )
        assert not out.exists()
    (tmp_path / "m_state.npz").write_bytes(b"not a zip")
    with pytest.raises(ValueError, match="cannot be read"):
        train(ECO, algo="es", out=out, timesteps=10**6, hyperparams=TINY, resume=model, progress_bar=False)


def test_resume_refuses_a_model_beside_another_models_state(run, tmp_path):
    """A kill between the two saves of best_model.zip leaves the new model beside the old state."""
    first, second = sorted(
        (run / "checkpoints").glob("es_*_steps.zip"), key=lambda p: int(p.stem.split("_")[1])
    )[:2]
    model = tmp_path / "best_model.zip"
    model.write_bytes(second.read_bytes())
    (tmp_path / "best_state.npz").write_bytes(es.es_state_path(first).read_bytes())
    out = tmp_path / "o"
    with pytest.raises(ValueError, match="holds other parameters than the model"):
        train(ECO, algo="es", out=out, timesteps=10**6, hyperparams=TINY, resume=model, progress_bar=False)
    assert not out.exists()
    (tmp_path / "best_state.npz").write_bytes(es.es_state_path(second).read_bytes())  # the matching state
    run_dir = train(
        ECO, algo="es", out=out, timesteps=12_000, hyperparams=TINY, resume=model, progress_bar=False
    )
    assert (run_dir / "final_model.zip").is_file()
    wider = train(ECO, algo="es", out=tmp_path / "w", timesteps=1_000, progress_bar=False,
                  hyperparams=[*TINY, "policy_kwargs:{net_arch: [16]}"])  # fmt: skip
    model.write_bytes((wider / "final_model.zip").read_bytes())  # beside the [8] run's state
    with pytest.raises(ValueError, match=r"has \d+ parameters and its state best_state.npz \d+"):
        train(ECO, algo="es", out=tmp_path / "o3", timesteps=10**6, hyperparams=TINY, resume=model,
              progress_bar=False)  # fmt: skip
    model.write_bytes(b"not a zip")
    with pytest.raises(ValueError, match="cannot be loaded as an es model"):
        train(ECO, algo="es", out=tmp_path / "o2", timesteps=10**6, hyperparams=TINY, resume=model,
              progress_bar=False)  # fmt: skip
    assert not (tmp_path / "o2").exists()


def test_a_training_sweep_refuses_n_envs_for_es(tmp_path):
    from agents.sweep.config import load_sweep

    path = tmp_path / "s.yml"
    path.write_text(
        "kind: train\nenv: cvpst_gym/EcoAccel-v0\nseeds: [1]\ntimesteps: 1000\nn_envs: 4\nalgos: {es: {}}\n"
    )
    with pytest.raises(ValueError, match="n_envs does not apply to algos.es"):
        load_sweep(path)


def test_the_shipped_model_drives_the_same_episode_through_plain_sb3_and_cvpst_evaluate():
    """README's plain-SB3 use of ``es_ecoaccel.zip`` against the runner ``cvpst evaluate`` uses."""
    import gymnasium as gym
    from stable_baselines3.common.policies import ActorCriticPolicy

    from agents.load import make_agent
    from agents.model_meta import read_model_meta
    from agents.runner import run_episodes

    path = MODELS / "es_ecoaccel.zip"
    assert read_model_meta(path, "es").algo == "es"
    policy = ActorCriticPolicy.load(str(path))
    env = gym.make(ECO)
    obs, _ = env.reset(seed=0)
    done = False
    while not done:
        action, _ = policy.predict(obs, deterministic=True)
        obs, _, term, trunc, info = env.step(action)
        done = term or trunc
    summary = run_episodes(ECO, lambda p: make_agent("es", str(path), p), 1, 0)[0].summary()
    assert info["target_reached"] == 1.0 and summary["success"] == 1.0
    assert summary["fuel_g"] == pytest.approx(info["fuel_g"], rel=1e-9)
    assert summary["time_to_target_s"] == pytest.approx(info["target_time_s"], rel=1e-9)


@pytest.mark.parametrize("line", ["n_envs: 8", "callback: agents.callbacks.PhysicsMetricsCallback"])
def test_a_config_section_with_a_key_es_does_not_use_is_refused_naming_the_file(line, tmp_path):
    cfg = tmp_path / "es.yml"
    cfg.write_text(f"{ECO}:\n  n_timesteps: 1000\n  {line}\n")
    out = tmp_path / "run"
    key = line.split(":")[0]
    with pytest.raises(ValueError, match=f"^{cfg}: section '{ECO}': {key} does not apply to algo es"):
        train(ECO, algo="es", config=cfg, out=out, timesteps=1000, hyperparams=TINY, progress_bar=False)
    assert not out.exists()


def test_an_es_run_records_no_n_envs(run):
    assert "n_envs" not in yaml.safe_load((run / "config.yml").read_text())


def test_a_key_es_does_not_use_in_the_default_section_is_blamed_on_that_section(tmp_path):
    cfg = tmp_path / "es.yml"
    cfg.write_text(f"default:\n  n_envs: 8\n{ECO}:\n  n_timesteps: 1000\n")
    with pytest.raises(ValueError, match=f"^{cfg}: section 'default': n_envs does not apply to algo es"):
        train(ECO, algo="es", config=cfg, out=tmp_path / "run", timesteps=1000, hyperparams=TINY,
              progress_bar=False)  # fmt: skip
    assert not (tmp_path / "run").exists()


def test_a_sweep_draw_with_a_symlog_entry_the_observation_lacks_is_refused_at_load(tmp_path):
    """The merged section a trial would train is checked on the env when the sweep is read."""
    from agents.sweep.config import load_sweep

    path = tmp_path / "s.yml"
    body = "kind: train\nenv: cvpst_gym/Accel-v0\nseeds: [1]\ntimesteps: 1000\nalgos: {es: {}}\n"
    search = "search: {es: {policy_kwargs: {choice: [{net_arch: [8], symlog: [%s]}]}}}\n"
    path.write_text(body + search % "speed_gap")
    assert len(load_sweep(path).trials) == 1  # a name the observation has loads
    path.write_text(body + search % "warp")
    with pytest.raises(ValueError, match=r"search\.es \(draw 0\): policy_kwargs\.symlog: 'warp' is not"):
        load_sweep(path)


def test_a_training_sweep_loads_a_config_with_only_a_default_section(tmp_path):
    """A trial writes its hyperparameters over ``default:`` when the file has no env section; load agrees."""
    from agents.sweep.config import load_sweep

    cfg = tmp_path / "ppo_default_only.yml"
    cfg.write_text("default:\n  learning_rate: 1.0e-4\n  n_steps: 64\n  batch_size: 64\n")
    path = tmp_path / "s.yml"
    path.write_text(
        "kind: train\nenv: cvpst_gym/Accel-v0\nseeds: [1]\ntimesteps: 1000\n"
        f"algos: {{ppo: {{config: {cfg}}}}}\nsearch: {{ppo: {{gamma: {{uniform: [0.9, 0.99]}}}}}}\n"
    )
    assert len(load_sweep(path).trials) == 1
