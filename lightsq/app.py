"""One abstraction job: config -> pipeline -> run folder. Shared by the CLI and the API.

Hydra is not imported here: callers hand over a plain (OmegaConf) config.
"""

from __future__ import annotations

import json
import logging
import platform
import sys
import time
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path

from hydra.utils import instantiate
from omegaconf import DictConfig

from . import progress
from .errors import ConfigError, LightSQError
from .io import load_mesh, load_primitives, mesh_file_hash
from .io.mesh import SourceFile
from .io.physics import write_physics
from .io.render import write_preview
from .pipeline import Cache, Node, Pipeline, run
from .primitives import Abstraction
from .stages import keys

log = logging.getLogger("lightsq")

SAMPLE_MESH = Path(__file__).resolve().parent / "data" / "sample_figure.ply"
_DEPENDENCIES = ("numpy", "scipy", "open3d", "pymeshlab", "networkx", "hydra-core", "omegaconf",
                 "pot")


@dataclass(frozen=True)
class JobResult:
    """What one job produced: the primitives, the metrics and where they were written."""

    abstraction: Abstraction
    metrics: dict
    run_dir: Path | None


def input_path(cfg: DictConfig) -> Path:
    """The configured input mesh, or the packaged sample when ``input`` is null."""
    return SAMPLE_MESH if cfg.get("input") in (None, "") else Path(str(cfg.input)).expanduser()


def build_pipeline(cfg: DictConfig, given=()) -> Pipeline:
    """Instantiate every node of ``cfg.pipeline.nodes`` from ``cfg.stage.<name>``.

    ``given`` names artifacts supplied from outside (edited primitives, say) instead of
    computed: their producers are left out, and so is every node only they needed.
    """
    nodes = []
    for spec in cfg.pipeline.nodes:
        name = str(spec.name)
        stage_cfg = cfg.get("stage", {}).get(name)
        if stage_cfg is None:
            raise ConfigError(f"pipeline '{cfg.pipeline.name}': node '{name}' has no "
                              f"config under stage.{name}")
        try:
            stage = instantiate(stage_cfg, _convert_="all")
        except Exception as err:  # Hydra wraps the real cause; keep its message
            raise ConfigError(f"stage.{name}: cannot instantiate: {err}") from err
        nodes.append(Node(name, stage,
                          inputs=dict(spec.get("inputs") or {}),
                          outputs=dict(spec.get("outputs") or {})))
    sources = (keys.MESH.name, keys.SOURCE.name, *given)
    if given:
        nodes = _needed(nodes, set(sources), (keys.FILES.name, keys.METRICS.name))
    return Pipeline(nodes, sources=sources)


def _needed(nodes: list[Node], sources: set[str], targets) -> list[Node]:
    """The nodes that ``targets`` need when ``sources`` are given, in their order."""
    producer = {a: n for n in nodes for a in n.outputs.values()}
    keep, todo = set(), [a for a in targets if a in producer]
    while todo:
        artifact = todo.pop()
        node = producer.get(artifact)
        if artifact in sources or node is None or node.name in keep:
            continue
        keep.add(node.name)
        todo += list(node.inputs.values())
    return [n for n in nodes if n.name in keep]


def source_of(path: Path) -> SourceFile:
    """The input file's record: its absolute path and content hash."""
    return SourceFile(str(Path(path).resolve()), mesh_file_hash(path))


def provenance(source: SourceFile, mesh_key: str, cfg: DictConfig) -> dict:
    """Where a result came from: the input file (``null`` fields for a mesh handed over
    without one), the loaded mesh's content key (as the stage cache hashes it), the
    pipeline, the seed and the versions of lightsq, Python and the main dependencies."""
    versions = {"lightsq": _version("lightsq"), "python": platform.python_version()}
    versions.update({d: _version(d) for d in _DEPENDENCIES})
    return {"input": source.path or None, "input_sha256": source.sha256 or None,
            "mesh_key": mesh_key, "pipeline": str(cfg.pipeline.name), "seed": int(cfg.seed),
            "versions": versions}


def _version(dist: str) -> str:
    try:
        return metadata.version(dist)
    except metadata.PackageNotFoundError:
        return "unknown"


def load_input(cfg: DictConfig, mesh=None, source: SourceFile | None = None):
    """The job's mesh: ``mesh`` when handed over (``source`` names its file, unknown when
    not given), else ``cfg.input`` loaded (notes logged as warnings). Returns
    ``(mesh, source, path)``. A bad file fails here, before any stage is built.
    """
    path = input_path(cfg)
    if mesh is None:
        mesh, notes = load_mesh(path)
        for note in notes:
            log.warning("%s: %s", path, note)
        source = source_of(path)
    return mesh, (SourceFile() if source is None else source), path


