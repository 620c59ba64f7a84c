"""lightsq: structure-aware shape abstraction with superquadrics (Light-SQ)."""

from .primitives import Abstraction, Frame, Primitive

__version__ = "0.1.0"


def abstract(path_or_mesh, pipeline: str = "carve", run_dir=None, overrides=(), **kw):
    """Abstract a mesh into superquadrics; see :func:`lightsq.api.abstract`."""
    from .api import abstract as _abstract  # Hydra loads only when the API is used

    return _abstract(path_or_mesh, pipeline=pipeline, run_dir=run_dir, overrides=overrides, **kw)


def edit(run_dir, primitives):
    """Save edited primitives of a run folder as a new run folder beside it, with its
    files and metrics recomputed; returns the new folder's path.

    ``primitives`` are the primitive objects of ``primitives.json`` (dicts, ids optional)
    or :class:`Primitive` records; see :func:`lightsq.viewer.edit.edit`.
    """
    from .viewer.edit import edit as _edit
    from .viewer.runs import RunFolder

    return _edit(RunFolder.open(run_dir), primitives).path


__all__ = ["Abstraction", "Frame", "Primitive", "abstract", "edit", "__version__"]
