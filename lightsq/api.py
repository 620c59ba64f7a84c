"""The Python API: the same configs and cache as the CLI, without a command line."""

from __future__ import annotations

from pathlib import Path

from hydra import compose, initialize_config_dir

from . import runfolder
from .app import JobResult, run_job
from .configs import config_dir
from .io import Mesh
from .overrides import expand_switches, literal


def load_config(pipeline: str = "carve", overrides=(), **kw):
    """Compose the packaged ``config.yaml`` with ``pipeline`` and Hydra-style overrides.

    Keyword overrides may spell dots as ``__``: ``fit__w=0.1``; ``physics=True``
    is short for ``physics__enabled=True``.
    """
    items = [f"pipeline={pipeline}", *overrides]
    items += [f"{k.replace('__', '.')}={literal(v)}" for k, v in kw.items()]
    with initialize_config_dir(config_dir=str(config_dir()), version_base=None):
        return compose(config_name="config", overrides=expand_switches(items))


def abstract(path_or_mesh, pipeline: str = "carve", run_dir=None, overrides=(), **kw):
    """Abstract a mesh file (or a loaded :class:`~lightsq.io.Mesh`) into superquadrics.

    Parameters
    ----------
    path_or_mesh : str, Path or Mesh
    pipeline : str
        A pipeline config (``carve``, ``mps``, ...: :func:`lightsq.configs.pipeline_names`).
    run_dir : path, optional
        Where to write ``primitives.json``, ``primitives.glb`` and ``metrics.json``: a new
        or empty folder (an existing non-empty one is refused, as on the command line).
    overrides, **kw
        Hydra overrides, e.g. ``overrides=["fit.w=0.1"]`` or ``fit__w=0.1``.

    Returns
    -------
    primitives : tuple of Primitive
    metrics : dict
    """
    mesh = path_or_mesh if isinstance(path_or_mesh, Mesh) else None
    if mesh is None:
        kw = {**kw, "input": Path(path_or_mesh)}  # quoted: any file name
    cfg = load_config(pipeline, overrides, **kw)
    if run_dir:
        runfolder.check(Path(run_dir).absolute())  # never into a folder the user has filled
    job: JobResult = run_job(cfg, Path(run_dir) if run_dir else None, mesh=mesh)
    return job.abstraction.primitives, job.metrics
