"""Run folders as the viewer sees them, and refining one primitive into a new run folder.

A run folder is what :func:`lightsq.app.run_job` writes (``primitives.json``,
``primitives.glb``, ``parts.glb``, ``primitives.usda``, ``metrics.json``) plus Hydra's
``.hydra/config.yaml``. The viewer only reads it; a refine (or an edit,
:mod:`lightsq.viewer.edit`) writes a *new* folder beside it and never touches the old one
(:mod:`lightsq.viewer.derived`).

Refine
------
The run's own resolved config (``.hydra/config.yaml``) is loaded, its relative ``input``
and ``cache.dir`` are anchored at the directory the run was started in (Hydra's
``hydra.runtime.cwd`` in ``.hydra/hydra.yaml``), ``stage.multiscale.targets`` gets the
primitive id added, and :func:`lightsq.app.run_job` runs it into the new folder: with the
cache, everything upstream of multiscale is loaded, not recomputed. Refine is available
only when the run's pipeline has a ``multiscale`` node. An edited run is refined from its
edited primitives: they are given to multiscale in place of prune's output, with the
selected id as the only target.
"""

from __future__ import annotations

import json
import logging
from dataclasses import dataclass
from pathlib import Path

from omegaconf import DictConfig, ListConfig, OmegaConf

from lightsq.errors import InputError
from lightsq.geometry import superquadric
from lightsq.geometry.superquadric import EPS_MAX, EPS_MIN
from lightsq.io import load_primitives
from lightsq.io.gltf import GLTFError, parse_glb
from lightsq.primitives import Abstraction

from . import derived
from .derived import RunError

log = logging.getLogger("lightsq.viewer")

#: The files a page offers for download, in this order.
DOWNLOADS = ("primitives.json", "primitives.glb", "parts.glb", "primitives.usda")
#: Metrics shown on the page, with their labels.
METRICS = (("N", "N"), ("iou", "voxel IoU"), ("cd", "CD"), ("emd", "EMD"),
           ("overlap_rate", "overlap rate"), ("wall_seconds", "wall seconds"))


class RefineError(RunError):
    """A refine that cannot be done; ``status`` is the HTTP answer (400, 409, 501, 500)."""


