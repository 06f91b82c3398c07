"""Training's saves: a Ctrl-C waits for a save to finish, and a failed save keeps the old file."""

from __future__ import annotations

import signal
import sys

import numpy as np
import pytest

from agents.saving import atomic_saving, model_path, publish, save_atomically
from cvpst_gym import atomic

pytestmark = pytest.mark.skipif(sys.platform == "win32", reason="signal.raise_signal(SIGINT) is POSIX")


@pytest.fixture(autouse=True)
def _python_sigint():
    """Python's own SIGINT handler (a suite started with SIGINT ignored would not raise)."""
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, previous)


def test_uninterrupted_delivers_a_ctrl_c_after_the_block_and_restores_the_handler():
    steps = []
    with pytest.raises(KeyboardInterrupt):
        with atomic.uninterrupted():
            signal.raise_signal(signal.SIGINT)
            steps.append("after the signal")  # the block goes on
    assert steps == ["after the signal"]
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
    with atomic.uninterrupted():  # no signal, nothing raised
        steps.append("quiet")
    with pytest.raises(KeyboardInterrupt):  # the handler is Python's again
        signal.raise_signal(signal.SIGINT)


def test_a_second_ctrl_c_inside_the_block_interrupts_at_once():
    steps = []
    with pytest.raises(KeyboardInterrupt):
        with atomic.uninterrupted():
            signal.raise_signal(signal.SIGINT)
            steps.append("after the first")
            signal.raise_signal(signal.SIGINT)
            steps.append("after the second")
    assert steps == ["after the first"]
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


def test_a_second_ctrl_c_that_a_c_writer_turns_into_another_error_leaves_as_keyboard_interrupt():
    with pytest.raises(KeyboardInterrupt) as caught:
        with atomic.uninterrupted():
            signal.raise_signal(signal.SIGINT)
            try:
                signal.raise_signal(signal.SIGINT)
            except KeyboardInterrupt:
                raise RuntimeError("[enforce fail at inline_container.cc:672] unexpected pos") from None
    assert isinstance(caught.value.__cause__, RuntimeError)


def test_an_ignored_sigint_stays_ignored():
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    with atomic.uninterrupted():
        signal.raise_signal(signal.SIGINT)
        signal.raise_signal(signal.SIGINT)
    assert signal.getsignal(signal.SIGINT) == signal.SIG_IGN


def test_nested_blocks_deliver_once_at_the_outer_end():
    steps = []
    with pytest.raises(KeyboardInterrupt):
        with atomic.uninterrupted():
            with atomic.uninterrupted():
                signal.raise_signal(signal.SIGINT)
            steps.append("between")  # the inner block handed it to the outer one
    assert steps == ["between"]


def test_a_handler_not_installed_from_python_is_left_alone(monkeypatch):
    monkeypatch.setattr(signal, "getsignal", lambda signum: None)  # as for a handler set in C
    with pytest.raises(KeyboardInterrupt):  # the block runs as it is: Python's handler raises inside
        with atomic.uninterrupted():
            signal.raise_signal(signal.SIGINT)
            pytest.fail("the signal should have interrupted the block")


def test_a_ctrl_c_inside_a_save_finishes_the_file_then_interrupts(tmp_path):
    path = tmp_path / "model.bin"

    def save(tmp):
        with open(tmp, "wb") as fh:
            fh.write(b"first half,")
            signal.raise_signal(signal.SIGINT)
            fh.write(b"second half")

    with pytest.raises(KeyboardInterrupt):
        save_atomically(save, path)
    assert path.read_bytes() == b"first half,second half"
    assert [p.name for p in tmp_path.iterdir()] == ["model.bin"]


def test_a_failing_save_keeps_the_old_file_and_no_temporary(tmp_path):
    path = tmp_path / "model.bin"
    path.write_bytes(b"old")

    def save(tmp):
        with open(tmp, "wb") as fh:
            fh.write(b"half")
        raise OSError("disk full")

    with pytest.raises(OSError, match="disk full"):
        save_atomically(save, path)
    assert path.read_bytes() == b"old"
    assert [p.name for p in tmp_path.iterdir()] == ["model.bin"]


def test_an_atomic_sb3_model_saves_where_sb3_would_and_a_ctrl_c_in_torchs_writer_waits(tmp_path, monkeypatch):
    import stable_baselines3
    from stable_baselines3.common import save_util

    cls = atomic_saving(stable_baselines3.PPO)
    model = cls("MlpPolicy", "Pendulum-v1", n_steps=64, batch_size=64, device="cpu", seed=0)
    assert isinstance(model, stable_baselines3.PPO) and model_path(tmp_path / "best") == tmp_path / "best.zip"
    model.save(tmp_path / "best")  # SB3 appends .zip to a path without a suffix
    before = (tmp_path / "best.zip").read_bytes()

    torch_save = save_util.th.save
    calls = []

    def interrupted_save(obj, f, *args, **kwargs):
        calls.append(1)
        if len(calls) == 1:  # the signal arrives while the zip writer has a member open
            signal.raise_signal(signal.SIGINT)
        return torch_save(obj, f, *args, **kwargs)

    monkeypatch.setattr(save_util.th, "save", interrupted_save)
    with pytest.raises(KeyboardInterrupt):
        model.save(str(tmp_path / "best"))
    monkeypatch.setattr(save_util.th, "save", torch_save)
    assert len(calls) > 1  # the save went on after the signal
    assert sorted(p.name for p in tmp_path.iterdir()) == ["best.zip"]
    loaded = stable_baselines3.PPO.load(tmp_path / "best.zip", device="cpu")
    for a, b in zip(loaded.policy.parameters(), model.policy.parameters(), strict=True):
        np.testing.assert_array_equal(a.detach().numpy(), b.detach().numpy())
    assert len((tmp_path / "best.zip").read_bytes()) == len(before)


