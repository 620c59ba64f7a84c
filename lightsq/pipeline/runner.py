"""Running a :class:`~lightsq.pipeline.graph.Pipeline`, with optional caching."""

from __future__ import annotations

import datetime as _dt
import logging
import time
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

from .cache import Cache
from .codec import freeze, hash_value
from .graph import Node, Pipeline, PipelineError

log = logging.getLogger("lightsq.pipeline")


class StageError(RuntimeError):
    """A stage raised, or returned something other than its declared outputs.

    The message reads ``stage '<node>' (<implementation>) failed: <reason>``; the original
    exception, if any, is chained as ``__cause__``.
    """

    def __init__(self, node: str, implementation: str, reason: str) -> None:
        self.node = node
        self.implementation = implementation
        self.reason = reason
        super().__init__(f"stage '{node}' ({implementation}) failed: {reason}")


@dataclass(frozen=True)
class NodeRecord:
    """What happened to one node: ``seconds`` is this run's wall time (loading, if cached),
    ``cpu_seconds`` the CPU time of the process meanwhile (all its threads), which other
    work on the machine does not inflate."""

    name: str
    implementation: str
    key: str
    cached: bool
    seconds: float
    cpu_seconds: float = 0.0


@dataclass
class RunResult:
    """``artifacts``: every source and computed artifact by name (arrays read-only);
    ``records``: one :class:`NodeRecord` per executed node, in run order;
    ``keys``: the content key (:func:`~lightsq.pipeline.codec.hash_value`) of every
    artifact."""

    artifacts: dict[str, Any]
    records: list[NodeRecord]
    keys: dict[str, str] = field(default_factory=dict)

    def __getitem__(self, artifact: str) -> Any:
        return self.artifacts[artifact]

    def seconds_by_node(self) -> dict[str, float]:
        return {r.name: r.seconds for r in self.records}

    def cache_hits(self) -> list[str]:
        return [r.name for r in self.records if r.cached]

    def ran(self) -> list[str]:
        """Names of the nodes that were computed (not served from the cache)."""
        return [r.name for r in self.records if not r.cached]


def _type_name(value: Any) -> str:
    t = type(value)
    return t.__qualname__ if t.__module__ == "builtins" else f"{t.__module__}.{t.__qualname__}"


def _check_outputs(node: Node, outputs: Any) -> str | None:
    """Why ``outputs`` is not what ``node``'s stage declares, or ``None`` if it is."""
    stage = node.stage
    if not isinstance(outputs, Mapping):
        return f"returned a {_type_name(outputs)}, expected a dict of outputs {list(stage.output_ports())}"
    declared = stage.output_ports()
    missing = [p for p in declared if p not in outputs]
    extra = [p for p in outputs if p not in declared]
    if missing:
        return f"returned no value for output port(s) {', '.join(map(repr, missing))}"
    if extra:
        return f"returned undeclared output port(s) {', '.join(map(repr, map(str, extra)))}"
    for port in declared:
        k = stage.output_key(port)
        if not k.accepts(outputs[port]):
            return (
                f"output port '{port}' (artifact '{node.outputs[port]}') is a {_type_name(outputs[port])}, "
                f"expected {k.type_name()}"
            )
    return None


def run(
    pipeline: Pipeline,
    sources: Mapping[str, Any],
    cache: Cache | None = None,
    targets: Iterable[str] | None = None,
    on_event: Callable[[NodeRecord], None] | None = None,
    passthrough: tuple[type[BaseException], ...] = (),
    on_start: Callable[[str, int, int], None] | None = None,
) -> RunResult:
    """Run ``pipeline`` (or only what ``targets`` need) on ``sources``.

    Source arrays are made read-only *in place* (see :func:`freeze`). Nodes run in
    topological order; with a ``cache``, a node whose recipe key is stored is loaded
    instead of run. A recipe key hashes the node, its stage's implementation, version and
    parameters, and the *content* keys of its inputs, so a node that reruns and returns
    what it returned before leaves its descendants cached (a prune threshold that keeps
    the same primitives reruns prune alone); outputs are hashed with or without a cache.
    A failing stage, or an output that cannot be hashed, raises :class:`StageError`,
    except exceptions that are instances of ``passthrough``, which propagate unchanged.
    Wiring and source problems raise :class:`PipelineError`.
    ``on_start(name, position, count)`` is called before each node is loaded or run
    (``position`` counts from 1 over the ``count`` nodes to do), ``on_event(record)``
    after it: enough for a progress display, which this layer leaves to its caller.
    """
    if targets is not None:
        targets = [targets] if isinstance(targets, str) else list(targets)
        todo = pipeline.upstream(targets)
    else:
        todo = pipeline

    unknown = [s for s in sources if s not in pipeline.sources]
    if unknown:
        raise PipelineError(
            f"unknown source(s) {', '.join(map(repr, unknown))}; the pipeline's sources are "
            f"{', '.join(map(repr, pipeline.sources)) or 'none'}"
        )
    missing = [s for s in todo.sources if s not in sources]
    if missing:
        raise PipelineError(f"source(s) {', '.join(map(repr, missing))} not given")

    artifacts: dict[str, Any] = {}
    keys: dict[str, str] = {}
    for name in todo.sources:
        artifacts[name] = freeze(sources[name])
        keys[name] = hash_value(artifacts[name])
    for node in todo.topological_order():
        for port, a in node.inputs.items():
            if a in todo.sources and not node.stage.input_key(port).accepts(artifacts[a]):
                raise PipelineError(
                    f"source '{a}' is a {_type_name(artifacts[a])} but node '{node.name}' port '{port}' "
                    f"expects {node.stage.input_key(port).type_name()}"
                )

    records: list[NodeRecord] = []
    order = list(todo.topological_order())
    for position, node in enumerate(order, start=1):
        if on_start is not None:
            on_start(node.name, position, len(order))
        outputs, hashes, record = _run_node(node, artifacts, keys, cache, passthrough)
        for port, a in node.outputs.items():
            artifacts[a] = outputs[port]
            keys[a] = hashes[port]
        records.append(record)
        if on_event is not None:
            on_event(record)
    return RunResult(artifacts=artifacts, records=records, keys=keys)


