"""Run folders as the viewer sees them, and refining one primitive into a new run folder.

A run folder is what :func:`lightsq.app.run_job` writes (``primitives.json``,
``primitives.glb``, ``parts.glb``, ``primitives.usda``, ``metrics.json``) plus Hydra's
``.hydra/config.yaml``. The viewer only reads it; a refine writes a *new* folder beside
it and never touches the old one.

Refine
------
The run's own resolved config (``.hydra/config.yaml``) is loaded, its relative ``input``
and ``cache.dir`` are anchored at the directory the run was started in (Hydra's
``hydra.runtime.cwd`` in ``.hydra/hydra.yaml``), ``stage.multiscale.targets`` gets the
primitive id added, and :func:`lightsq.app.run_job` runs it into the new folder: with the
cache, everything upstream of multiscale is loaded, not recomputed. Refine is available
only when the run's pipeline has a ``multiscale`` node.
"""

from __future__ import annotations

import json
import logging
import shutil
from dataclasses import dataclass
from pathlib import Path

from omegaconf import DictConfig, ListConfig, OmegaConf

from lightsq.errors import InputError
from lightsq.geometry import superquadric
from lightsq.io import load_primitives
from lightsq.io.gltf import GLTFError, parse_glb

log = logging.getLogger("lightsq.viewer")

#: The files a page offers for download, in this order.
DOWNLOADS = ("primitives.json", "primitives.glb", "parts.glb", "primitives.usda")
#: Metrics shown on the page, with their labels.
METRICS = (("N", "N"), ("iou", "voxel IoU"), ("cd", "CD"), ("emd", "EMD"),
           ("overlap_rate", "overlap rate"), ("wall_seconds", "wall seconds"))


class RefineError(Exception):
    """A refine that cannot be done; ``status`` is the HTTP answer (400, 409, 501, 500)."""

    def __init__(self, status: int, message: str):
        self.status = status
        super().__init__(message)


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
        }


# --------------------------------------------------------------------------- refine


def _runtime_cwd(run: RunFolder) -> Path:
    """The directory the run was started in (relative paths in its config are from there)."""
    hydra = run.path / ".hydra" / "hydra.yaml"
    if hydra.is_file():
        cwd = OmegaConf.select(OmegaConf.load(hydra), "hydra.runtime.cwd")
        if cwd:
            return Path(str(cwd))
    return Path.cwd()


def refine_config(run: RunFolder, primitive_id: int) -> DictConfig:
    """The run's config with ``primitive_id`` added to ``stage.multiscale.targets``.

    Relative ``input`` and ``cache.dir`` become absolute, so the new run folder's own
    config works from any directory.
    """
    available, reason = run.multiscale()
    if not available:
        raise RefineError(501, reason)
    cfg = run.config()
    cwd = _runtime_cwd(run)
    for key in ("input", "cache.dir"):
        value = OmegaConf.select(cfg, key)
        if value not in (None, "") and not Path(str(value)).expanduser().is_absolute():
            OmegaConf.update(cfg, key, str(cwd / str(value)), merge=False)
    old = OmegaConf.select(cfg, "stage.multiscale.targets")
    targets = sorted({int(t) for t in old} | {primitive_id}) if isinstance(old, ListConfig) else [primitive_id]
    OmegaConf.update(cfg, "stage.multiscale.targets", targets, merge=False, force_add=True)
    return cfg


def _new_folder(run: RunFolder, primitive_id: int) -> Path:
    """Create and return an unused sibling folder ``<run>_refine<id>[_k]``."""
    base = f"{run.path.name}_refine{primitive_id}"
    for k in range(1, 1000):
        path = run.path.parent / (base if k == 1 else f"{base}_{k}")
        try:
            path.mkdir()  # atomic: two viewers never share a folder
        except FileExistsError:
            continue
        return path
    raise RefineError(500, f"no free folder name for {base} beside {run.path}")


def refine(run: RunFolder, primitive_id: int, run_job=None, on_folder=None) -> RunFolder:
    """Run multiscale on one primitive of ``run`` into a new run folder beside it.

    Parameters
    ----------
    run : RunFolder
    primitive_id : int
        Must be an id in the run's ``primitives.json`` (the server checks it).
    run_job : callable, optional
        ``run_job(cfg, run_dir)``; defaults to :func:`lightsq.app.run_job`.
    on_folder : callable, optional
        Called with the new folder as soon as it exists (the server removes an unfinished
        one when it is stopped mid-refine).

    Raises
    ------
    RefineError
        501 when multiscale is not available, 500 when the job fails (the new folder is
        removed).
    """
    cfg = refine_config(run, primitive_id)
    if run_job is None:
        from lightsq.app import run_job
    folder = _new_folder(run, primitive_id)
    if on_folder is not None:
        on_folder(folder)
    handler = logging.FileHandler(folder / "lightsq.log")
    handler.setFormatter(logging.Formatter("[%(asctime)s][%(name)s][%(levelname)s] - %(message)s"))
    logger = logging.getLogger("lightsq")
    logger.addHandler(handler)
    try:
        log.info("refining primitive %d of %s into %s", primitive_id, run.path, folder)
        run_job(cfg, folder)
        (folder / ".hydra").mkdir()
        OmegaConf.save(cfg, folder / ".hydra" / "config.yaml")
        (folder / ".hydra" / "refine.json").write_text(json.dumps(
            {"from": str(run.path), "primitive_id": primitive_id}, indent=2) + "\n")
    except Exception as err:
        logger.removeHandler(handler)
        handler.close()
        shutil.rmtree(folder, ignore_errors=True)
        raise RefineError(500, f"refine of primitive {primitive_id} failed: {err}") from err
    logger.removeHandler(handler)
    handler.close()
    return RunFolder(folder)
