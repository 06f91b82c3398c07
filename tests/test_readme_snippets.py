"""The README's Python snippets each run on their own: every name they read is imported or bound.

A reader copies one block into a file and runs it; a block that leans on the imports of another
fails with a ``NameError`` (the ES snippet did, before it imported ``gymnasium``). The blocks are
not run here (one trains PPO for 100 k steps); their names are checked with :mod:`ast`.
"""

from __future__ import annotations

import ast
import builtins
import re
from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[1] / "README.md"
BLOCKS = re.findall(r"```python\n(.*?)```", README.read_text(encoding="utf-8"), flags=re.S)


def unbound_names(source: str) -> set[str]:
    """Names a module-level ``source`` reads that it never imports, assigns or defines (nor builtins)."""
    tree = ast.parse(source)
    bound = set(dir(builtins))
    read: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import | ast.ImportFrom):
            bound.update((a.asname or a.name).split(".")[0] for a in node.names)
        elif isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
            bound.add(node.name)
            if not isinstance(node, ast.ClassDef):
                args = node.args
                bound.update(a.arg for a in [*args.posonlyargs, *args.args, *args.kwonlyargs])
                bound.update(a.arg for a in (args.vararg, args.kwarg) if a is not None)
        elif isinstance(node, ast.Name):
            (bound.add if isinstance(node.ctx, ast.Store | ast.Del) else read.add)(node.id)
        elif isinstance(node, ast.arg):
            bound.add(node.arg)
        elif isinstance(node, ast.ExceptHandler) and node.name:
            bound.add(node.name)
    return read - bound


def test_the_readme_has_its_python_snippets():
    assert len(BLOCKS) >= 3


@pytest.mark.parametrize("k", range(len(BLOCKS)))
def test_each_snippet_binds_every_name_it_reads(k):
    assert unbound_names(BLOCKS[k]) == set(), f"README python block {k + 1}:\n{BLOCKS[k]}"


def test_the_check_finds_a_name_another_block_imported():
    assert unbound_names("env = gym.make('x')\n") == {"gym"}
    assert unbound_names("import gymnasium as gym\nenv = gym.make('x')\n") == set()
