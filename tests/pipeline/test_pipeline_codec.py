"""Codec round-trips, value hashing and freezing."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from dataclasses import dataclass, field

import numpy as np
import pytest

from lightsq.pipeline import freeze, hash_value
from lightsq.pipeline.codec import decode, encode


@dataclass(frozen=True)
class Leaf:
    name: str
    values: np.ndarray
    pair: tuple[int, int] = (1, 2)


@dataclass(frozen=True)
class Tree:
    leaves: tuple[Leaf, ...]
    meta: dict
    derived: int = field(init=False, default=0)

    def __post_init__(self):
        object.__setattr__(self, "derived", len(self.leaves))


def roundtrip(value):
    structure, arrays = encode(value)
    text = json.dumps(structure, allow_nan=False)  # plain, strict JSON
    return decode(json.loads(text), {k: np.array(v) for k, v in arrays.items()})


def same(a, b):
    """Deep equality that also checks exact types, dtypes and shapes."""
    assert type(a) is type(b), (a, b)
    if isinstance(a, np.ndarray):
        assert a.dtype == b.dtype and a.shape == b.shape
        assert np.array_equal(a, b, equal_nan=a.dtype.kind in "fc")
    elif isinstance(a, float) and math.isnan(a):
        assert math.isnan(b)
    elif isinstance(a, (list, tuple)):
        assert len(a) == len(b)
        for x, y in zip(a, b):
            same(x, y)
    elif isinstance(a, dict):
        assert list(a) == list(b)
        for k in a:
            same(a[k], b[k])
    elif hasattr(a, "__dataclass_fields__"):
        for k in a.__dataclass_fields__:
            same(getattr(a, k), getattr(b, k))
    else:
        assert a == b


SCALARS = [None, True, False, 0, -7, 2**80, 1.5, -0.0, math.inf, -math.inf, math.nan, "", "héllo", b"\x00\xff"]
ARRAYS = [
    np.arange(6, dtype=np.float32).reshape(2, 3),
    np.arange(6, dtype=np.int16).reshape(3, 2).T,  # not C-contiguous
    np.array([True, False, True]),
    np.zeros((0, 3), dtype=np.uint8),
    np.array(3.5),  # 0-d
    np.array([1 + 2j], dtype=np.complex64),
    np.array([np.nan, 1.0]),
    np.array(["ab", "c"]),
]
NP_SCALARS = [np.float32(0.25), np.int64(-3), np.bool_(True), np.uint8(200)]


@pytest.mark.parametrize("value", SCALARS + ARRAYS + NP_SCALARS, ids=repr)
def test_roundtrip_leaves(value):
    back = roundtrip(value)
    same(value, back)
    if isinstance(value, (np.ndarray, np.generic)):
        assert back.dtype == value.dtype
    if isinstance(value, float):
        assert math.copysign(1, back) == math.copysign(1, value)


def test_roundtrip_containers_keep_tuple_and_dict_order():
    value = {"z": (1, [2, (3,)]), "a": [], "m": {"inner": ()}, "t": ((),)}
    back = roundtrip(value)
    same(value, back)
    assert list(back) == ["z", "a", "m", "t"]
    assert isinstance(back["z"], tuple) and isinstance(back["z"][1][1], tuple)


def test_roundtrip_nested_frozen_dataclasses_with_readonly_arrays():
    tree = Tree(
        leaves=(Leaf("a", np.arange(3)), Leaf("b", np.eye(2, dtype=np.float32), (5, 6))),
        meta={"k": np.array([True])},
    )
    back = roundtrip(tree)
    assert isinstance(back, Tree) and isinstance(back.leaves[1], Leaf)
    same(tree, back)
    assert back.derived == 2
    assert not back.leaves[0].values.flags.writeable
    assert not back.meta["k"].flags.writeable
    with pytest.raises(ValueError):
        back.leaves[1].values[0, 0] = 9


def test_unsupported_values_are_refused_with_their_place():
    @dataclass
    class Mutable:
        x: int

    with pytest.raises(TypeError, match=r"value\['s'\].*set"):
        encode({"s": {1, 2}})
    @dataclass(frozen=True)
    class Local:
        x: int

    with pytest.raises(TypeError, match="not frozen"):
        encode(Mutable(1))
    with pytest.raises(TypeError, match="inside a function"):
        encode(Local(1))
    with pytest.raises(TypeError, match="keys must be str"):
        encode({1: 2})
    with pytest.raises(TypeError, match="object"):
        encode(np.array([None, 1], dtype=object))
    with pytest.raises(TypeError, match="cannot hash"):
        hash_value(object())


def test_hash_distinguishes_dtype_shape_and_container_type():
    base = np.arange(6, dtype=np.float64)
    hashes = {
        hash_value(base),
        hash_value(base.astype(np.float32)),
        hash_value(base.reshape(2, 3)),
        hash_value(base.reshape(3, 2)),
        hash_value(base[:5]),
        hash_value(list(base)),
        hash_value(tuple(base)),
        hash_value(np.float64(1.0)),
        hash_value(np.array(1.0)),
        hash_value(1.0),
        hash_value(1),
        hash_value(True),
        hash_value("1"),
        hash_value(b"1"),
    }
    assert len(hashes) == 14


def test_hash_ignores_memory_layout_and_is_deterministic():
    c = np.arange(12, dtype=np.int32).reshape(3, 4)
    f = np.asfortranarray(c)
    big = np.zeros((3, 8), dtype=np.int32)
    big[:, ::2] = c
    strided = big[:, ::2]
    assert f.flags.f_contiguous and not f.flags.c_contiguous
    assert not strided.flags.c_contiguous and not strided.flags.f_contiguous
    assert hash_value(c) == hash_value(f) == hash_value(strided)
    assert hash_value(c) != hash_value(c + 1)
    assert hash_value({"a": 1, "b": 2}) != hash_value({"b": 2, "a": 1})
    tree = Tree((Leaf("a", c),), {"x": 1.0})
    assert hash_value(tree) == hash_value(Tree((Leaf("a", f.copy()),), {"x": 1.0}))
    assert hash_value(tree) != hash_value(Tree((Leaf("b", c),), {"x": 1.0}))


def test_hash_is_stable_across_processes():
    code = (
        "import numpy as np; from lightsq.pipeline import hash_value;"
        "print(hash_value({'a': np.arange(5, dtype=np.float32), 'b': (1, 'x', None, 2.5)}))"
    )
    other = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    here = hash_value({"a": np.arange(5, dtype=np.float32), "b": (1, "x", None, 2.5)})
    assert other.stdout.strip() == here


def test_freeze_makes_every_array_readonly_in_place():
    a, b, c = np.zeros(2), np.ones(2), np.arange(2)
    value = {"x": [a, (b,)], "leaf": Leaf("l", c), "n": 3}
    assert freeze(value) is value
    assert value["x"][0] is a
    for arr in (a, b, c):
        assert not arr.flags.writeable
        with pytest.raises(ValueError):
            arr[0] = 5
