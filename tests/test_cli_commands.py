"""The ``cvpst`` command's layering: the core imports nothing from ``agents``; entry points add commands."""

from __future__ import annotations

import ast
import os
import re
import subprocess
import sys
from pathlib import Path

from cvpst_gym.cli import ENTRY_POINT_GROUP, build_parser, command_entry_points

ROOT = Path(__file__).resolve().parent.parent


def _docstrings(tree: ast.AST) -> set[int]:
    nodes = [
        tree,
        *(n for n in ast.walk(tree) if isinstance(n, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef)),
    ]
    return {id(n.body[0].value) for n in nodes if n.body and isinstance(n.body[0], ast.Expr)}


def test_no_module_of_cvpst_gym_names_agents():
    """No import of ``agents`` in cvpst_gym, nor an ``"agents..."`` string to load (docstrings aside)."""
    found = []
    for path in sorted((ROOT / "cvpst_gym").rglob("*.py")):
        tree = ast.parse(path.read_text(encoding="utf-8"))
        docs = _docstrings(tree)
        for node in ast.walk(tree):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0:
                names = [node.module or ""]
            elif isinstance(node, ast.Constant) and isinstance(node.value, str) and id(node) not in docs:
                names = [node.value]
            found += [
                f"{path.relative_to(ROOT)}:{node.lineno} {n}" for n in names if re.match(r"agents(\.|:|$)", n)
            ]
    assert found == []


CORE_USE = """
import sys
from cvpst_gym.cli import build_parser, main
build_parser(extra=())
assert main(["design", "--json"]) == 0
assert main(["simulate", "--transmission", "cvpst", "--schedule", "tla", "--target-speed", "40"]) == 0
assert main(["design", "--rt-max", "nan"]) == 2
print("AGENTS", sorted(m for m in sys.modules if m == "agents" or m.startswith("agents.")))
"""


def test_core_commands_import_nothing_from_agents():
    proc = subprocess.run([sys.executable, "-c", CORE_USE], capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip().splitlines()[-1] == "AGENTS []"


def _declared() -> dict[str, str]:
    """The group's entries as pyproject.toml declares them."""
    text = (ROOT / "pyproject.toml").read_text(encoding="utf-8")
    section = text.split(f'[project.entry-points."{ENTRY_POINT_GROUP}"]', 1)[1].split("\n[", 1)[0]
    return dict(re.findall(r'^(\w[\w-]*)\s*=\s*"([^"]+)"', section, flags=re.M))


def test_installed_commands_are_the_declared_ones():
    """A stale install (pyproject.toml changed since ``pip install -e .``) fails here, not later."""
    declared = _declared()
    assert set(declared) >= {"train", "evaluate"}
    installed = {name: ep.value for name, ep in command_entry_points().items()}
    assert installed == declared, (
        "the installed cvpst commands differ from pyproject.toml's: reinstall with "
        "`.venv/bin/pip install -e '.[test]'` (python3 dev.py does it when pyproject.toml changes)"
    )
    sub = next(a for a in build_parser()._actions if a.dest == "command")
    assert set(declared) <= set(sub.choices)


PLUGIN = """
def add_parser(subparsers):
    p = subparsers.add_parser("hello", help="a command of another distribution")
    p.add_argument("--fail", action="store_true")
    p.set_defaults(func=run)


def run(args):
    if args.fail:
        raise ValueError("--fail was given")
    print("hello from the plugin")
    return 0
"""


def test_a_command_of_another_distribution_is_found_through_its_entry_point(tmp_path):
    """The mechanism ``cvpst train``/``evaluate`` use, for any installed distribution (``cvpst optimize``)."""
    (tmp_path / "cvpst_hello.py").write_text(PLUGIN)
    info = tmp_path / "cvpst_hello-1.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: cvpst-hello\nVersion: 1.0\n")
    (info / "entry_points.txt").write_text(f"[{ENTRY_POINT_GROUP}]\nhello = cvpst_hello:add_parser\n")
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(tmp_path), *sys.path])}
    run = "import sys; from cvpst_gym.cli import main; sys.exit(main())"

    def cvpst(*argv: str) -> subprocess.CompletedProcess:
        return subprocess.run([sys.executable, "-c", run, *argv], capture_output=True, text=True, env=env)

    ok = cvpst("hello")
    assert ok.returncode == 0 and ok.stdout == "hello from the plugin\n", ok.stderr
    bad = cvpst("hello", "--fail")
    assert bad.returncode == 2 and bad.stderr.splitlines() == ["cvpst hello: error: --fail was given"]
    listing = cvpst("--help")
    assert listing.returncode == 0 and "hello" in listing.stdout and "design" in listing.stdout
