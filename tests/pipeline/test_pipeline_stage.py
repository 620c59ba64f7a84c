"""Keys and the Stage base class."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np
import pytest

from lightsq.pipeline import Key, Node, PipelineError, Stage

X = Key("x", np.ndarray, "an input")
Y = Key("y", np.ndarray)
N = Key("n", (int, float))


@dataclass(frozen=True)
class Inner:
    a: int
    b: tuple[float, ...]


@dataclass(frozen=True)
class Scale(Stage):
    inputs = (X,)
    outputs = (Y,)
    version = 3
    factor: float = 2.0
    axes: tuple[int, ...] = (0, 1)
    inner: Inner = Inner(1, (0.5, 1.5))
    threads: int = field(default=4, metadata={"cache": False})

    def __call__(self, x):
        return {"y": x * self.factor}


def test_key_validates_name_and_type():
    assert N.accepts(3) and N.accepts(2.5) and not N.accepts("3")
    assert N.type_name() == "int | float"
    with pytest.raises(ValueError, match="identifier"):
        Key("not a name", int)
    with pytest.raises(ValueError, match="identifier"):
        Key("class", int)
    with pytest.raises(TypeError, match="class"):
        Key("k", "int")


def test_classvars_are_not_fields_and_params_are_jsonable():
    assert [f.name for f in dataclasses.fields(Scale)] == ["factor", "axes", "inner", "threads"]
    p = Scale(factor=3.0).params()
    assert p == {
        "factor": 3.0,
        "axes": [0, 1],
        "inner": {"__type__": f"{__name__}:Inner", "a": 1, "b": [0.5, 1.5]},
    }
    assert "threads" not in p  # metadata={"cache": False}
    assert Scale.implementation() == f"{__name__}.Scale"
    assert Scale.input_ports() == ("x",) and Scale.output_ports() == ("y",)
    out = Scale(factor=3.0)(x=np.ones(2))
    assert set(out) == {"y"} and np.array_equal(out["y"], [3.0, 3.0])


def test_numpy_params_become_python_numbers():
    @dataclass(frozen=True)
    class P(Stage):
        outputs = (Y,)
        version = 1
        a: object = np.float32(0.5)
        b: object = np.int64(7)

    assert P().params() == {"a": 0.5, "b": 7}
    assert type(P().params()["b"]) is int


def test_duplicate_port_names_are_rejected():
    with pytest.raises(ValueError, match="duplicate inputs port name.*'x'"):

        class Bad(Stage):
            inputs = (X, Key("x", int))
            outputs = (Y,)


def test_ports_must_be_keys_and_version_an_int():
    with pytest.raises(TypeError, match="Key"):

        class Bad(Stage):
            outputs = ("y",)

    with pytest.raises(TypeError, match="version"):

        class Bad2(Stage):
            outputs = (Y,)
            version = "1"


def test_annotated_inputs_would_become_a_field_and_is_rejected():
    with pytest.raises(TypeError, match="'inputs' is annotated as a field"):

        class Bad(Stage):
            inputs: tuple = (X,)

    class Fine(Stage):  # ClassVar annotations are allowed
        inputs: ClassVar[tuple[Key, ...]] = (X,)
        outputs = (Y,)


def test_stage_must_be_a_frozen_dataclass_to_be_placed():
    class Plain(Stage):
        outputs = (Y,)

    @dataclass
    class Mutable(Stage):
        outputs = (Y,)

    with pytest.raises(PipelineError, match="node 'p'.*@dataclass"):
        Node("p", Plain())
    with pytest.raises(PipelineError, match="node 'm'.*frozen"):
        Node("m", Mutable())
