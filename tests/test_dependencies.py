"""Dependencies by use: the physics and the envs never import the [rl] extra's torch."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

MODELS = Path(__file__).resolve().parent.parent / "agents" / "models"

ENV_USE = """
import sys
import gymnasium as gym
import cvpst_gym
env = gym.make("cvpst_gym/Accel-v0")
env.reset(seed=0)
env.step(env.action_space.sample())
venv = gym.make_vec("cvpst_gym/Cycle-v0", num_envs=2, vectorization_mode="vector_entry_point")
venv.reset(seed=0)
from cvpst_gym.cli import build_parser
build_parser()
print(",".join(m for m in ("torch", "stable_baselines3", "tensorboard") if m in sys.modules))
"""


def test_import_and_gym_make_do_not_import_torch():
    out = subprocess.run([sys.executable, "-c", ENV_USE], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""


def test_agents_without_the_rl_extra_fail_with_one_line_naming_it(tmp_path):
    hide = ("import sys; sys.modules['stable_baselines3'] = None; "
            "from cvpst_gym.cli import main; sys.exit(main())")  # fmt: skip
    argv = ["evaluate", "--env", "cvpst_gym/Accel-v0", "--agents", f"ppo:{MODELS / 'residual_ppo_accel.zip'}",
            "--no-progress", "--out", str(tmp_path / "ev")]  # fmt: skip
    proc = subprocess.run([sys.executable, "-c", hide, *argv], capture_output=True, text=True)
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines() == [
        "cvpst evaluate: error: needs the rl extra: pip install 'cvpst-gym[rl]' "
        "(module 'stable_baselines3' is missing)"
    ]
    assert not (tmp_path / "ev").exists()
