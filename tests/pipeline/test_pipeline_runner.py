"""Running pipelines: caching, invalidation, read-only data, errors, targets, metadata."""

from __future__ import annotations

import json
import logging
from collections import Counter
from dataclasses import dataclass

import numpy as np
import pytest

from lightsq.pipeline import Cache, Key, Node, Pipeline, PipelineError, Stage, StageError, run

X = Key("x", np.ndarray)
Y = Key("y", np.ndarray)
A = Key("a", np.ndarray)
B = Key("b", np.ndarray)

CALLS: Counter = Counter()  # label -> number of executions


@dataclass(frozen=True)
class Mul(Stage):
    inputs = (X,)
    outputs = (Y,)
    version = 1
    label: str = ""
    factor: float = 2.0

    def __call__(self, x):
        CALLS[self.label] += 1
        return {"y": x * self.factor}


@dataclass(frozen=True)
class Sum(Stage):
    inputs = (A, B)
    outputs = (Y,)
    version = 1
    label: str = ""

    def __call__(self, a, b):
        CALLS[self.label] += 1
        return {"y": a + b}


def make(inc=1.0, side=3.0):
    # x -> double(a) -> inc(b) ; w -> side(s) ; (b, s) -> join(out)
    return Pipeline(
        [
            Node("double", Mul("double", 2.0), outputs={"y": "a"}),
            Node("inc", Mul("inc", inc), inputs={"x": "a"}, outputs={"y": "b"}),
            Node("side", Mul("side", side), inputs={"x": "w"}, outputs={"y": "s"}),
            Node("join", Sum("join"), inputs={"a": "b", "b": "s"}, outputs={"y": "out"}),
        ],
        sources=["x", "w"],
    )


def sources(w=1.0):
    return {"x": np.arange(3.0), "w": np.full(3, w)}


@pytest.fixture(autouse=True)
def _reset():
    CALLS.clear()


def test_rebinding_lets_one_stage_class_serve_several_nodes():
    r = run(make(), sources())
    assert np.array_equal(r["a"], [0, 2, 4])
    assert np.array_equal(r["b"], [0, 2, 4])
    assert np.array_equal(r["s"], [3, 3, 3])
    assert np.array_equal(r["out"], [3, 5, 7])
    assert set(r.artifacts) == {"x", "w", "a", "b", "s", "out"}
    assert CALLS == {"double": 1, "inc": 1, "side": 1, "join": 1}
    assert r.ran() == ["double", "inc", "side", "join"] and r.cache_hits() == []


def test_second_run_is_served_from_the_cache(tmp_path):
    cache = Cache(tmp_path)
    first = run(make(), sources(), cache=cache)
    CALLS.clear()
    second = run(make(), sources(), cache=cache)
    assert CALLS == {}
    assert second.cache_hits() == ["double", "inc", "side", "join"]
    assert np.array_equal(second["out"], first["out"])
    assert [r.key for r in second.records] == [r.key for r in first.records]
    assert not second["out"].flags.writeable


def test_without_cache_everything_runs_each_time_with_the_same_keys():
    k1 = [r.key for r in run(make(), sources()).records]
    k2 = [r.key for r in run(make(), sources()).records]
    assert CALLS == {"double": 2, "inc": 2, "side": 2, "join": 2}
    assert k1 == k2


def test_changing_a_parameter_reruns_that_node_and_its_descendants(tmp_path):
    cache = Cache(tmp_path)
    run(make(), sources(), cache=cache)
    CALLS.clear()
    r = run(make(inc=10.0), sources(), cache=cache)
    assert CALLS == {"inc": 1, "join": 1}
    assert r.cache_hits() == ["double", "side"]
    assert np.array_equal(r["out"], [3, 23, 43])


def test_changing_a_source_reruns_its_dependants_only(tmp_path):
    cache = Cache(tmp_path)
    run(make(), sources(), cache=cache)
    CALLS.clear()
    r = run(make(), sources(w=2.0), cache=cache)
    assert CALLS == {"side": 1, "join": 1}
    assert np.array_equal(r["out"], [6, 8, 10])
    CALLS.clear()
    run(make(), {"x": np.arange(3.0), "w": np.full(3, 1.0, dtype=np.float32)}, cache=cache)
    assert CALLS == {"side": 1, "join": 1}  # same values, other dtype: another source key


def test_bumping_a_version_reruns(tmp_path, monkeypatch):
    cache = Cache(tmp_path)
    run(make(), sources(), cache=cache)
    CALLS.clear()
    monkeypatch.setattr(Sum, "version", 2)
    run(make(), sources(), cache=cache)
    assert CALLS == {"join": 1}


