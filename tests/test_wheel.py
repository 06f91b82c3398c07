"""The package as pip installs it: a wheel, not the source tree, trains with its shipped config.

The wheel is built from a copy of the sources (the build writes ``build/`` and ``*.egg-info``) and
installed into a fresh venv without its dependencies; those come from this interpreter's
site-packages through a ``.pth`` line, which adds the folder but runs none of its ``.pth`` files,
so the editable install of this checkout stays out. ``cvpst train`` then runs in an empty working
directory for one rollout of the default config. Offline: pip uses neither an index nor build
isolation. Marked slow (~40-55 s on 2 shared cores, most of it the Numba kernels compiling for the
new install); ``.ci/run`` runs it after the suite.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import sysconfig
import venv
import zipfile
from pathlib import Path

import pytest
import yaml

from agents.train import DEFAULT_CONFIG, load_config

ROOT = Path(__file__).resolve().parent.parent
ENV_ID = "cvpst_gym/Accel-v0"
PRINT_SITE = "import sysconfig; print(sysconfig.get_paths()['purelib'])"
PRINT_ORIGIN = (
    "import json, sys, agents, cvpst_gym; print(json.dumps([cvpst_gym.__file__, agents.__file__, sys.path]))"
)


def _run(cmd: list[str | Path], **kwargs) -> subprocess.CompletedProcess:
    proc = subprocess.run([str(c) for c in cmd], capture_output=True, text=True, **kwargs)
    assert proc.returncode == 0, f"{cmd} exited {proc.returncode}\n{proc.stdout}\n{proc.stderr}"
    return proc


def _wheel(tmp: Path) -> Path:
    src = tmp / "src"
    src.mkdir()
    for name in ("pyproject.toml", "README.md"):
        shutil.copy2(ROOT / name, src / name)
    junk = shutil.ignore_patterns("__pycache__", "*.pyc", "*.egg-info", "build")
    for package in ("cvpst_gym", "agents"):  # pyproject's packages.find include
        shutil.copytree(ROOT / package, src / package, ignore=junk)
    pip = [sys.executable, "-m", "pip", "--disable-pip-version-check"]
    _run([*pip, "wheel", "--no-deps", "--no-build-isolation", "--no-index", "-q", "-w", tmp / "dist", src])
    (wheel,) = (tmp / "dist").glob("cvpst_gym-*.whl")
    return wheel


def _venv(tmp: Path, wheel: Path) -> Path:
    root = tmp / "venv"
    venv.create(root, with_pip=False)  # this interpreter's pip installs into it (pip --python)
    python = root / "bin" / "python"
    _run([sys.executable, "-m", "pip", "--python", python, "--disable-pip-version-check", "install",
          "--no-deps", "--no-index", "-q", wheel])  # fmt: skip
    site = Path(_run([python, "-c", PRINT_SITE]).stdout.strip())
    deps = {sysconfig.get_paths()["purelib"], sysconfig.get_paths()["platlib"]}
    (site / "_cvpst_test_deps.pth").write_text("".join(f"{d}\n" for d in sorted(deps)))
    return root


@pytest.mark.slow
def test_wheel_install_trains_one_rollout_with_the_shipped_config(tmp_path):
    wheel = _wheel(tmp_path)
    with zipfile.ZipFile(wheel) as zf:
        shipped = sorted(Path(n).name for n in zf.namelist() if n.startswith("cvpst_gym/configs/"))
    assert shipped == sorted(p.name for p in (ROOT / "cvpst_gym" / "configs").glob("*.yml"))
    root = _venv(tmp_path, wheel)
    cwd = tmp_path / "cwd"  # empty: no configs/ or sources to fall back on
    cwd.mkdir()
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME")}
    env["PYTHONNOUSERSITE"] = "1"

    origin = _run([root / "bin" / "python", "-c", PRINT_ORIGIN], cwd=cwd, env=env)
    cvpst_file, agents_file, path = json.loads(origin.stdout)
    assert Path(cvpst_file).is_relative_to(root) and Path(agents_file).is_relative_to(root)
    assert str(ROOT) not in path

    cfg = load_config(DEFAULT_CONFIG, ENV_ID)
    rollout = cfg["n_steps"] * cfg["n_envs"]
    _run([root / "bin" / "cvpst", "train", "--env", ENV_ID, "--timesteps", str(rollout), "--no-progress"],
         cwd=cwd, env=env)  # fmt: skip
    run = cwd / "runs" / "Accel-v0-seed0"
    for name in ("final_model.zip", "best_model.zip"):
        assert zipfile.is_zipfile(run / name), name
    resolved = yaml.safe_load((run / "config.yml").read_text())
    assert Path(resolved["config_file"]).is_relative_to(root)  # read from the installed package
    assert Path(resolved["config_file"]).name == "ppo.yml" and resolved["timesteps_done"] >= rollout
