"""Wiring stages into a DAG: :class:`Node` binds a stage's ports to artifact names and
:class:`Pipeline` checks that the nodes form a well-formed graph."""

from __future__ import annotations

import re
from collections.abc import Iterable, Iterator, Mapping
from types import MappingProxyType

import networkx as nx

from .stage import Stage

_NAME = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.\-]*")


class PipelineError(ValueError):
    """Bad wiring: the message names the nodes and artifacts involved."""


def _q(names: Iterable[str]) -> str:
    return ", ".join(f"'{n}'" for n in names)


class Node:
    """A stage placed in a pipeline under ``name``.

    ``inputs`` / ``outputs`` map a port name to the artifact name it reads / writes; an
    unbound port reads / writes the artifact of its own name. After construction the
    ``inputs`` and ``outputs`` attributes hold the complete (read-only) bindings, in port
    order.
    """

    __slots__ = ("name", "stage", "inputs", "outputs")

    def __init__(
        self,
        name: str,
        stage: Stage,
        inputs: Mapping[str, str] | None = None,
        outputs: Mapping[str, str] | None = None,
    ) -> None:
        if not isinstance(name, str) or not _NAME.fullmatch(name):
            raise PipelineError(f"node name {name!r} must match {_NAME.pattern} (it names a cache folder)")
        if not isinstance(stage, Stage):
            raise PipelineError(f"node '{name}': stage must be a Stage instance, got {type(stage).__name__}")
        try:
            type(stage).check_definition()
        except TypeError as exc:
            raise PipelineError(f"node '{name}': {exc}") from None
        self.name = name
        self.stage = stage
        self.inputs = self._bind(stage.input_ports(), inputs or {}, "input")
        self.outputs = self._bind(stage.output_ports(), outputs or {}, "output")
        written = list(self.outputs.values())
        dupes = sorted({a for a in written if written.count(a) > 1})
        if dupes:
            raise PipelineError(f"node '{name}' writes artifact(s) {_q(dupes)} from more than one output port")

    def _bind(self, ports: tuple[str, ...], given: Mapping[str, str], kind: str) -> Mapping[str, str]:
        unknown = [p for p in given if p not in ports]
        if unknown:
            raise PipelineError(
                f"node '{self.name}' binds unknown {kind} port(s) {_q(unknown)}; "
                f"{self.stage.implementation()} has {kind} ports {_q(ports) or 'none'}"
            )
        bound = {}
        for port in ports:
            artifact = given.get(port, port)
            if not isinstance(artifact, str) or not artifact:
                raise PipelineError(f"node '{self.name}' binds {kind} port '{port}' to {artifact!r}, not a name")
            bound[port] = artifact
        return MappingProxyType(bound)

    def __repr__(self) -> str:
        ins = ", ".join(f"{p}={a}" if p != a else p for p, a in self.inputs.items())
        outs = ", ".join(f"{p}={a}" if p != a else p for p, a in self.outputs.items())
        return f"Node({self.name!r}: {self.stage.implementation()} ({ins}) -> ({outs}))"


