"""Symlog input features (:mod:`agents.features`) and ES policies that use them.

The NumPy features the population computes must be the saved policy's (a wrong column, scale or
sign would be off by O(0.1-1)); the symlog must be of the physical value; bad entry names are one
error naming them; a run with the features saves a model that ``cvpst evaluate`` loads and drives.
"""

from __future__ import annotations

import numpy as np
import pytest
import torch as th

from agents import es
from agents.features import SymlogFeatures, symlog_features, symlog_spec
from agents.train import train
from cvpst_gym import cli
from cvpst_gym.envs.params import make_params

ACCEL = "cvpst_gym/Accel-v0"
TINY = ["pairs:3", "episodes:1", "learning_rate:0.02"]


def _env():
    import gymnasium as gym

    import cvpst_gym  # noqa: F401

    return gym.make_vec(ACCEL, num_envs=1, vectorization_mode="vector_entry_point").unwrapped


def test_the_feature_is_the_symlog_of_the_gap_in_metres_per_second():
    env = _env()
    spec = symlog_spec(env.params, ["speed_gap"])
    names = [e.name for e in env.params.observation_table()]
    assert spec["columns"] == [names.index("speed_gap")]
    obs, _ = env.reset(seed=0)  # standstill, target 100 km/h: a gap of 27.78 m/s
    feats = es.policy_input(spec)(obs)
    assert feats.shape == (1, obs.shape[1] + 1)
    np.testing.assert_array_equal(feats[:, :-1], obs)
    assert feats[0, -1] == pytest.approx(np.log1p(100 / 3.6), rel=1e-5)  # float32 observation
    x = np.array([[-3.0], [0.0], [2.0]])  # odd in x, log1p of |x|
    np.testing.assert_allclose(symlog_features(x, [0], [1.0], [0.0])[:, 1], [-np.log(4), 0, np.log(3)])
    expected = [-np.log(6), np.log(2), np.log(6)]  # 2x + 1: -5, 1, 5
    np.testing.assert_allclose(symlog_features(x, [0], [2.0], [1.0])[:, 1], expected)


def test_the_numpy_features_and_forward_pass_are_the_saved_policys_action(tmp_path):
    env = _env()
    spec = symlog_spec(env.params, ["speed_gap", "acceleration"])
    obs_space, act_space = env.single_observation_space, env.single_action_space
    mlp = es.MLP((obs_space.shape[0] + 2, 16, 2))
    rng = np.random.default_rng(5)
    theta = rng.normal(size=mlp.size)
    policy = mlp.to_policy(theta, es.make_policy(obs_space, act_space, [16], spec))
    policy.save(str(tmp_path / "p.zip"))
    loaded = es.ES.load(tmp_path / "p.zip")
    assert isinstance(loaded.features_extractor, SymlogFeatures)
    obs = rng.uniform(-1, 1, size=(40, obs_space.shape[0])).astype(np.float32)
    ours = mlp.act(np.repeat(theta[None], 40, axis=0), es.policy_input(spec)(obs))
    theirs, _ = loaded.predict(obs, deterministic=True)
    np.testing.assert_allclose(ours, theirs, atol=1e-5)
    from agents.act import DeterministicActor  # cvpst evaluate's forward pass: the same bits

    np.testing.assert_array_equal(DeterministicActor(loaded)(obs), theirs)
    with th.no_grad():
        torch_feats = loaded.features_extractor(th.as_tensor(obs)).numpy()
    np.testing.assert_allclose(torch_feats, es.policy_input(spec)(obs), rtol=1e-5, atol=1e-6)


@pytest.mark.parametrize(
    ("names", "match"),
    [
        (["bogus"], r"'bogus' is not an observation entry; the entries are \['speed'"),
        (["speed_gap", "speed_gap"], "must name each entry once"),
        ([], "must be a non-empty list"),
    ],
)
def test_a_bad_entry_name_is_one_error_naming_it(names, match):
    with pytest.raises(ValueError, match=match):
        symlog_spec(make_params(task="accel"), names)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ("{net_arch: [8], symlog: speed_gap}", "policy_kwargs.symlog must be a non-empty list"),
        ("{net_arch: [8], symlog: [bogus]}", "'bogus' is not an observation entry"),
    ],
)
def test_bad_symlog_settings_stop_an_es_run_before_anything_is_written(kwargs, match, tmp_path):
    out = tmp_path / "run"
    with pytest.raises(ValueError, match=rf"section 'cvpst_gym/Accel-v0' with --hyperparams .*: .*{match}"):
        train(ACCEL, algo="es", out=out, timesteps=1000, hyperparams=[*TINY, f"policy_kwargs:{kwargs}"],
              progress_bar=False)  # fmt: skip
    assert not out.exists()