def test_targets_run_only_the_needed_nodes():
    r = run(make(), {"x": np.arange(3.0)}, targets=["b"])
    assert CALLS == {"double": 1, "inc": 1}
    assert set(r.artifacts) == {"x", "a", "b"}
    with pytest.raises(PipelineError, match="'w'"):
        run(make(), {"x": np.arange(3.0)}, targets=["out"])


def test_source_problems_are_pipeline_errors():
    with pytest.raises(PipelineError, match="unknown source.*'typo'"):
        run(make(), {**sources(), "typo": 1})
    with pytest.raises(PipelineError, match=r"source\(s\) 'w' not given"):
        run(make(), {"x": np.arange(3.0)})
    with pytest.raises(PipelineError, match="source 'w' is a list but node 'side' port 'x' expects ndarray"):
        run(make(), {"x": np.arange(3.0), "w": [1.0]})


@dataclass(frozen=True)
class InPlace(Stage):
    inputs = (X,)
    outputs = (Y,)
    version = 1

    def __call__(self, x):
        x += 1
        return {"y": x}


def test_inputs_are_readonly_and_writing_one_is_a_stage_error():
    data = np.arange(3.0)
    p = Pipeline([Node("double", Mul("double")), Node("bump", InPlace(), inputs={"x": "y"}, outputs={"y": "z"})], ["x"])
    with pytest.raises(StageError) as err:
        run(p, {"x": data})
    assert str(err.value).startswith(f"stage 'bump' ({InPlace.implementation()}) failed: ")
    assert "read-only" in str(err.value)
    assert isinstance(err.value.__cause__, ValueError)
    assert not data.flags.writeable  # sources are frozen in place
    p2 = Pipeline([Node("bump", InPlace())], ["x"])
    with pytest.raises(StageError, match="stage 'bump'"):
        run(p2, {"x": np.arange(3.0)})


@dataclass(frozen=True)
class Bad(Stage):
    inputs = (X,)
    outputs = (Y, Key("extra", int))
    version = 1
    mode: str = "type"

    def __call__(self, x):
        if self.mode == "type":
            return {"y": x.tolist(), "extra": 1}
        if self.mode == "missing":
            return {"y": x}
        if self.mode == "undeclared":
            return {"y": x, "extra": 1, "bonus": 2}
        if self.mode == "notdict":
            return x
        if self.mode == "raise":
            raise KeyError("boom")
        if self.mode == "domain":
            raise DomainError("bad mesh")
        return {"y": x, "extra": 1}


class DomainError(Exception):
    pass


@pytest.mark.parametrize(
    "mode, text",
    [
        ("type", "output port 'y' (artifact 'out') is a list, expected ndarray"),
        ("missing", "returned no value for output port(s) 'extra'"),
        ("undeclared", "returned undeclared output port(s) 'bonus'"),
        ("notdict", "returned a numpy.ndarray, expected a dict"),
        ("raise", "KeyError: 'boom'"),
    ],
)
def test_bad_outputs_and_exceptions_name_the_node_and_port(mode, text):
    p = Pipeline([Node("check", Bad(mode), outputs={"y": "out"})], ["x"])
    with pytest.raises(StageError) as err:
        run(p, {"x": np.arange(2.0)})
    assert str(err.value).startswith(f"stage 'check' ({Bad.implementation()}) failed: ")
    assert text in str(err.value)


def test_passthrough_exceptions_are_not_wrapped():
    p = Pipeline([Node("check", Bad("domain"))], ["x"])
    with pytest.raises(DomainError, match="bad mesh"):
        run(p, {"x": np.arange(2.0)}, passthrough=(DomainError,))
    with pytest.raises(StageError):
        run(p, {"x": np.arange(2.0)})


def test_meta_json_holds_the_recipe(tmp_path):
    cache = Cache(tmp_path)
    r = run(make(), sources(), cache=cache)
    rec = {x.name: x for x in r.records}["inc"]
    meta = json.loads((tmp_path / "inc" / rec.key / "meta.json").read_text())
    assert meta["node"] == "inc" and meta["key"] == rec.key
    assert meta["implementation"] == Mul.implementation() and meta["version"] == 1
    assert meta["params"] == {"label": "inc", "factor": 1.0}
    assert meta["inputs"] == {"x": r.keys["a"]} and meta["input_artifacts"] == {"x": "a"}
    from lightsq.pipeline import hash_value

    assert meta["outputs"]["y"] == {"artifact": "b", "hash": r.keys["b"]}
    assert r.keys["b"] == hash_value(r["b"])                 # keys are content keys
    assert meta["seconds"] >= 0 and meta["created"]
    assert Cache.cache_key(meta["node"], meta["implementation"], meta["version"], meta["params"], meta["inputs"]) == rec.key


