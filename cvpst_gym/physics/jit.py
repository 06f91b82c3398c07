"""How the physics is compiled: Numba's ``njit`` with an on-disk cache and no fast-math.

Every physics function that the simulator and the environments call per car is written once,
on plain Python floats, and decorated with :func:`njit`. Numba compiles it to machine code the
first time it is called (a few seconds per entry point, paid once per machine: the result is cached
under ``cvpst_gym/__pycache__/numba/``, or under ``NUMBA_CACHE_DIR`` when that is set, in a
sub-directory named after a digest of all the package's sources, so that an edit anywhere
invalidates it; a read-only install falls back to ``~/.cache/cvpst_gym`` or the temporary
directory). Fast-math
stays off, so the compiled code performs the same IEEE operations in the same order as the source.

With ``NUMBA_DISABLE_JIT=1`` in the environment the same functions run as ordinary Python: slow,
but steppable in a debugger and measurable by coverage; ``tests/test_kernel.py`` checks that both
modes agree.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import tempfile
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, TypeVar, cast

import numba

F = TypeVar("F", bound=Callable[..., Any])

DISABLED = os.environ.get("NUMBA_DISABLE_JIT", "0") not in ("", "0")
"""True when Numba runs the physics as plain Python (``NUMBA_DISABLE_JIT=1``)."""

PACKAGE = Path(__file__).resolve().parents[1]


def source_tag(package: Path = PACKAGE) -> str:
    """A digest of every Python source of the package: the name of the cache this code may use.

    Numba checks only the modification time of the file that defines a function, but the kernels
    inline functions and read constants of other modules; a cache keyed on all the sources
    cannot hand back machine code compiled from an older version of any of them.
    """
    digest = hashlib.sha256()
    for path in sorted(package.rglob("*.py")):
        digest.update(path.relative_to(package).as_posix().encode())
        digest.update(path.read_bytes())
    return "cvpst-" + digest.hexdigest()[:16]


def choose_cache_dir(candidates: Sequence[Path], tag: str) -> Path:
    """The first candidate directory that can be written, with the ``tag`` sub-directory made.

    Caches of other source versions in the same directory are removed (they can never be used
    again). The system's temporary directory is the last resort, so a read-only install works.
    """
    for base in [*candidates, Path(tempfile.gettempdir()) / f"cvpst-numba-{os.environ.get('USER', 'user')}"]:
        target = base / tag
        try:
            target.mkdir(parents=True, exist_ok=True)
            probe = target / ".write-test"
            probe.write_bytes(b"")
            probe.unlink()
        except OSError:
            continue
        for old in base.glob("cvpst-*"):
            if old != target and old.is_dir():
                shutil.rmtree(old, ignore_errors=True)
        return target
    raise OSError("no writable directory for Numba's cache")  # pragma: no cover - tmp is writable


def _configure_cache() -> None:
    """Point Numba's cache at ``$NUMBA_CACHE_DIR/<tag>``, else ``cvpst_gym/__pycache__/numba/<tag>``."""
    user = os.environ.get("NUMBA_CACHE_DIR")
    candidates = [Path(user)] if user else [PACKAGE / "__pycache__" / "numba"]
    candidates.append(Path.home() / ".cache" / "cvpst_gym" / "numba")
    # CACHE_DIR is set at run time from the environment, so numba's stubs do not declare it.
    numba.config.CACHE_DIR = str(choose_cache_dir(candidates, source_tag()))  # type: ignore[attr-defined]


def start_thread_pool() -> None:
    """Start Numba's thread pool now, with OpenMP's threads sleeping when idle (``PASSIVE``).

    Numba's default OpenMP layer makes its idle threads spin, and a parallel step waits for all of
    them: beside another busy process (a second training run, a pytest-xdist worker, a Ray trial)
    the thread that must finish a share of the cars is not running, and a 64-car step measured
    116 µs per car instead of 3 (``docs/benchmarks.md``, "Threads"). Passive threads cost nothing
    measurable on an idle machine at 4096 cars. libgomp reads ``OMP_WAIT_POLICY`` once, when it
    is loaded, so the variable is set only while the pool starts and then restored: PyTorch's
    own OpenMP keeps the process's setting. Nothing is changed when ``OMP_WAIT_POLICY`` is already
    set, or when Numba's pool was started before this module was imported.
    """
    if "OMP_WAIT_POLICY" in os.environ:
        return
    os.environ["OMP_WAIT_POLICY"] = "PASSIVE"
    try:
        numba.get_num_threads()  # launches the threading layer (loads libgomp) if not yet done
    finally:
        del os.environ["OMP_WAIT_POLICY"]