def _run_node(
    node: Node,
    artifacts: dict[str, Any],
    keys: dict[str, str],
    cache: Cache | None,
    passthrough: tuple[type[BaseException], ...],
) -> tuple[dict[str, Any], dict[str, str], NodeRecord]:
    """Load or run one node: its outputs, their content keys and its record."""
    stage = node.stage
    impl = stage.implementation()
    params = stage.params()
    input_keys = {port: keys[a] for port, a in node.inputs.items()}
    key = Cache.cache_key(node.name, impl, stage.version, params, input_keys)

    if cache is not None:
        t0, c0 = time.perf_counter(), time.process_time()
        entry = cache.load(node.name, key)
        if entry is not None:
            hit, meta = entry
            problem = _check_outputs(node, hit) or _missing_hashes(node, meta)
            if problem is None:
                record = NodeRecord(node.name, impl, key, True, time.perf_counter() - t0,
                                    time.process_time() - c0)
                log.info("%s: cached (key %s…)", node.name, key[:12])
                return hit, {p: meta["outputs"][p]["hash"] for p in hit}, record
            log.warning("%s: cached entry %s… does not fit the stage (%s); recomputing", node.name, key[:12], problem)
            cache.discard(node.name, key)      # else the recomputed entry could not replace it

    kwargs = {port: artifacts[a] for port, a in node.inputs.items()}
    t0, c0 = time.perf_counter(), time.process_time()
    try:
        outputs = stage(**kwargs)
    except passthrough:
        raise
    except Exception as exc:
        raise StageError(node.name, impl, f"{type(exc).__name__}: {exc}") from exc
    seconds, cpu_seconds = time.perf_counter() - t0, time.process_time() - c0

    problem = _check_outputs(node, outputs)
    if problem is not None:
        raise StageError(node.name, impl, problem)
    outputs = {port: freeze(outputs[port]) for port in stage.output_ports()}
    log.info("%s: ran in %.2f s", node.name, seconds)
    hashes = {}
    for port, v in outputs.items():
        try:
            hashes[port] = hash_value(v)
        except TypeError as exc:
            raise StageError(node.name, impl, f"output port '{port}' cannot be hashed: {exc}") from exc

    if cache is not None:
        out_meta = {port: {"artifact": node.outputs[port], "hash": hashes[port]} for port in outputs}
        meta = {
            **Cache.describe(node.name, impl, stage.version, params, input_keys),
            "input_artifacts": dict(node.inputs),
            "outputs": out_meta,
            "created": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
            "seconds": seconds,
        }
        try:
            cache.put(node.name, key, outputs, meta)
        except TypeError as exc:
            raise StageError(node.name, impl, f"output cannot be cached: {exc}") from exc
        except OSError as exc:
            log.warning("%s: could not write cache entry %s… (%s); continuing", node.name, key[:12], exc)

    return outputs, hashes, NodeRecord(node.name, impl, key, False, seconds, cpu_seconds)


def _missing_hashes(node: Node, meta: dict) -> str | None:
    """Why a cache entry's meta lacks its outputs' content keys, or ``None``."""
    outs = meta.get("outputs")
    if not isinstance(outs, dict) or not all(
            isinstance(outs.get(p), dict) and isinstance(outs[p].get("hash"), str)
            for p in node.stage.output_ports()):
        return "its meta.json lacks the outputs' content keys"
    return None
