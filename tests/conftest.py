"""Test-suite settings shared by every module.

Hypothesis's per-example deadline is a timed assertion, and the suite asserts no timings (speed is
measured by ``benchmarks/``): the first example of a property may compile Numba kernels on a cold
cache, which takes seconds on a loaded machine. The deadline is therefore off everywhere.
"""

from hypothesis import settings

settings.register_profile("cvpst", deadline=None)
settings.load_profile("cvpst")
