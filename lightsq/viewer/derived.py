"""Runs made from a run: its config rerun into a new folder beside it, some artifacts given.

A refine and an edit both rerun the run's own resolved config (``.hydra/config.yaml``)
with the stage cache, into a new sibling folder created exclusively; the original folder
is only read. An edit *gives* the primitives instead of computing them; a refine of an
edited run gives the primitives multiscale starts from. What a run was given is kept in
its ``.hydra/given/<artifact>.json`` (``lightsq/primitives@1``), so rerunning it (refining
or editing it again) starts from the same primitives, and ``.hydra/<kind>.json`` records
which run it came from.
"""

from __future__ import annotations

import json
import logging
import shutil
from pathlib import Path

from omegaconf import DictConfig, OmegaConf

from lightsq.io import dumps_primitives, load_primitives
from lightsq.primitives import Abstraction

log = logging.getLogger("lightsq.viewer")


class RunError(Exception):
    """A derived run that cannot be made; ``status`` is the HTTP answer (400, 409, 501, 500)."""

    def __init__(self, status: int, message: str):
        self.status = status
        super().__init__(message)


def runtime_cwd(run_path: Path) -> Path:
    """The directory a run was started in (relative paths in its config are from there)."""
    hydra = run_path / ".hydra" / "hydra.yaml"
    if hydra.is_file():
        cwd = OmegaConf.select(OmegaConf.load(hydra), "hydra.runtime.cwd")
        if cwd:
            return Path(str(cwd))
    return Path.cwd()


def anchored(cfg: DictConfig, run_path: Path) -> DictConfig:
    """``cfg`` with a relative ``input`` and ``cache.dir`` made absolute, so a derived
    folder's own config works from any directory."""
    cwd = runtime_cwd(run_path)
    for key in ("input", "cache.dir"):
        value = OmegaConf.select(cfg, key)
        if value not in (None, "") and not Path(str(value)).expanduser().is_absolute():
            OmegaConf.update(cfg, key, str(cwd / str(value)), merge=False)
    return cfg


def binding(cfg: DictConfig, node: str, port: str, kind: str = "inputs") -> str | None:
    """The artifact that ``node``'s ``port`` reads (``kind="inputs"``) or writes in the
    config's pipeline; ``None`` when the pipeline has no such node."""
    for spec in OmegaConf.select(cfg, "pipeline.nodes") or []:
        if str(spec.get("name")) == node:
            return str((spec.get(kind) or {}).get(port, port))
    return None


def given(run_path: Path) -> dict[str, Abstraction]:
    """What a run was given instead of computing: artifact name -> its primitives."""
    folder = run_path / ".hydra" / "given"
    if not folder.is_dir():
        return {}
    return {p.stem: load_primitives(p) for p in sorted(folder.glob("*.json"))}


def new_folder(run_path: Path, suffix: str, numbered: bool = False) -> Path:
    """Create and return an unused sibling folder: ``<run><suffix>[_k]``, or
    ``<run><suffix><k>`` when ``numbered`` (k = 1, 2, ...)."""
    base = f"{run_path.name}{suffix}"
    for k in range(1, 1000):
        name = f"{base}{k}" if numbered else (base if k == 1 else f"{base}_{k}")
        path = run_path.parent / name
        try:
            path.mkdir()  # atomic: two viewers never share a folder
        except FileExistsError:
            continue
        return path
    raise RunError(500, f"no free folder name for {base} beside {run_path}")


def derive(run_path: Path, cfg: DictConfig, folder: Path, kind: str, record: dict,
           inputs: dict[str, Abstraction], run_job) -> None:
    """Run ``cfg`` into the new, empty ``folder``, with ``inputs`` given, and record how.

    Parameters
    ----------
    run_path : Path
        The run it is made from (recorded, never written).
    kind : str
        ``"refine"`` or ``"edit"``: names ``.hydra/<kind>.json`` and the error message.
    record : dict
        Written to ``.hydra/<kind>.json`` with ``from`` added.
    inputs : dict
        Artifact name -> the primitives given for it (their frame is the run's).
    run_job : callable
        ``run_job(cfg, run_dir, given=...)``, as :func:`lightsq.app.run_job`.

    Raises
    ------
    RunError
        500 when the job fails; ``folder`` is removed.
    """
    handler = logging.FileHandler(folder / "lightsq.log")
    handler.setFormatter(logging.Formatter("[%(asctime)s][%(name)s][%(levelname)s] - %(message)s"))
    logger = logging.getLogger("lightsq")
    logger.addHandler(handler)
    try:
        run_job(cfg, folder, given={k: ab.primitives for k, ab in inputs.items()})
        (folder / ".hydra").mkdir()
        OmegaConf.save(cfg, folder / ".hydra" / "config.yaml")
        (folder / ".hydra" / f"{kind}.json").write_text(
            json.dumps({"from": str(run_path), **record}, indent=2) + "\n")
        if inputs:
            (folder / ".hydra" / "given").mkdir()
        for artifact, ab in inputs.items():
            (folder / ".hydra" / "given" / f"{artifact}.json").write_text(dumps_primitives(ab))
    except Exception as err:
        shutil.rmtree(folder, ignore_errors=True)
        raise RunError(500, f"{kind} failed: {err}") from err
    finally:
        logger.removeHandler(handler)
        handler.close()


def parent(run_path: Path) -> str | None:
    """The folder a derived run was made from (``None`` for a run of the command line)."""
    for kind in ("edit", "refine"):
        path = run_path / ".hydra" / f"{kind}.json"
        if path.is_file():
            try:
                return str(json.loads(path.read_text("utf-8"))["from"])
            except (OSError, ValueError, KeyError):
                return None
    return None