if not DISABLED:
    _configure_cache()
    start_thread_pool()


def njit(fn: F) -> F:
    """Compile ``fn`` with ``numba.njit(cache=True)`` (no fast-math, bounds as in Python).

    Typed as returning ``fn``'s own type: the dispatcher is called like the function it
    compiles, so callers are checked against the kernel's annotated signature.

    Numba compiles one specialisation per distinct argument type, and a Python ``int`` or
    ``bool`` constant written at a call site in compiled code is typed as a *literal* of its
    value: passing ``0`` in one place and ``1`` in another compiles the callee twice. Constants
    that select a mode are therefore passed as ``np.int64``/``np.bool_`` (e.g.
    :data:`cvpst_gym.integrate.Q_SPEED`), which Numba types as plain ``int64``/``bool``.
    """
    return cast(F, numba.njit(cache=True, nogil=True, error_model="numpy")(fn))


def njit_inline(fn: F) -> F:
    """:func:`njit`, inlined into its callers by Numba.

    No call, and no reference counting of array arguments, at each use: for the small leaf
    kernels that the per-car step calls many times per RK4 stage, and for the per-car step with its
    measurement and reward, whose array arguments are shared by the threads of the parallel
    kernel (as calls, their reference counts made the vector env at N = 4096 8 % slower). Not for
    other large or composite functions: Numba inlines at the level of its own IR and types the
    body again in every caller, so the compile time grows with the size times the number of
    callers (inlining also the info, the observation, the reset and the integrator's stop and
    monitor logic made a cold first step 39–40 s instead of 24 s: ``benchmarks/bench_compile.py``).
    """
    return cast(F, numba.njit(cache=True, nogil=True, error_model="numpy", inline="always")(fn))


def njit_parallel(fn: F) -> F:
    """Compile ``fn`` with ``prange`` loops run on Numba's thread pool (``numba.set_num_threads``)."""
    return cast(F, numba.njit(cache=True, nogil=True, parallel=True, error_model="numpy")(fn))


@njit_inline
def copy_into(dst: Any, src: Any) -> None:
    """``dst[:] = src`` for two 1-D arrays of ``src``'s length, written as a loop.

    Numba compiles an array-to-array slice assignment with a shape check whose error message
    (``raise_with_shape_context``, with the string formatting it needs) took ~3.9 s of a cold
    compile of the scalar env's first step (``numba:compile`` events); the loop copies the same
    values.
    """
    for i in range(src.shape[0]):
        dst[i] = src[i]


def _unmanaged_intrinsic() -> Callable[[Any], Any]:
    """The compiled :func:`unmanaged`: Numba's array struct with its meminfo and parent set to null."""
    from numba.core import cgutils, types
    from numba.extending import intrinsic

    @intrinsic
    def unmanaged_view(typingctx: Any, arr: Any) -> Any:
        if not isinstance(arr, types.Array):
            return None

        def codegen(context: Any, builder: Any, sig: Any, args: Any) -> Any:
            src = context.make_array(sig.args[0])(context, builder, value=args[0])
            dst = context.make_array(sig.return_type)(context, builder)
            for field in ("nitems", "itemsize", "data", "shape", "strides"):
                setattr(dst, field, getattr(src, field))
            dst.meminfo = cgutils.get_null_value(dst.meminfo.type)
            dst.parent = cgutils.get_null_value(dst.parent.type)
            return dst._getvalue()

        return arr(arr), codegen

    return cast(Callable[[Any], Any], unmanaged_view)


def _same_array(a: Any) -> Any:
    return a


unmanaged: Callable[[Any], Any] = _same_array if DISABLED else _unmanaged_intrinsic()
"""``unmanaged(a)``, in compiled code: a view of array ``a`` that Numba does not reference-count.

Numba counts references to an array's memory with atomic increments and decrements: at every
view (``work[5, :N_OUT]``), every array variable an alias or a branch keeps, and every call that
takes arrays. In the per-car step they were 26–28 % of a whole UDDS run's samples under ``perf``
(``NRT_incref``/``NRT_decref``), more than any physics function; between threads that share an
array (the parameters of a parallel step) each one also moves a cache line from core to core.
A view with a null meminfo makes those calls return at once (Numba's ``NRT_incref`` checks for
null first). It must not outlive ``a``: take it of an argument of the compiled function (the
caller keeps the argument alive for the whole call), never of an array the function allocates,
and never return it. With ``NUMBA_DISABLE_JIT=1`` it is ``a`` itself.
"""
