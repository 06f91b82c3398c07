"""The suite's warm-up (``tests/warm_kernels.py``, run by ``tests/conftest.py``) runs every first use."""

from tests import warm_kernels


def test_every_first_use_of_the_warm_up_runs(capsys):
    """A first use that raises would leave its kernels to compile in every worker: exit 0, each timed."""
    assert warm_kernels.main() == 0, capsys.readouterr().err
    printed = capsys.readouterr().out.splitlines()
    names = [name for name, _ in warm_kernels.FIRST_USES]
    assert [line.split(":")[0] for line in printed] == names
    assert sorted(name for group in warm_kernels.GROUPS for name in group) == sorted(names)  # each once


def test_the_warm_up_refuses_a_name_it_does_not_have(capsys):
    assert warm_kernels.main(["no such use"]) == 2
    assert "no first use named 'no such use'" in capsys.readouterr().err
