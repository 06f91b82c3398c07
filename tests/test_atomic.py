"""The atomic writers: a file is replaced whole or not at all; an output folder is swapped in whole."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from cvpst_gym import atomic


def _listing(folder):
    return sorted(p.name for p in folder.iterdir())


def test_write_text_replaces_the_file_and_leaves_no_temporary(tmp_path):
    target = tmp_path / "a.json"
    target.write_text("old")
    os.chmod(target, 0o640)
    atomic.write_text(target, "new")
    assert target.read_text() == "new"
    assert target.stat().st_mode & 0o777 == 0o640  # the target's permissions are kept
    assert _listing(tmp_path) == ["a.json"]


def test_new_files_get_the_umask_permissions_not_mkstemps_0600(tmp_path):
    atomic.write_text(tmp_path / "b.txt", "x")
    umask = os.umask(0)
    os.umask(umask)
    assert (tmp_path / "b.txt").stat().st_mode & 0o777 == 0o666 & ~umask


def test_a_failing_writer_leaves_the_old_file_and_no_temporary(tmp_path):
    target = tmp_path / "a.csv"
    target.write_text("old")
    with pytest.raises(RuntimeError), atomic.replace_path(target) as tmp:
        tmp.write_text("half")
        raise RuntimeError("writer died")
    assert target.read_text() == "old"
    assert _listing(tmp_path) == ["a.csv"]


def test_save_figure_writes_the_format_of_the_suffix_under_a_temporary_name(tmp_path):
    from matplotlib.figure import Figure

    seen = []

    class Spy(Figure):
        def savefig(self, fname, **kwargs):
            seen.append(fname)
            super().savefig(fname, **kwargs)

    fig = Spy()
    fig.add_subplot().plot([0, 1])
    atomic.save_figure(fig, tmp_path / "f.png", dpi=20)
    assert seen[0] != tmp_path / "f.png" and seen[0].parent == tmp_path
    assert (tmp_path / "f.png").read_bytes().startswith(b"\x89PNG")
    assert _listing(tmp_path) == ["f.png"]


def test_output_dir_swaps_the_whole_folder_and_writes_a_manifest(tmp_path):
    out = tmp_path / "out"
    with atomic.output_dir(out, "test") as staging:
        (staging / "one.txt").write_text("1")
        (staging / "stale.txt").write_text("from run 1")
        assert not out.exists()  # nothing visible until the folder is complete
    with atomic.output_dir(out, "test") as staging:
        (staging / "one.txt").write_text("2")
        assert (out / "one.txt").read_text() == "1"
    assert _listing(out) == [atomic.MANIFEST, "one.txt"]  # run 1's stale file is gone
    assert (out / "one.txt").read_text() == "2"
    assert json.loads((out / atomic.MANIFEST).read_text()) == {"command": "test", "files": ["one.txt"]}
    assert _listing(tmp_path) == ["out"]  # no staging or old folder left


def test_output_dir_failure_keeps_the_previous_output(tmp_path):
    out = tmp_path / "out"
    with atomic.output_dir(out, "test") as staging:
        (staging / "one.txt").write_text("1")
    with pytest.raises(RuntimeError), atomic.output_dir(out, "test") as staging:
        (staging / "one.txt").write_text("2")
        raise RuntimeError("died")
    assert (out / "one.txt").read_text() == "1"
    assert _listing(tmp_path) == ["out"]


def test_output_dir_refuses_a_folder_of_other_files(tmp_path):
    home = tmp_path / "home"
    home.mkdir()
    (home / "thesis.tex").write_text("precious")
    with pytest.raises(ValueError, match=r"holds other files"), atomic.output_dir(home, "test"):
        pass
    assert _listing(home) == ["thesis.tex"]
    (tmp_path / "empty").mkdir()
    with atomic.output_dir(tmp_path / "empty", "test") as staging:  # an empty folder may be replaced
        (staging / "x").write_text("x")
    assert (tmp_path / "empty" / "x").exists()


def test_leftovers_of_a_killed_run_are_removed_by_the_next_run(tmp_path):
    out = tmp_path / "out"
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True)
    pid = int(dead.stdout)  # a process that has ended
    (tmp_path / f".out.staging-{pid}-abc").mkdir()
    (tmp_path / f".out.old-{pid}-def").mkdir()
    alive = tmp_path / f".out.staging-{os.getppid()}-ghi"  # a running process's staging folder stays
    alive.mkdir()
    with atomic.output_dir(out, "test"):
        pass
    assert _listing(tmp_path) == [alive.name, "out"]


def test_swap_without_renameat2_uses_two_renames(tmp_path, monkeypatch):
    monkeypatch.setattr(atomic, "_exchange", lambda a, b: False)
    out = tmp_path / "out"
    for text in ("1", "2"):
        with atomic.output_dir(out, "test") as staging:
            (staging / "one.txt").write_text(text)
    assert (out / "one.txt").read_text() == "2"
    assert _listing(tmp_path) == ["out"]


def test_the_temporaries_of_a_killed_writer_are_removed_and_a_live_ones_kept(tmp_path):
    child = [sys.executable, "-c", "import os; print(os.getpid())"]
    dead = int(subprocess.run(child, capture_output=True, text=True).stdout)  # a process that has ended
    (tmp_path / "checkpoints").mkdir()
    (tmp_path / "deeper").mkdir()
    stale = [
        tmp_path / "checkpoints" / f".ppo_1024_steps.zip.{dead}-ab12cd34.tmp.zip",
        tmp_path / f".config.{dead}-ab12cd_4.tmp",  # a target without a suffix
    ]
    kept = [
        tmp_path / f".best_model.zip.{os.getpid()}-ef56gh78.tmp.zip",  # a live writer's
        tmp_path / ".hidden.tmp",  # not a name replace_path makes
        tmp_path / f".draft.{dead}-v2.tmp.txt",  # a user's file: not mkstemp's 8 characters
        tmp_path / f".notes.md.{dead}-ab12cd34.tmp.txt",  # suffix not the target's
        tmp_path / ".x.99999999999999999999-ab12cd34.tmp",  # no such pid: not ours either
        tmp_path / "deeper" / f".a.zip.{dead}-ab12cd34.tmp.zip",  # not a folder it was given
    ]
    for p in stale + kept:
        p.write_bytes(b"half")
    with atomic.replace_path(tmp_path / "x.zip") as tmp:
        assert atomic._TEMPORARY.fullmatch(tmp.name), tmp.name
        tmp.write_bytes(b"whole")
    removed = atomic.remove_stale_temporaries(tmp_path, tmp_path / "checkpoints", tmp_path / "nowhere")
    assert removed == [stale[1], stale[0]]  # folder by folder, in the order given
    assert all(p.exists() for p in kept) and not any(p.exists() for p in stale)
