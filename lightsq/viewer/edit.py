"""Editing a run: given primitives saved as a new run folder with recomputed metrics.

An edit reruns the run's own config (:mod:`lightsq.viewer.derived`) with the primitives
*given* in place of the ones its pipeline computed: only the nodes the run's files and
metrics still need run (export, reference and evaluate, and voxelize for the grid and the
SDF the metrics read), and those come from the stage cache when the run's cache still
holds them. The new folder is ``<run>_edit<n>`` beside the run; the run is only read.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Mapping

import numpy as np

from lightsq.errors import LightSQError
from lightsq.geometry.superquadric import EPS_MAX, EPS_MIN
from lightsq.io import mesh_file_hash
from lightsq.io.primitives_json import FORMAT, document_problem
from lightsq.primitives import Abstraction, Frame, Primitive

from . import derived
from .derived import RunError
from .runs import RunFolder

log = logging.getLogger("lightsq.viewer")


class EditError(RunError, LightSQError):
    """An edit that cannot be done; ``status`` is the HTTP answer (400, 409, 501, 500)."""


def _plain(value):
    """JSON-like data from records that may hold numpy arrays, numbers or tuples."""
    if isinstance(value, Mapping):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple, np.ndarray)):
        return [_plain(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    return value


def _record(p) -> dict:
    if isinstance(p, Primitive):
        return {"id": p.id, "shape": list(p.shape), "scale": list(p.scale),
                "rotation": [list(r) for r in p.rotation], "translation": list(p.translation),
                "stage": p.stage, "category": p.category}
    return _plain(p)


def _non_finite(value, where: str) -> str | None:
    """The JSON path of the first NaN or infinity in ``value``, or ``None``."""
    if isinstance(value, float) and not math.isfinite(value):
        return where
    items = value.items() if isinstance(value, dict) else enumerate(value) if isinstance(value, list) else ()
    for key, item in items:
        found = _non_finite(item, f"{where}[{key}]" if isinstance(key, int) else f"{where}.{key}")
        if found:
            return found
    return None


def edited_primitives(primitives, frame: Frame) -> tuple[Primitive, ...]:
    """Validate edited primitives and number them 0..n-1 in the order given.

    Parameters
    ----------
    primitives : sequence of dict or Primitive
        The primitive objects of ``primitives.json``; ``id`` may be left out (a given id
        must be a non-negative integer, and is replaced by the primitive's position).
    frame : Frame
        The run's frame, in which the primitives live.

    Raises
    ------
    EditError
        400 naming the first problem: the schema (unknown or missing fields, positive
        scales), a NaN or infinite number, ε outside ``[EPS_MIN, EPS_MAX]``, a rotation
        that is not orthonormal with determinant +1.
    """
    if not isinstance(primitives, (list, tuple)) or not primitives:
        raise EditError(400, "'primitives' must be a non-empty list of primitive objects")
    records = [_record(p) for p in primitives]
    for i, rec in enumerate(records):
        if not isinstance(rec, dict):
            raise EditError(400, f"primitives[{i}]: must be an object, got {type(rec).__name__}")
        pid = rec.get("id", 0)
        if isinstance(pid, bool) or not isinstance(pid, int) or pid < 0:
            raise EditError(400, f"primitives[{i}].id: must be a non-negative integer (got {pid!r})")
        where = _non_finite(rec, f"primitives[{i}]")
        if where:
            raise EditError(400, f"{where}: must be a finite number")
    doc = {"format": FORMAT, "frame": frame.record(),
           "primitives": [{**rec, "id": i} for i, rec in enumerate(records)]}
    problem = document_problem(doc)
    if problem:
        raise EditError(400, problem)
    for i, rec in enumerate(records):
        for j, e in enumerate(rec["shape"]):
            if not EPS_MIN <= e <= EPS_MAX:
                raise EditError(400, f"primitives[{i}].shape[{j}]: must be within [{EPS_MIN}, {EPS_MAX}] (got {e!r})")
    keys = ("shape", "scale", "rotation", "translation", "stage", "category")
    return tuple(Primitive.make(i, *(rec[k] for k in keys)) for i, rec in enumerate(records))


def _check_input(run: RunFolder, cfg) -> None:
    """Refuse an edit whose metrics would not be of the run's input (moved or changed);
    ``cfg`` is the run's config with its paths anchored."""
    from lightsq.app import input_path  # the app module imports Hydra's instantiate

    path = input_path(cfg)
    recorded = (run.metrics().get("provenance") or {}).get("input_sha256")
    if not path.is_file():
        raise EditError(409, f"the run's input mesh {path} is not there any more: its metrics cannot be recomputed")
    if recorded and mesh_file_hash(path) != recorded:
        raise EditError(409, f"the run's input mesh {path} has changed since the run: "
                             "its metrics would not be of this run's input")


def edit(run: RunFolder, primitives, run_job=None, on_folder=None) -> RunFolder:
    """Save ``primitives`` as a new run folder ``<run>_edit<n>`` beside ``run``.

    Parameters
    ----------
    run : RunFolder
    primitives : sequence of dict or Primitive
        See :func:`edited_primitives`.
    run_job : callable, optional
        ``run_job(cfg, run_dir, given=...)``; defaults to :func:`lightsq.app.run_job`.
    on_folder : callable, optional
        Called with the new folder as soon as it exists.

    Returns
    -------
    RunFolder
        The new run: ``primitives.json``, the GLB and USD files and ``metrics.json``
        recomputed for the edited primitives, and ``.hydra/edit.json`` naming ``run``.

    Raises
    ------
    EditError
        400 for invalid primitives, 501 for a folder without ``.hydra/config.yaml``, 409
        when the run's input mesh is gone or changed.
    RunError
        500 when the job fails (the new folder is removed).
    """
    cfg = run.config()
    if cfg is None:
        raise EditError(501, "edit is not available: this run folder has no .hydra/config.yaml "
                             "(it was not made by the lightsq command), so its metrics cannot be recomputed")
    frame = run.abstraction().frame
    prims = edited_primitives(primitives, frame)
    cfg = derived.anchored(cfg, run.path)
    _check_input(run, cfg)
    if run_job is None:
        from lightsq.app import run_job
    folder = derived.new_folder(run.path, "_edit", numbered=True)
    if on_folder is not None:
        on_folder(folder)
    log.info("saving %d edited primitives of %s into %s", len(prims), run.path, folder)
    inputs = {derived.binding(cfg, "export", "primitives"): Abstraction(frame, prims)}
    derived.derive(run.path, cfg, folder, "edit", {"primitives": len(prims)}, inputs, run_job)
    return RunFolder(folder)