def test_the_evaluation_log_is_published_only_when_it_holds_every_evaluation(tmp_path):
    import gymnasium as gym
    from stable_baselines3.common.vec_env import DummyVecEnv

    from agents.callbacks import ResumableEvalCallback

    callback = ResumableEvalCallback(DummyVecEnv([lambda: gym.make("Pendulum-v1")]), log_path=str(tmp_path))
    callback.evaluations_timesteps = [1024, 2048]
    callback.evaluations_results = [[-5.0, -6.0], [-4.0, -3.0]]
    callback.evaluations_length = [[150, 150], [150, 149]]
    logs = {
        "timesteps": [1024, 2048],
        "results": [[-5.0, -6.0], [-4.0, -3.0]],
        "ep_lengths": [[150, 150], [150, 149]],
    }
    path, partial = tmp_path / "evaluations.npz", tmp_path / ".evaluations.partial.npz"
    np.savez(path, timesteps=[1024], results=[[-5.0, -6.0]], ep_lengths=[[150, 150]])
    old = path.read_bytes()
    np.savez(partial, **logs)
    whole = partial.read_bytes()

    def rejected(**arrays):
        np.savez(partial, **arrays)
        assert not publish(partial, path, callback._complete)
        assert not partial.exists() and path.read_bytes() == old

    for stale in (whole[: len(whole) // 2], b""):  # a write stopped half-way, or before it began
        partial.write_bytes(stale)
        assert not publish(partial, path, callback._complete)
        assert not partial.exists() and path.read_bytes() == old
    # a Ctrl-C inside np.savez: numpy closes the zip, so it reads, without the later arrays
    rejected(timesteps=logs["timesteps"], results=logs["results"])
    rejected(timesteps=[1024], results=[[-5.0, -6.0]], ep_lengths=[[150, 150]])  # short of the latest
    rejected(**{**logs, "results": [[-5.0, -6.0], [-4.0, 0.0]]})  # not what was evaluated
    partial.write_bytes(whole)
    assert publish(partial, path, callback._complete)
    assert path.read_bytes() == whole and not partial.exists()


def _normalized_ppo(tmp_path):
    import gymnasium as gym
    import stable_baselines3
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    env = VecNormalize(DummyVecEnv([lambda: gym.make("Pendulum-v1")]))
    return atomic_saving(stable_baselines3.PPO)(
        "MlpPolicy", env, n_steps=64, batch_size=64, device="cpu", seed=0
    )


def _sigint_in_the_first_torch_save(monkeypatch):
    from stable_baselines3.common import save_util

    torch_save, calls = save_util.th.save, []

    def interrupted_save(obj, f, *args, **kwargs):
        calls.append(1)
        if len(calls) == 1:
            signal.raise_signal(signal.SIGINT)
        return torch_save(obj, f, *args, **kwargs)

    monkeypatch.setattr(save_util.th, "save", interrupted_save)


def test_a_ctrl_c_in_a_checkpoints_model_save_still_saves_its_statistics(tmp_path, monkeypatch):
    from agents.callbacks import AtomicCheckpointCallback
    from agents.train import _vecnormalize_for

    model = _normalized_ppo(tmp_path)
    callback = AtomicCheckpointCallback(
        save_freq=64, save_path=str(tmp_path), name_prefix="ppo", save_vecnormalize=True
    )
    _sigint_in_the_first_torch_save(monkeypatch)
    with pytest.raises(KeyboardInterrupt):
        model.learn(128, callback=callback)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ppo_64_steps.zip", "ppo_vecnormalize_64_steps.pkl"]
    assert _vecnormalize_for(tmp_path / "ppo_64_steps.zip") == tmp_path / "ppo_vecnormalize_64_steps.pkl"


def test_a_ctrl_c_in_the_best_models_save_still_saves_its_statistics(tmp_path, monkeypatch):
    from agents.callbacks import SaveBestCallback

    model = _normalized_ppo(tmp_path)
    callback = SaveBestCallback(tmp_path)
    callback.init_callback(model)
    _sigint_in_the_first_torch_save(monkeypatch)
    with pytest.raises(KeyboardInterrupt):
        callback.on_step()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["best_model.zip", "best_vecnormalize.pkl"]


def test_a_new_best_model_is_saved_only_after_its_evaluation_is_in_the_log(tmp_path, monkeypatch):
    import gymnasium as gym
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    import agents.callbacks as callbacks

    model = _normalized_ppo(tmp_path)
    best = callbacks.SaveBestCallback(tmp_path)
    eval_env = VecNormalize(DummyVecEnv([lambda: gym.make("Pendulum-v1")]), training=False)
    evaluation = callbacks.ResumableEvalCallback(
        eval_env, log_path=str(tmp_path / "eval"), callback_on_new_best=best
    )
    evaluation.init_callback(model)
    evaluation.evaluations_timesteps, evaluation.evaluations_results = [64], [[-1.0]]
    evaluation.evaluations_length = [[200]]
    np.savez(
        f"{evaluation.log_path}.npz", timesteps=[64], results=[[-1.0]], ep_lengths=[[200]]
    )  # as SB3 does

    def killed(*args, **kwargs):
        raise SystemExit("killed while saving the new best model")

    monkeypatch.setattr(callbacks, "save_with_statistics", killed)
    with pytest.raises(SystemExit):
        best.on_step()
    with np.load(tmp_path / "eval" / "evaluations.npz") as log:  # the log already holds that evaluation
        assert list(log["timesteps"]) == [64]
