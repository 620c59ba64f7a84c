"""lightsq: structure-aware shape abstraction with superquadrics (Light-SQ)."""

from .primitives import Abstraction, Frame, Primitive

__version__ = "0.1.0"


def abstract(path_or_mesh, pipeline: str = "carve", run_dir=None, overrides=(), **kw):
    """Abstract a mesh into superquadrics; see :func:`lightsq.api.abstract`."""
    from .api import abstract as _abstract  # Hydra loads only when the API is used

    return _abstract(path_or_mesh, pipeline=pipeline, run_dir=run_dir, overrides=overrides, **kw)


__all__ = ["Abstraction", "Frame", "Primitive", "abstract", "__version__"]