@dataclass(frozen=True)
class RunFolder:
    """One run folder; every method reads it afresh (it is small) and never writes."""

    path: Path

    @staticmethod
    def open(path) -> "RunFolder":
        """Check that ``path`` is a run folder (it has ``primitives.json``)."""
        path = Path(path).expanduser().resolve()
        if not path.is_dir():
            raise InputError(path, "not a directory (expected a lightsq run folder)")
        if not (path / "primitives.json").is_file():
            raise InputError(path, "not a lightsq run folder (no primitives.json)")
        return RunFolder(path)

    def files(self) -> dict[str, Path]:
        """The servable files: regular, non-hidden files directly inside the folder.

        Symbolic links are left out, so nothing outside the folder can be reached.
        """
        out = {}
        for entry in sorted(self.path.iterdir()):
            if entry.name.startswith(".") or entry.is_symlink() or not entry.is_file():
                continue
            out[entry.name] = entry
        return out

    def abstraction(self):
        return load_primitives(self.path / "primitives.json")

    def metrics(self) -> dict:
        try:
            return json.loads((self.path / "metrics.json").read_text("utf-8"))
        except (OSError, ValueError):
            return {}

    def config(self) -> DictConfig | None:
        """The run's Hydra config, or ``None`` when the folder has none."""
        path = self.path / ".hydra" / "config.yaml"
        if not path.is_file():
            return None
        cfg = OmegaConf.load(path)
        return cfg if isinstance(cfg, DictConfig) else None

    def given(self) -> dict[str, Abstraction]:
        """What this run was given instead of computing (see :mod:`lightsq.viewer.derived`)."""
        return derived.given(self.path)

    def edited(self) -> bool:
        """Whether this run's primitives were given (an edit), not computed."""
        cfg = self.config()
        return cfg is not None and derived.binding(cfg, "export", "primitives") in self.given()

    def multiscale(self) -> tuple[bool, str]:
        """Whether Refine can run on this run folder, and why not when it cannot."""
        cfg = self.config()
        if cfg is None:
            return False, ("multiscale is not available: this run folder has no .hydra/config.yaml "
                           "(it was not made by the lightsq command), so it cannot be rerun")
        nodes = [str(n.get("name")) for n in (OmegaConf.select(cfg, "pipeline.nodes") or [])]
        name = OmegaConf.select(cfg, "pipeline.name", default="?")
        if "multiscale" not in nodes:
            return False, (f"multiscale is not available: this run's pipeline '{name}' has no multiscale "
                           f"node (its nodes: {', '.join(nodes) or 'none'})")
        return True, f"refine reruns pipeline '{name}' with stage.multiscale.targets set"

    def part_stats(self) -> dict[int, dict]:
        """Per primitive id: faces owned and local fit error, from ``parts.glb``'s extras."""
        try:
            doc, _ = parse_glb((self.path / "parts.glb").read_bytes())
        except (OSError, GLTFError):
            return {}
        out = {}
        for node in doc.get("nodes", []):
            extras = node.get("extras") or {}
            if isinstance(extras.get("primitive_id"), int):
                out[extras["primitive_id"]] = {"faces": extras.get("faces"), "fit_error": extras.get("fit_error")}
        return out

    def info(self) -> dict:
        """Everything the page shows about the run, as JSON-able data."""
        ab = self.abstraction()
        s = float(ab.frame.scale)
        stats = self.part_stats()
        prims = []
        for p in ab.primitives:
            st = stats.get(p.id, {})
            prims.append({
                "id": p.id, "name": f"sq_{p.id}_{p.stage}", "stage": p.stage, "category": p.category,
                "e1": p.shape[0], "e2": p.shape[1],
                "scale": [a * s for a in p.scale],  # input units
                "volume": superquadric.volume(p.shape, p.scale) * s ** 3,
                "faces": st.get("faces"), "fit_error": st.get("fit_error")})
        metrics = self.metrics()
        available, reason = self.multiscale()
        targets = []
        if available and not self.edited():
            try:
                targets = _targets(self.config())
            except RefineError as err:
                available, reason = False, str(err)
        for item in prims:
            item["refinable"] = available and not (targets and item["stage"] == "multiscale")
        files = self.files()
        return {
            "name": self.path.name, "path": str(self.path),
            "primitives": prims,
            "metrics": [{"key": k, "label": label, "value": metrics.get(k)} for k, label in METRICS],
            "seconds": metrics.get("seconds", {}),
            "pipeline": metrics.get("provenance", {}).get("pipeline"),
            "input": metrics.get("provenance", {}).get("input"),
            "downloads": [{"name": n, "present": n in files} for n in DOWNLOADS],
            "parts": "parts.glb" in files,
            "multiscale": {"available": available, "reason": reason},
            "parent": derived.parent(self.path),
            "limits": {"eps": [EPS_MIN, EPS_MAX]},  # what an edit accepts for ε1, ε2
        }


# --------------------------------------------------------------------------- refine


