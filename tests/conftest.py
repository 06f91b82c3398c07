"""Test-suite settings shared by every module.

Hypothesis's per-example deadline is a timed assertion, and the suite asserts no timings (speed is
measured by ``benchmarks/``): the first example of a property may compile Numba kernels on a cold
cache, which takes seconds on a loaded machine. The deadline is therefore off everywhere.

SB3 models that ``learn`` with no logger of their own (the adapter and zoo tests) make an empty
``SB3-<time>`` folder in the temporary directory each; ``SB3_LOGDIR`` puts them in pytest's.
"""

import pytest
from hypothesis import settings

settings.register_profile("cvpst", deadline=None)
settings.load_profile("cvpst")


@pytest.fixture(autouse=True, scope="session")
def _sb3_logdir(tmp_path_factory):
    """SB3's default log folder inside pytest's temporary directory (subprocesses inherit it)."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("SB3_LOGDIR", str(tmp_path_factory.mktemp("sb3-log")))
        yield
