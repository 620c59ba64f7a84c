"""The :class:`Stage` base class: a parameterised function from artifacts to artifacts.

A concrete stage is a ``@dataclass(frozen=True)`` subclass. Its dataclass fields are its
parameters (they go into the cache key); the class attributes ``inputs``, ``outputs`` and
``version`` declare its ports and the version of its code::

    @dataclass(frozen=True)
    class Scale(Stage):
        inputs = (X,)
        outputs = (Y,)
        version = 1
        factor: float = 2.0

        def __call__(self, x):
            return {"y": x * self.factor}

Bump ``version`` whenever the stage's code changes what it computes: cached results of the
old version are then not reused. A field declared with ``field(metadata={"cache": False})``
(a thread count, a verbosity flag) is left out of :meth:`Stage.params` and so out of the
cache key.
"""

from __future__ import annotations

import dataclasses
import enum
import os
from typing import Any, ClassVar

import numpy as np

from .keys import Key

_DECLARED = ("inputs", "outputs", "version")


def _check_ports(cls: type, attr: str) -> None:
    keys = getattr(cls, attr)
    if not isinstance(keys, tuple):
        raise TypeError(f"stage {cls.__qualname__}: {attr} must be a tuple of Key, got {type(keys).__name__}")
    names = []
    for k in keys:
        if not isinstance(k, Key):
            raise TypeError(f"stage {cls.__qualname__}: {attr} must hold Key objects, got {k!r}")
        names.append(k.name)
    dupes = sorted({n for n in names if names.count(n) > 1})
    if dupes:
        raise ValueError(f"stage {cls.__qualname__}: duplicate {attr} port name(s) {', '.join(map(repr, dupes))}")


class Stage:
    """Base class of all stages; see the module docstring."""

    inputs: ClassVar[tuple[Key, ...]] = ()
    outputs: ClassVar[tuple[Key, ...]] = ()
    version: ClassVar[int] = 0

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        # Runs before @dataclass: an annotation on inputs/outputs/version would turn them
        # into dataclass fields (parameters), which is never what the author meant.
        annotations = cls.__dict__.get("__annotations__", {})
        for attr in _DECLARED:
            if attr in annotations and "ClassVar" not in str(annotations[attr]):
                raise TypeError(
                    f"stage {cls.__qualname__}: '{attr}' is annotated as a field; "
                    f"drop the annotation or write ClassVar[...]"
                )
        _check_ports(cls, "inputs")
        _check_ports(cls, "outputs")
        v = cls.version
        if isinstance(v, bool) or not isinstance(v, int) or v < 0:
            raise TypeError(f"stage {cls.__qualname__}: version must be a non-negative int, got {v!r}")

    # -- ports -----------------------------------------------------------------
    @classmethod
    def input_ports(cls) -> tuple[str, ...]:
        return tuple(k.name for k in cls.inputs)

    @classmethod
    def output_ports(cls) -> tuple[str, ...]:
        return tuple(k.name for k in cls.outputs)

    @classmethod
    def input_key(cls, port: str) -> Key:
        return {k.name: k for k in cls.inputs}[port]

    @classmethod
    def output_key(cls, port: str) -> Key:
        return {k.name: k for k in cls.outputs}[port]

    # -- identity --------------------------------------------------------------
    @classmethod
    def implementation(cls) -> str:
        """``"module.QualName"`` of the concrete stage class."""
        return f"{cls.__module__}.{cls.__qualname__}"

    @classmethod
    def check_definition(cls) -> None:
        """Raise ``TypeError`` unless the class is a frozen dataclass with outputs."""
        if "__dataclass_fields__" not in cls.__dict__:
            raise TypeError(f"stage {cls.implementation()} must be decorated with @dataclass(frozen=True)")
        if not cls.__dataclass_params__.frozen:  # type: ignore[attr-defined]
            raise TypeError(f"stage {cls.implementation()} must be a frozen dataclass (frozen=True)")
        fields = {f.name for f in dataclasses.fields(cls)}
        for attr in _DECLARED:
            if attr in fields:
                raise TypeError(f"stage {cls.implementation()}: '{attr}' must be a ClassVar, not a field")
        if not cls.outputs:
            raise TypeError(f"stage {cls.implementation()} declares no outputs")

    def params(self) -> dict[str, Any]:
        """The parameters (dataclass fields) as a JSON-able dict, in field order."""
        type(self).check_definition()
        out: dict[str, Any] = {}
        for f in dataclasses.fields(self):
            if not f.metadata.get("cache", True):
                continue
            try:
                out[f.name] = jsonable(getattr(self, f.name))
            except TypeError as exc:
                raise TypeError(f"stage {self.implementation()}: parameter '{f.name}': {exc}") from None
        return out

    def __call__(self, **inputs: Any) -> dict[str, Any]:
        raise NotImplementedError(f"stage {self.implementation()} does not implement __call__")


def jsonable(value: Any) -> Any:
    """Convert a parameter value to plain JSON data (dict/list/str/number/bool/None).

    Tuples and lists become lists, numpy scalars and arrays become Python numbers and
    (nested) lists, enums their value, paths strings, and a dataclass a dict of its fields
    plus ``"__type__": "module:QualName"`` so that two config classes with the same fields
    do not collide. Non-finite floats are kept (JSON ``NaN``/``Infinity``).
    """
    if value is None or isinstance(value, (bool, str)):
        return value
    if isinstance(value, enum.Enum):
        return jsonable(value.value)
    if isinstance(value, int):
        return int(value)
    if isinstance(value, float):
        return float(value)
    if isinstance(value, np.generic):
        return jsonable(value.item())
    if isinstance(value, np.ndarray):
        if value.dtype.hasobject:
            raise TypeError("object arrays are not supported as parameters")
        return jsonable(value.tolist())
    if isinstance(value, (tuple, list)):
        return [jsonable(v) for v in value]
    if isinstance(value, (set, frozenset)):
        items = [jsonable(v) for v in value]
        return sorted(items, key=repr)
    if isinstance(value, dict):
        out = {}
        for k, v in value.items():
            if not isinstance(k, str):
                raise TypeError(f"dict keys must be str, got {k!r}")
            out[k] = jsonable(v)
        return out
    if isinstance(value, os.PathLike):
        return os.fspath(value)
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        cls = type(value)
        out = {"__type__": f"{cls.__module__}:{cls.__qualname__}"}
        for f in dataclasses.fields(value):
            out[f.name] = jsonable(getattr(value, f.name))
        return out
    raise TypeError(f"cannot use a {type(value).__name__} as a parameter value")
