"""Every file ``cvpst train`` saves during a run is written whole, and a Ctrl-C waits for it.

SB3 writes its models, its VecNormalize statistics and the evaluation log straight under their
final names, so a run killed during a save leaves a truncated ``best_model.zip`` or checkpoint
behind, and a Ctrl-C that lands inside torch's zip writer surfaces as a ``RuntimeError``
(``unexpected pos ...``) instead of a ``KeyboardInterrupt``: the run could not save on the way
out. Here each save goes to a temporary name, is renamed onto its final name
(:func:`cvpst_gym.atomic.replace_path`), and holds a SIGINT back until it has finished
(:func:`cvpst_gym.atomic.uninterrupted`):

* :func:`atomic_saving` gives an SB3 algorithm class whose ``save`` does so (every model save of
  ``cvpst train``: its checkpoints, best, final and interrupted models);
* :func:`save_vecnormalize` saves VecNormalize statistics so (its instances are pickled whole, so
  they cannot carry their own saving method);
* :func:`save_with_statistics` saves a model and its statistics in one uninterruptible block, so
  that a Ctrl-C never separates them (the checkpoints, :class:`~agents.callbacks.AtomicCheckpointCallback`;
  the best model, :class:`~agents.callbacks.SaveBestCallback`; ``cvpst train``'s final and
  interrupted models);
* :class:`~agents.callbacks.ResumableEvalCallback` lets SB3 write the evaluation log to a
  temporary name and renames it onto ``evaluations.npz`` (:func:`publish`) once it is complete.
"""

from __future__ import annotations

import io
from collections.abc import Callable
from pathlib import Path
from typing import Any

from cvpst_gym import atomic

__all__ = [
    "atomic_saving",
    "model_path",
    "publish",
    "save_atomically",
    "save_vecnormalize",
    "save_with_statistics",
]


def save_atomically(save: Callable[[str], Any], path: str | Path) -> Path:
    """Call ``save(tmp)`` on a temporary path beside ``path``, then rename it onto ``path``."""
    path = Path(path)
    with atomic.uninterrupted(), atomic.replace_path(path) as tmp:
        save(str(tmp))
    return path


def model_path(path: str | Path) -> Path:
    """The file SB3's ``save(path)`` writes: ``path`` itself, or with ``.zip`` if it has no suffix."""
    path = Path(path)
    return path if path.suffix else path.with_suffix(".zip")


def atomic_saving(cls: type) -> type:
    """A subclass of the SB3 algorithm ``cls`` whose ``save`` to a path is atomic and uninterruptible.

    Saving to an open file object is left to SB3. Loading (``cls.load``) gives an instance of the
    subclass, so a resumed run saves atomically too; the files are SB3's own format.
    """

    def save(self: Any, path: Any, exclude: Any = None, include: Any = None) -> None:
        if isinstance(path, io.IOBase):
            cls.save(self, path, exclude, include)
            return
        save_atomically(lambda tmp: cls.save(self, tmp, exclude, include), model_path(path))

    save.atomic = True  # type: ignore[attr-defined]
    return type(cls.__name__, (cls,), {"save": save, "__module__": __name__, "__doc__": cls.__doc__})


def save_vecnormalize(vec_normalize: Any, path: str | Path) -> Path:
    """``vec_normalize.save`` to ``path``, atomically and uninterruptibly."""
    return save_atomically(vec_normalize.save, path)


def save_with_statistics(model: Any, path: str | Path, statistics: str | Path | None) -> Path:
    """Save ``model`` to ``path`` and its VecNormalize statistics, if any, to ``statistics``.

    One uninterruptible block: a Ctrl-C waits for both files, so they always belong together.
    Each is written atomically (``model``'s class from :func:`atomic_saving`; else its ``save``
    is wrapped here). Returns the model's path.
    """
    path = model_path(path)
    with atomic.uninterrupted():
        if getattr(type(model).save, "atomic", False):
            model.save(path)
        else:
            save_atomically(model.save, path)
        vn = model.get_vec_normalize_env()
        if statistics is not None and vn is not None:
            save_vecnormalize(vn, statistics)
    return path


def publish(partial: Path, path: Path, complete: Callable[[Path], bool]) -> bool:
    """Rename ``partial`` onto ``path`` (same folder) if ``complete(partial)``, else delete it.

    Returns True if it was renamed. ``complete`` says whether a writer that another library
    controls finished ``partial`` (a Ctrl-C or a kill can stop it half-way); an incomplete
    ``partial`` leaves ``path`` as it was.
    """
    if not partial.exists():
        return False
    with atomic.uninterrupted():
        done = complete(partial)
        if done:
            atomic.rename_onto(partial, path)
        else:
            partial.unlink()
    return done