class Pipeline:
    """A validated DAG of nodes. ``sources`` are artifacts supplied to :func:`run` from outside.

    Raises :class:`PipelineError` for duplicate node names, an artifact with two producers
    (or produced and also a source), an input nobody produces, or a cycle.
    """

    def __init__(self, nodes: Iterable[Node], sources: Iterable[str] = ()) -> None:
        self._nodes: tuple[Node, ...] = tuple(nodes)
        self.sources: tuple[str, ...] = tuple(dict.fromkeys(sources))
        for n in self._nodes:
            if not isinstance(n, Node):
                raise PipelineError(f"pipeline nodes must be Node objects, got {n!r}")
        self._by_name = {}
        dupes = []
        for n in self._nodes:
            if n.name in self._by_name:
                dupes.append(n.name)
            self._by_name[n.name] = n
        if dupes:
            raise PipelineError(f"duplicate node name(s) {_q(sorted(set(dupes)))}")
        self._index = {n.name: i for i, n in enumerate(self._nodes)}

        producers: dict[str, str] = {}
        problems = []
        for n in self._nodes:
            for artifact in n.outputs.values():
                if artifact in self.sources:
                    problems.append(f"artifact '{artifact}' is a source and is also produced by node '{n.name}'")
                elif artifact in producers:
                    problems.append(
                        f"artifact '{artifact}' is produced by two nodes: '{producers[artifact]}' and '{n.name}'"
                    )
                else:
                    producers[artifact] = n.name
        if problems:
            raise PipelineError("; ".join(problems))
        self._producers = producers

        missing = [
            f"node '{n.name}' needs artifact '{a}' which no node produces and is not a source"
            for n in self._nodes
            for a in dict.fromkeys(n.inputs.values())
            if a not in producers and a not in self.sources
        ]
        if missing:
            raise PipelineError("; ".join(missing))

        # Bipartite graph: ("node", name) -> ("artifact", name) -> ("node", name).
        g = nx.DiGraph()
        for s in self.sources:
            g.add_node(("artifact", s), kind="artifact", source=True)
        for n in self._nodes:
            g.add_node(("node", n.name), kind="node", stage=n.stage)
        for n in self._nodes:
            for port, a in n.outputs.items():
                g.add_node(("artifact", a), kind="artifact", source=False)
                g.add_edge(("node", n.name), ("artifact", a), port=port)
            for port, a in n.inputs.items():
                g.add_edge(("artifact", a), ("node", n.name), port=port)
        self.graph = g

        # Node-level dependency graph, used for ordering and cycle reporting.
        deps = nx.DiGraph()
        deps.add_nodes_from(n.name for n in self._nodes)
        for n in self._nodes:
            for a in n.inputs.values():
                if a in producers:
                    deps.add_edge(producers[a], n.name)
                    deps.edges[producers[a], n.name].setdefault("artifacts", []).append(a)
        self._deps = deps
        try:
            cycle = nx.find_cycle(deps)
        except nx.NetworkXNoCycle:
            cycle = None
        if cycle:
            names = [u for u, _ in cycle] + [cycle[0][0]]
            via = [a for u, v in cycle for a in dict.fromkeys(deps.edges[u, v]["artifacts"])]
            raise PipelineError(
                f"cycle between nodes {' -> '.join(repr(x) for x in names)} (through artifacts {_q(via)})"
            )
        self._order = tuple(nx.lexicographical_topological_sort(deps, key=self._index.__getitem__))

    # -- inspection --------------------------------------------------------------
    @property
    def nodes(self) -> tuple[Node, ...]:
        """The nodes in the order they were given."""
        return self._nodes

    def node(self, name: str) -> Node:
        try:
            return self._by_name[name]
        except KeyError:
            raise PipelineError(f"no node named '{name}'; nodes are {_q(self._by_name)}") from None

    def __len__(self) -> int:
        return len(self._nodes)

    def __iter__(self) -> Iterator[Node]:
        return iter(self.topological_order())

    def __contains__(self, name: object) -> bool:
        return name in self._by_name

    def producer(self, artifact: str) -> Node | None:
        """The node writing ``artifact``; ``None`` for a source."""
        self._check_artifacts([artifact])
        name = self._producers.get(artifact)
        return None if name is None else self._by_name[name]

    def consumers(self, artifact: str) -> tuple[Node, ...]:
        """The nodes reading ``artifact``, in topological order."""
        self._check_artifacts([artifact])
        return tuple(n for n in self.topological_order() if artifact in n.inputs.values())

    @property
    def artifacts(self) -> tuple[str, ...]:
        """Every artifact: sources first, then node outputs in topological order."""
        out = dict.fromkeys(self.sources)
        for n in self.topological_order():
            out.update(dict.fromkeys(n.outputs.values()))
        return tuple(out)

    def topological_order(self) -> tuple[Node, ...]:
        """Nodes so that each comes after its producers; ties keep the given order."""
        return tuple(self._by_name[name] for name in self._order)

    def __repr__(self) -> str:
        return f"Pipeline(sources={list(self.sources)}, nodes={[n.name for n in self.topological_order()]})"

    # -- sub-pipelines -----------------------------------------------------------
    def _check_artifacts(self, artifacts: Iterable[str]) -> None:
        unknown = [a for a in artifacts if a not in self._producers and a not in self.sources]
        if unknown:
            raise PipelineError(f"no node produces artifact(s) {_q(unknown)} and they are not sources")

    def _subset(self, names: set[str]) -> Pipeline:
        """The nodes in ``names``; inputs they read but do not produce become sources."""
        nodes = [n for n in self._nodes if n.name in names]
        produced = {a for n in nodes for a in n.outputs.values()}
        needed = {a for n in nodes for a in n.inputs.values() if a not in produced}
        sources = [s for s in self.sources if s in needed]
        sources += sorted(needed - set(sources))
        return Pipeline(nodes, sources)

    def upstream(self, artifacts: Iterable[str]) -> Pipeline:
        """The sub-pipeline of the nodes needed to compute ``artifacts``."""
        if isinstance(artifacts, str):
            artifacts = [artifacts]
        artifacts = list(artifacts)
        self._check_artifacts(artifacts)
        names: set[str] = set()
        for a in artifacts:
            p = self._producers.get(a)
            if p is not None:
                names.add(p)
                names |= nx.ancestors(self._deps, p)
        sub = self._subset(names)
        extra = [a for a in artifacts if a in self.sources and a not in sub.sources]
        return Pipeline(sub.nodes, sub.sources + tuple(extra)) if extra else sub

    def to_outputs(self, *artifacts: str) -> Pipeline:
        """Same as :meth:`upstream`: the nodes needed for ``artifacts``."""
        return self.upstream(artifacts)

    def from_nodes(self, *names: str) -> Pipeline:
        """The named nodes and all their descendants; what they read from the rest of the
        pipeline becomes a source of the sub-pipeline."""
        keep: set[str] = set()
        for name in names:
            self.node(name)
            keep.add(name)
            keep |= nx.descendants(self._deps, name)
        return self._subset(keep)
