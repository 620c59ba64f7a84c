"""Wiring: nodes, bindings, validation errors, ordering and sub-pipelines."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest

from lightsq.pipeline import Key, Node, Pipeline, PipelineError, Stage

A = Key("a", np.ndarray)
B = Key("b", np.ndarray)
OUT = Key("out", np.ndarray)


@dataclass(frozen=True)
class Add(Stage):
    inputs = (A, B)
    outputs = (OUT,)
    version = 1

    def __call__(self, a, b):
        return {"out": a + b}


@dataclass(frozen=True)
class Copy(Stage):
    inputs = (A,)
    outputs = (OUT,)
    version = 1

    def __call__(self, a):
        return {"out": a.copy()}


def names(pipeline):
    return [n.name for n in pipeline.topological_order()]


def test_unbound_ports_default_to_their_names_and_bindings_override():
    n = Node("sum", Add(), inputs={"b": "other"}, outputs={"out": "total"})
    assert dict(n.inputs) == {"a": "a", "b": "other"}
    assert dict(n.outputs) == {"out": "total"}


def test_unknown_port_names_node_and_port():
    with pytest.raises(PipelineError, match=r"node 'sum' binds unknown input port\(s\) 'c'"):
        Node("sum", Add(), inputs={"c": "x"})
    with pytest.raises(PipelineError, match=r"node 'sum' binds unknown output port\(s\) 'a'"):
        Node("sum", Add(), outputs={"a": "x"})


def test_node_names_must_be_safe_folder_names():
    for bad in ["", "a/b", "..", ".hidden", "sp ace"]:
        with pytest.raises(PipelineError):
            Node(bad, Copy())


def test_missing_producer_names_node_and_artifact():
    with pytest.raises(PipelineError) as err:
        Pipeline([Node("fill", Copy(), inputs={"a": "sdf"})], sources=["mesh"])
    assert "node 'fill' needs artifact 'sdf' which no node produces and is not a source" in str(err.value)


def test_two_producers_name_both_nodes_and_the_artifact():
    with pytest.raises(PipelineError) as err:
        Pipeline([Node("one", Copy()), Node("two", Copy())], sources=["a"])
    msg = str(err.value)
    assert "'out'" in msg and "'one'" in msg and "'two'" in msg


def test_producing_a_source_is_an_error():
    with pytest.raises(PipelineError, match="'a' is a source and is also produced by node 'c'"):
        Pipeline([Node("c", Copy(), outputs={"out": "a"})], sources=["a"])


def test_duplicate_node_names():
    with pytest.raises(PipelineError, match="duplicate node name.*'c'"):
        Pipeline([Node("c", Copy()), Node("c", Copy(), outputs={"out": "o2"})], sources=["a"])


def test_cycle_lists_its_nodes_and_artifacts():
    nodes = [
        Node("p", Copy(), inputs={"a": "x"}, outputs={"out": "y"}),
        Node("q", Copy(), inputs={"a": "y"}, outputs={"out": "z"}),
        Node("r", Copy(), inputs={"a": "z"}, outputs={"out": "x"}),
        Node("s", Copy(), inputs={"a": "src"}, outputs={"out": "t"}),
    ]
    with pytest.raises(PipelineError) as err:
        Pipeline(nodes, sources=["src"])
    msg = str(err.value)
    assert msg.startswith("cycle between nodes")
    for name in ["'p'", "'q'", "'r'", "'x'", "'y'", "'z'"]:
        assert name in msg
    assert "'s'" not in msg


def test_self_loop_is_a_cycle():
    with pytest.raises(PipelineError, match="cycle.*'loop'"):
        Pipeline([Node("loop", Copy(), inputs={"a": "x"}, outputs={"out": "x"})])


def chain():
    # src -> first(u) -> second(v) ; src -> side(w) ; (v, w) -> join(j)
    return Pipeline(
        [
            Node("join", Add(), inputs={"a": "v", "b": "w"}, outputs={"out": "j"}),
            Node("second", Copy(), inputs={"a": "u"}, outputs={"out": "v"}),
            Node("side", Copy(), inputs={"a": "src"}, outputs={"out": "w"}),
            Node("first", Copy(), inputs={"a": "src"}, outputs={"out": "u"}),
        ],
        sources=["src"],
    )


def test_topological_order_breaks_ties_by_given_order():
    p = chain()
    assert names(p) == ["side", "first", "second", "join"]
    assert names(p) == names(chain())  # deterministic
    assert p.nodes[0].name == "join"  # given order kept
    assert p.producer("v").name == "second" and p.producer("src") is None
    assert [n.name for n in p.consumers("src")] == ["side", "first"]
    assert set(p.artifacts) == {"src", "u", "v", "w", "j"}


def test_graph_is_bipartite_nodes_and_artifacts():
    g = chain().graph
    assert g.has_edge(("artifact", "src"), ("node", "first"))
    assert g.has_edge(("node", "first"), ("artifact", "u"))
    assert g.nodes[("node", "join")]["kind"] == "node"


def test_upstream_keeps_only_needed_nodes():
    p = chain()
    sub = p.upstream(["v"])
    assert names(sub) == ["first", "second"]
    assert sub.sources == ("src",)
    assert names(p.to_outputs("w")) == ["side"]
    assert names(p.to_outputs("j")) == names(p)
    src_only = p.upstream(["src"])
    assert len(src_only) == 0 and src_only.sources == ("src",)
    with pytest.raises(PipelineError, match="'nope'"):
        p.upstream(["nope"])


def test_from_nodes_takes_descendants_and_turns_cut_inputs_into_sources():
    p = chain()
    sub = p.from_nodes("second")
    assert names(sub) == ["second", "join"]
    assert set(sub.sources) == {"u", "w"}
    assert names(p.from_nodes("first", "side")) == ["side", "first", "second", "join"]
    with pytest.raises(PipelineError, match="no node named 'ghost'"):
        p.from_nodes("ghost")