def test_an_es_run_with_symlog_inputs_saves_a_model_cvpst_evaluate_drives(tmp_path, capsys):
    run = train(
        ACCEL, algo="es", out=tmp_path / "run", seed=1, timesteps=3_000,
        hyperparams=[*TINY, "policy_kwargs:{net_arch: [8], symlog: [speed_gap]}"],
        checkpoint_freq=10**9, eval_freq=10**9, eval_episodes=1, progress_bar=False,
    )  # fmt: skip
    loaded = es.ES.load(run / "final_model.zip")
    assert isinstance(loaded.features_extractor, SymlogFeatures)
    assert loaded.mlp_extractor.policy_net[0].in_features == _env().single_observation_space.shape[0] + 1
    assert cli.main(["evaluate", "--env", ACCEL, "--agents", f"es:{run}", "--episodes", "1",
                     "--random-episodes", "0", "--no-plots", "--out", str(tmp_path / "ev")]) == 0  # fmt: skip
    assert "es (" in capsys.readouterr().out


def test_the_shipped_accel_model_reads_the_symlog_input_and_dumps_at_the_end():
    """``es_accel.zip`` (docs/results.md): its symlog input loaded with it, the end-of-run dump, ≥ 0.99."""
    from pathlib import Path

    from agents.load import make_agent
    from agents.optimize import reference as ref
    from agents.runner import run_episodes

    path = Path(__file__).resolve().parent.parent / "agents" / "models" / "es_accel.zip"
    assert isinstance(es.ES.load(path).features_extractor, SymlogFeatures)
    (rec,) = run_episodes(ACCEL, lambda p: make_agent("es", str(path), p), 1, 0)
    s, tr = rec.summary(), rec.trace()
    assert s["violation_steps"] == 0 and ref.fraction_of_optimum("accel", s) >= 0.99
    assert tr["engine_speed_rpm"][-1] < 2_000 < 3_400 < tr["engine_speed_rpm"][-5]  # the ratio dropped


def test_the_populations_return_is_the_saved_policys_on_the_nominal_episode(tmp_path):
    """End to end: the NumPy features and forward pass ES ranks against the saved policy's evaluation."""
    import gymnasium as gym

    cfg = {"env_kwargs": {}, "policy_kwargs": {"net_arch": [8], "symlog": ["speed_gap"]}}
    spec = es.features_spec(ACCEL, cfg)
    s = es.settings({**cfg, "episodes": 0, "nominal_episode": True})
    pop = es.Population(ACCEL, {}, 1, s, features=spec)
    mlp = es.MLP((es.input_size(pop.observation_space.shape[0], cfg), 8, 2))
    theta = np.random.default_rng(2).normal(size=mlp.size)
    theta[-2:] = [1.0, 1.0]  # output biases: full ratio rate and throttle, so the car gets going
    ours, _ = pop.returns(mlp, theta[None], [0])
    pop.close()
    policy = mlp.to_policy(theta, es.make_policy(pop.observation_space, pop.action_space, [8], spec))
    env = gym.make_vec(ACCEL, num_envs=1, vectorization_mode="vector_entry_point").unwrapped
    theirs = es._evaluate(policy, env, ACCEL, {}, 0)
    env.close()
    assert np.isfinite(ours[0]) and ours[0] == pytest.approx(theirs, rel=1e-6)
    other = es.Population(ACCEL, {}, 1, s, features={**spec, "columns": [0]})  # the speed's, not the gap's
    wrong, _ = other.returns(mlp, theta[None], [0])
    other.close()
    assert wrong[0] != pytest.approx(theirs, rel=1e-6)


def test_a_resume_must_read_the_same_symlog_inputs(tmp_path):
    hp = [*TINY, "policy_kwargs:{net_arch: [8], symlog: [speed_gap]}"]
    run = train(ACCEL, algo="es", out=tmp_path / "run", seed=1, timesteps=2_000, hyperparams=hp,
                checkpoint_freq=10**9, eval_freq=10**9, eval_episodes=1, progress_bar=False)  # fmt: skip
    model = run / "final_model.zip"

    def resume(symlog):
        kw = "{net_arch: [8]}" if symlog is None else f"{{net_arch: [8], symlog: [{symlog}]}}"
        return train(ACCEL, algo="es", out=tmp_path / "again", seed=1, timesteps=20_000, resume=model,
                     hyperparams=[*TINY, f"policy_kwargs:{kw}"], progress_bar=False)  # fmt: skip

    with pytest.raises(
        ValueError, match=r"trained with policy_kwargs.symlog=\['speed_gap'\]; .*symlog=\['acceleration'\]"
    ):
        resume("acceleration")
    with pytest.raises(
        ValueError, match=r"net_arch and symlog must give as many, got net_arch=\[8\], symlog=None"
    ):
        resume(None)
    assert not (tmp_path / "again").exists()
    assert (resume("speed_gap") / "final_model.zip").is_file()  # the same inputs resume