def target_id(primitives, targets, primitive_id: int) -> int:
    """The id *before* multiscale of primitive ``primitive_id`` of a run refined on ``targets``.

    ``stage.multiscale.targets`` names primitives before refinement (prune's output,
    numbered from 0), and multiscale renumbers what it returns: it keeps the order of the
    primitives it leaves alone and puts each target's pieces (stage ``multiscale``) where
    the target was. So the j-th primitive of the run that is not such a piece is the j-th
    id, counting from 0, that is not a target. In a run without targets ids are unchanged.

    Raises
    ------
    RefineError
        400 for a piece of an earlier refinement (multiscale refines only the primitives
        it is given, not its own output).
    """
    targets = set(targets)
    j = 0
    for p in primitives:
        if p.stage == "multiscale" and targets:
            if p.id == primitive_id:
                raise RefineError(400, f"primitive {primitive_id} is a piece of an earlier multiscale "
                                       "refinement; refine the other primitives, or refine from the "
                                       "run it was made from")
            continue
        if p.id == primitive_id:
            t, seen = 0, -1
            while True:  # the j-th non-negative integer that is not a target
                if t not in targets:
                    seen += 1
                    if seen == j:
                        return t
                t += 1
        j += 1
    raise RefineError(400, f"primitive {primitive_id} does not exist in this run")


def _targets(cfg: DictConfig) -> list[int]:
    old = OmegaConf.select(cfg, "stage.multiscale.targets")
    if old in (None, ""):
        return []
    if isinstance(old, str) or (isinstance(old, ListConfig) and "auto" in list(old)):
        raise RefineError(409, "this run chose its multiscale targets automatically ('auto'), so its "
                               "primitive ids cannot be traced back; refine from a run with explicit targets")
    return [int(t) for t in old]


def refine_config(run: RunFolder, primitive_id: int) -> DictConfig:
    """The run's config with ``primitive_id`` added to ``stage.multiscale.targets``.

    ``primitive_id`` is an id of the run's ``primitives.json``; in a run that was itself
    refined it is first traced back (:func:`target_id`), so a refinement of a refinement
    keeps the earlier targets and adds one. In an edited run it is the only target (its
    primitives are what multiscale starts from, :func:`refine_inputs`). Relative ``input``
    and ``cache.dir`` become absolute, so the new run folder's own config works from any
    directory.
    """
    available, reason = run.multiscale()
    if not available:
        raise RefineError(501, reason)
    cfg = run.config()
    primitives = run.abstraction().primitives
    if run.edited():
        if primitive_id not in [p.id for p in primitives]:
            raise RefineError(400, f"primitive {primitive_id} does not exist in this run")
        targets = [primitive_id]
    else:
        old = _targets(cfg)
        targets = sorted(set(old) | {target_id(primitives, old, primitive_id)})
    cfg = derived.anchored(cfg, run.path)
    OmegaConf.update(cfg, "stage.multiscale.targets", targets, merge=False, force_add=True)
    return cfg


def refine_inputs(run: RunFolder) -> dict[str, Abstraction]:
    """What a refine of ``run`` is given: an edited run's primitives as multiscale's
    input; otherwise what the run itself was given."""
    if run.edited():
        return {derived.binding(run.config(), "multiscale", "pruned_primitives"): run.abstraction()}
    return run.given()


def refine(run: RunFolder, primitive_id: int, run_job=None, on_folder=None) -> RunFolder:
    """Run multiscale on one primitive of ``run`` into a new run folder beside it.

    Parameters
    ----------
    run : RunFolder
    primitive_id : int
        Must be an id in the run's ``primitives.json`` (the server checks it).
    run_job : callable, optional
        ``run_job(cfg, run_dir, given=...)``; defaults to :func:`lightsq.app.run_job`.
    on_folder : callable, optional
        Called with the new folder as soon as it exists (the server removes an unfinished
        one when it is stopped mid-refine).

    Raises
    ------
    RefineError
        501 when multiscale is not available.
    RunError
        500 when the job fails (the new folder is removed).
    """
    cfg = refine_config(run, primitive_id)
    inputs = refine_inputs(run)
    if run_job is None:
        from lightsq.app import run_job
    folder = derived.new_folder(run.path, f"_refine{primitive_id}")
    if on_folder is not None:
        on_folder(folder)
    log.info("refining primitive %d of %s into %s", primitive_id, run.path, folder)
    derived.derive(run.path, cfg, folder, "refine", {"primitive_id": primitive_id}, inputs, run_job)
    return RunFolder(folder)
