"""The on-disk cache: keys, layout, atomic writes, damaged entries."""

from __future__ import annotations

import json
import logging
from dataclasses import dataclass

import numpy as np
import pytest

from lightsq.pipeline import Cache

RECIPE = dict(node_name="fill", implementation="m.Fill", version=1, params={"a": 1}, input_keys={"x": "k1"})


@dataclass(frozen=True)
class Box:
    lo: np.ndarray
    hi: np.ndarray


def outputs():
    return {"y": np.arange(4.0), "box": Box(np.zeros(3), np.ones(3)), "n": 3, "label": ("a", None)}


def test_cache_key_is_the_hash_of_exactly_the_recipe():
    k = Cache.cache_key(**RECIPE)
    assert len(k) == 64 and k == Cache.cache_key(**RECIPE)
    assert Cache.describe(**RECIPE) == {
        "node": "fill",
        "implementation": "m.Fill",
        "version": 1,
        "params": {"a": 1},
        "inputs": {"x": "k1"},
    }
    changed = [
        {**RECIPE, "node_name": "fill2"},
        {**RECIPE, "implementation": "m.Other"},
        {**RECIPE, "version": 2},
        {**RECIPE, "params": {"a": 2}},
        {**RECIPE, "input_keys": {"x": "k2"}},
        {**RECIPE, "input_keys": {"z": "k1"}},
    ]
    assert len({Cache.cache_key(**r) for r in changed} | {k}) == len(changed) + 1
    # dict order of params does not matter (canonical JSON sorts keys)
    a = Cache.cache_key(**{**RECIPE, "params": {"p": 1, "q": 2}})
    b = Cache.cache_key(**{**RECIPE, "params": {"q": 2, "p": 1}})
    assert a == b


def test_put_then_get_roundtrips_and_lays_out_files(tmp_path):
    cache = Cache(tmp_path)
    key = Cache.cache_key(**RECIPE)
    assert cache.get("fill", key) is None
    entry = cache.put("fill", key, outputs(), {"node": "fill", "seconds": 0.5})
    assert entry == tmp_path / "fill" / key
    assert sorted(p.name for p in entry.iterdir()) == ["artifacts.npz", "meta.json", "values.json"]
    assert [p.name for p in (tmp_path / "fill").iterdir()] == [key]  # temp dir gone
    meta = json.loads((entry / "meta.json").read_text())
    assert meta["key"] == key and meta["seconds"] == 0.5 and "created" in meta
    got = cache.get("fill", key)
    assert list(got) == ["y", "box", "n", "label"]
    assert np.array_equal(got["y"], np.arange(4.0)) and not got["y"].flags.writeable
    assert isinstance(got["box"], Box) and np.array_equal(got["box"].hi, np.ones(3))
    assert got["n"] == 3 and got["label"] == ("a", None)
    assert cache.keys("fill") == [key] and ("fill", key) in cache


def test_put_when_entry_exists_keeps_the_first(tmp_path):
    cache = Cache(tmp_path)
    key = Cache.cache_key(**RECIPE)
    cache.put("fill", key, {"y": 1}, {})
    cache.put("fill", key, {"y": 2}, {})  # a parallel run finished second
    assert cache.get("fill", key) == {"y": 1}
    assert [p.name for p in (tmp_path / "fill").iterdir()] == [key]


def test_unencodable_output_fails_before_writing(tmp_path):
    cache = Cache(tmp_path)
    with pytest.raises(TypeError, match=r"outputs of node 'fill'\['y'\]"):
        cache.put("fill", "k" * 64, {"y": {1, 2}}, {})
    assert not (tmp_path / "fill" / ("k" * 64)).exists()


def test_stray_temp_dir_is_never_an_entry(tmp_path):
    cache = Cache(tmp_path)
    key = Cache.cache_key(**RECIPE)
    tmp = tmp_path / "fill" / f".tmp-{key}-123-abcd"
    tmp.mkdir(parents=True)
    (tmp / "values.json").write_text("{")  # half written
    assert cache.get("fill", key) is None
    assert cache.keys("fill") == []
    cache.put("fill", key, {"y": 1}, {})
    assert cache.get("fill", key) == {"y": 1}


@pytest.mark.parametrize("damage", ["meta.json", "values.json", "artifacts.npz", "missing-npz", "wrong-key"])
def test_damaged_entry_is_a_logged_miss_and_can_be_rewritten(tmp_path, caplog, damage):
    cache = Cache(tmp_path)
    key = Cache.cache_key(**RECIPE)
    entry = cache.put("fill", key, outputs(), {})
    if damage == "missing-npz":
        (entry / "artifacts.npz").unlink()
    elif damage == "wrong-key":
        meta = json.loads((entry / "meta.json").read_text())
        (entry / "meta.json").write_text(json.dumps({**meta, "key": "0" * 64}))
    else:
        (entry / damage).write_bytes(b"\x00garbage")
    with caplog.at_level(logging.WARNING, logger="lightsq.pipeline"):
        assert cache.get("fill", key) is None
    assert "corrupt cache entry" in caplog.text
    assert not entry.exists()  # moved aside so the recompute can be stored
    cache.put("fill", key, {"y": 7}, {})
    assert cache.get("fill", key) == {"y": 7}


def test_names_must_be_safe(tmp_path):
    cache = Cache(tmp_path)
    with pytest.raises(ValueError):
        cache.get("../etc", "k")
    with pytest.raises(ValueError):
        cache.get("fill", "../../x")