def test_corrupt_entry_is_recomputed(tmp_path, caplog):
    cache = Cache(tmp_path)
    r = run(make(), sources(), cache=cache)
    key = {x.name: x.key for x in r.records}["side"]
    (tmp_path / "side" / key / "artifacts.npz").write_bytes(b"not a zip")
    CALLS.clear()
    with caplog.at_level(logging.WARNING, logger="lightsq.pipeline"):
        again = run(make(), sources(), cache=cache)
    assert CALLS == {"side": 1}
    assert "corrupt" in caplog.text
    assert np.array_equal(again["out"], r["out"])
    CALLS.clear()
    run(make(), sources(), cache=cache)
    assert CALLS == {}  # the recomputed entry was stored


def test_stray_temp_dir_does_not_count_as_an_entry(tmp_path):
    cache = Cache(tmp_path)
    key = run(make(), sources(), targets=["a"]).records[0].key
    stray = tmp_path / "double" / f".tmp-{key}-1-dead"
    stray.mkdir(parents=True)
    (stray / "meta.json").write_text(json.dumps({"key": key}))
    r = run(make(), sources(), cache=cache, targets=["a"])
    assert r.cache_hits() == []
    assert CALLS["double"] == 2


def test_events_and_log_lines(tmp_path, caplog):
    cache = Cache(tmp_path)
    seen = []
    with caplog.at_level(logging.INFO, logger="lightsq.pipeline"):
        run(make(), sources(), cache=cache, on_event=seen.append)
        r = run(make(), sources(), cache=cache, on_event=seen.append)
    assert [e.name for e in seen] == ["double", "inc", "side", "join"] * 2
    assert [e.cached for e in seen] == [False] * 4 + [True] * 4
    assert set(r.seconds_by_node()) == {"double", "inc", "side", "join"}
    assert "inc: ran in " in caplog.text
    assert f"inc: cached (key {r.records[1].key[:12]}…)" in caplog.text


def test_each_node_is_announced_before_it_runs_with_its_position():
    seen = []
    run(make(), sources(), on_start=lambda name, i, n: seen.append(("start", name, i, n)),
        on_event=lambda record: seen.append(("end", record.name)))
    starts = [s for s in seen if s[0] == "start"]
    assert [s[2:] for s in starts] == [(1, 4), (2, 4), (3, 4), (4, 4)]
    for name in ("double", "inc", "side", "join"):
        assert seen.index(("end", name)) == seen.index(next(s for s in starts if s[1] == name)) + 1
    only = []
    run(make(), sources(), targets=["a"], on_start=lambda name, i, n: only.append((name, i, n)))
    assert only == [("double", 1, 1)]


def _chain(factor):
    return Pipeline([Node("double", Mul("double", factor), outputs={"y": "a"}),
                     Node("inc", Mul("inc", 1.0), inputs={"x": "a"}, outputs={"y": "b"})],
                    sources=["x"])


def test_a_rerun_that_returns_the_same_value_leaves_its_descendants_cached(tmp_path):
    cache = Cache(tmp_path)
    zeros = {"x": np.zeros(3)}
    run(_chain(2.0), zeros, cache=cache)
    same = run(_chain(3.0), zeros, cache=cache)     # another factor, the same zeros out
    assert same.ran() == ["double"] and same.cache_hits() == ["inc"] and CALLS["inc"] == 1
    ones = {"x": np.ones(3)}
    run(_chain(2.0), ones, cache=cache)
    other = run(_chain(3.0), ones, cache=cache)     # here the factor shows: inc reruns
    assert other.ran() == ["double", "inc"] and np.array_equal(other["b"], [3.0, 3.0, 3.0])


def test_an_entry_without_content_hashes_is_recomputed_once_and_replaced(tmp_path):
    cache = Cache(tmp_path)
    first = run(_chain(2.0), {"x": np.ones(3)}, cache=cache)
    key = {r.name: r.key for r in first.records}["inc"]
    path = tmp_path / "inc" / key / "meta.json"
    meta = json.loads(path.read_text())
    del meta["outputs"]["y"]["hash"]
    path.write_text(json.dumps(meta))
    again = run(_chain(2.0), {"x": np.ones(3)}, cache=cache)
    assert again.ran() == ["inc"] and again.keys == first.keys
    third = run(_chain(2.0), {"x": np.ones(3)}, cache=cache)
    assert third.ran() == [] and CALLS["inc"] == 2


@dataclass(frozen=True)
class Unhashable(Stage):
    inputs = (X,)
    outputs = (Key("s", object),)
    version = 1

    def __call__(self, x):
        return {"s": {1, 2}}


def test_an_output_that_cannot_be_hashed_is_a_stage_error():
    p = Pipeline([Node("bad", Unhashable())], sources=["x"])
    with pytest.raises(StageError, match="output port 's' cannot be hashed"):
        run(p, {"x": np.arange(3.0)})