def execute(cfg: DictConfig, mesh=None, pipeline: Pipeline | None = None,
            source: SourceFile | None = None, given=None):
    """Load the configured input and run the configured pipeline through its cache.

    ``mesh`` (a loaded :class:`~lightsq.io.Mesh`) replaces loading ``cfg.input``; ``source``
    then says which file it was read from (:func:`source_of`; unknown when not given).
    ``pipeline`` is ``build_pipeline(cfg)`` when given already. ``given`` maps artifact
    names to values supplied instead of computed (see :func:`build_pipeline`).
    Returns ``(RunResult, mesh, source, path)``.
    """
    given = dict(given or {})
    mesh, source, path = load_input(cfg, mesh, source)
    pipeline = build_pipeline(cfg, tuple(given)) if pipeline is None else pipeline
    cache = Cache(Path(str(cfg.cache.dir))) if cfg.cache.enabled else None
    display = progress.terminal_progress(sys.stderr, quiet=bool(cfg.get("quiet", False)))
    hooks = {} if display is None else {"on_start": display.stage_started,
                                        "on_event": display.stage_finished}
    with progress.listening(display):
        result = run(pipeline, {keys.MESH.name: mesh, keys.SOURCE.name: source, **given},
                     cache=cache, passthrough=(LightSQError,), **hooks)
    return result, mesh, source, path


def run_job(cfg: DictConfig, run_dir: Path | None, mesh=None,
            source: SourceFile | None = None, given=None) -> JobResult:
    """Run the configured pipeline on the configured input and fill ``run_dir``.

    ``mesh`` (a loaded :class:`~lightsq.io.Mesh`) replaces loading ``cfg.input``, and
    ``source`` names its file, and ``given`` supplies artifacts instead of computing them
    (see :func:`execute`).
    ``metrics["wall_seconds"]`` counts loading the mesh and running every stage; building
    the stage graph is off the clock, since its first use in a process imports the stage
    modules, which no later job pays. The mesh is loaded first: a bad input file is
    refused before that import.
    """
    given = dict(given or {})
    started = time.perf_counter()
    mesh, source, _ = load_input(cfg, mesh, source)
    loading = time.perf_counter() - started
    pipeline = build_pipeline(cfg, tuple(given))
    started = time.perf_counter() - loading
    result, mesh, source, path = execute(cfg, mesh, pipeline, source, given)
    files = dict(result.artifacts.get(keys.FILES.name, {}))
    metrics = dict(result.artifacts.get(keys.METRICS.name, {}))
    metrics["seconds"] = {r.name: round(r.seconds, 4) for r in result.records}
    metrics["cache_hits"] = [r.name for r in result.records if r.cached]
    metrics["wall_seconds"] = round(time.perf_counter() - started, 3)
    metrics["provenance"] = provenance(source, result.keys[keys.MESH.name], cfg)
    if run_dir is not None:
        run_dir = Path(run_dir)
        run_dir.mkdir(parents=True, exist_ok=True)
        for name, data in sorted(files.items()):
            (run_dir / name).write_bytes(bytes(data))
        (run_dir / "metrics.json").write_text(json.dumps(metrics, indent=2, sort_keys=True) + "\n")
    frame = result.artifacts[keys.FRAME.name]
    prims = tuple(result.artifacts[keys.PRIMITIVES.name])
    abstraction = Abstraction(frame=frame, primitives=prims)
    if run_dir is not None and "primitives.json" in files:
        abstraction = load_primitives(run_dir / "primitives.json")  # what users will read
    physics = cfg.get("physics") or {}
    if run_dir is not None and physics.get("enabled", False):
        write_physics(run_dir / "physics", abstraction, float(physics.density),
                      name=Path(source.path).stem if source.path else "body",
                      n_lat=int(physics.n_lat), n_lon=int(physics.n_lon))
    if run_dir is not None and cfg.get("preview", True):
        write_preview(run_dir / "preview.png", mesh, abstraction, title=path.name,
                      method=str(cfg.pipeline.name), renderer="raycast")
    return JobResult(abstraction, metrics, run_dir)


def summary(job: JobResult) -> str:
    """A short human-readable report of a job."""
    m = job.metrics
    lines = [f"N {m.get('N', len(job.abstraction.primitives))}   IoU {m.get('iou', float('nan')):.4f}"
             f"   CD {m.get('cd', float('nan')):.4f}   EMD {m.get('emd', float('nan')):.4f}"
             f"   OR {m.get('overlap_rate', float('nan')):.4f}"]
    if "missed" in m:
        lines.append(missed_sentence(m["missed"]))
    for name, sec in m["seconds"].items():
        tag = " (cached)" if name in m["cache_hits"] else ""
        lines.append(f"  {name:<12s}{sec:8.2f} s{tag}")
    lines.append(f"  {'total':<12s}{m['wall_seconds']:8.2f} s wall")
    if job.run_dir is not None:
        lines.append(f"run folder: {job.run_dir}")
    return "\n".join(lines)


def missed_sentence(missed: dict) -> str:
    """One sentence on the missed interior: its share, its main causes, how thin it is."""
    causes = sorted(((v, k) for k, v in missed["by_cause"].items() if v > 0), reverse=True)
    named = ", ".join(f"{k.replace('_', ' ')} {100 * v:.1f} %" for v, k in causes[:3])
    thin = missed["by_thickness"]["under_2V"]
    share = thin / missed["total"] if missed["total"] else 0.0
    return (f"Missed {100 * missed['total']:.1f} % of the interior"
            + (f" ({named}); {100 * share:.0f} % of it thinner than 2 voxels." if causes else "."))
