"""Lossless, pickle-free serialisation of artifact values, value hashing and freezing.

Supported values (recursively): ``None``, ``bool``, ``int``, ``float`` (nan/inf too),
``str``, ``bytes``, numpy arrays (any non-object dtype), numpy scalars, ``list``,
``tuple``, ``dict`` with ``str`` keys, and frozen dataclasses importable as
``module:QualName``. Types are matched exactly: a subclass of ``int`` or ``dict`` is
refused rather than silently turned into its base (the exception: an ``ndarray`` subclass
such as ``memmap`` is stored, and comes back, as a plain array).

:func:`encode` splits a value into a JSON-able structure and a dict of named arrays;
:func:`decode` reverses it, returning read-only arrays.
"""

from __future__ import annotations

import base64
import dataclasses
import hashlib
import importlib
import math
import struct
from typing import Any

import numpy as np

__all__ = ["encode", "decode", "hash_value", "freeze", "dataclass_path", "import_dataclass"]


def dataclass_path(cls: type) -> str:
    """``"module:QualName"`` of a frozen dataclass that :func:`import_dataclass` can find."""
    if not cls.__dataclass_params__.frozen:  # type: ignore[attr-defined]
        raise TypeError(f"dataclass {cls.__module__}.{cls.__qualname__} is not frozen; only frozen dataclasses are supported")
    if "<locals>" in cls.__qualname__:
        raise TypeError(f"dataclass {cls.__qualname__} is defined inside a function and cannot be re-imported")
    return f"{cls.__module__}:{cls.__qualname__}"


def import_dataclass(path: str) -> type:
    module, _, qualname = path.partition(":")
    obj: Any = importlib.import_module(module)
    for part in qualname.split("."):
        obj = getattr(obj, part)
    if not (isinstance(obj, type) and dataclasses.is_dataclass(obj)):
        raise TypeError(f"{path} is not a dataclass")
    return obj


def _is_dataclass_instance(value: Any) -> bool:
    return dataclasses.is_dataclass(value) and not isinstance(value, type)


def _check_array(value: np.ndarray, where: str) -> None:
    if value.dtype.hasobject:
        raise TypeError(f"{where}: arrays of dtype {value.dtype} hold Python objects and are not supported")


# -- encode / decode -------------------------------------------------------------------
def encode(value: Any, where: str = "value") -> tuple[Any, dict[str, np.ndarray]]:
    """Split ``value`` into ``(structure, arrays)``; ``structure`` is plain JSON data.

    Raises ``TypeError`` naming the offending place (e.g. ``value['sq'].axes[2]``) for an
    unsupported type.
    """
    arrays: dict[str, np.ndarray] = {}

    def add(arr: np.ndarray) -> str:
        name = f"a{len(arrays)}"
        arrays[name] = arr
        return name

    def enc(v: Any, at: str) -> Any:
        t = type(v)
        if v is None or t is bool or t is int or t is str:
            return v
        if t is float:
            return v if math.isfinite(v) else {"$float": repr(v)}
        if t is bytes:
            return {"$bytes": base64.b64encode(v).decode("ascii")}
        if isinstance(v, np.ndarray):  # subclasses (memmap...) come back as plain arrays
            _check_array(v, at)
            return {"$array": add(np.asarray(v))}
        if isinstance(v, np.generic):
            arr = np.asarray(v)
            _check_array(arr, at)
            return {"$scalar": add(arr)}
        if t is list:
            return [enc(x, f"{at}[{i}]") for i, x in enumerate(v)]
        if t is tuple:
            return {"$tuple": [enc(x, f"{at}[{i}]") for i, x in enumerate(v)]}
        if t is dict:
            out = {}
            for k, x in v.items():
                if type(k) is not str:
                    raise TypeError(f"{at}: dict keys must be str, got {k!r}")
                out[k] = enc(x, f"{at}[{k!r}]")
            return {"$dict": out}
        if _is_dataclass_instance(v):
            try:
                path = dataclass_path(t)
            except TypeError as exc:
                raise TypeError(f"{at}: {exc}") from None
            fields = {f.name: enc(getattr(v, f.name), f"{at}.{f.name}") for f in dataclasses.fields(v)}
            return {"$dataclass": path, "fields": fields}
        raise TypeError(f"{at}: cannot serialise a value of type {t.__module__}.{t.__qualname__}")

    return enc(value, where), arrays


def decode(structure: Any, arrays: dict[str, np.ndarray]) -> Any:
    """Rebuild a value from :func:`encode`'s output. Arrays come back read-only."""

    def array(name: str) -> np.ndarray:
        arr = arrays[name]
        if not isinstance(arr, np.ndarray):
            raise ValueError(f"array {name!r} is not an ndarray")
        arr.flags.writeable = False
        return arr

    def dec(s: Any) -> Any:
        if s is None or isinstance(s, (bool, int, float, str)):
            return s
        if isinstance(s, list):
            return [dec(x) for x in s]
        if not isinstance(s, dict) or len(s) not in (1, 2):
            raise ValueError(f"malformed structure {s!r:.80}")
        if "$float" in s:
            return float(s["$float"])
        if "$bytes" in s:
            return base64.b64decode(s["$bytes"].encode("ascii"), validate=True)
        if "$array" in s:
            return array(s["$array"])
        if "$scalar" in s:
            return array(s["$scalar"])[()]
        if "$tuple" in s:
            return tuple(dec(x) for x in s["$tuple"])
        if "$dict" in s:
            return {k: dec(x) for k, x in s["$dict"].items()}
        if "$dataclass" in s:
            cls = import_dataclass(s["$dataclass"])
            values = {k: dec(x) for k, x in s["fields"].items()}
            fields = {f.name: f for f in dataclasses.fields(cls)}
            if set(values) != set(fields):
                raise ValueError(f"{s['$dataclass']}: stored fields {sorted(values)} != class fields {sorted(fields)}")
            obj = cls(**{k: v for k, v in values.items() if fields[k].init})
            for k, v in values.items():
                if not fields[k].init:
                    object.__setattr__(obj, k, v)
            return obj
        raise ValueError(f"malformed structure {s!r:.80}")

    return dec(structure)


# -- hashing ---------------------------------------------------------------------------
def _dtype_tag(dtype: np.dtype) -> bytes:
    descr = dtype.descr if dtype.fields is not None else dtype.str
    return repr(descr).encode()


def hash_value(value: Any) -> str:
    """sha256 hex digest of a value, stable across processes and machines.

    Arrays contribute their dtype, shape and C-order bytes, so memory layout does not
    matter but dtype does (float32 and float64 with equal values differ). Containers and
    dataclasses contribute their types, so ``[1]`` and ``(1,)`` differ; dict order counts.
    Raises ``TypeError`` for the types :func:`encode` refuses.
    """
    h = hashlib.sha256()

    def chunk(tag: bytes, payload: bytes = b"") -> None:
        h.update(tag)
        h.update(struct.pack("<Q", len(payload)))
        h.update(payload)

    def walk(v: Any, at: str) -> None:
        t = type(v)
        if v is None:
            chunk(b"N")
        elif t is bool:
            chunk(b"B", b"1" if v else b"0")
        elif t is int:
            chunk(b"I", str(v).encode())
        elif t is float:
            chunk(b"F", struct.pack("<d", v) if not math.isnan(v) else b"nan")
        elif t is str:
            chunk(b"S", v.encode("utf-8", "surrogatepass"))
        elif t is bytes:
            chunk(b"Y", v)
        elif isinstance(v, (np.ndarray, np.generic)):
            arr = np.asarray(v)
            _check_array(arr, at)
            chunk(b"A" if isinstance(v, np.ndarray) else b"G", _dtype_tag(arr.dtype))
            chunk(b"s", repr(tuple(arr.shape)).encode())
            data = np.ascontiguousarray(arr).reshape(-1)
            h.update(struct.pack("<Q", data.nbytes))
            if data.nbytes:
                h.update(data.view(np.uint8))
        elif t is list or t is tuple:
            chunk(b"L" if t is list else b"T", str(len(v)).encode())
            for i, x in enumerate(v):
                walk(x, f"{at}[{i}]")
        elif t is dict:
            chunk(b"D", str(len(v)).encode())
            for k, x in v.items():
                if type(k) is not str:
                    raise TypeError(f"{at}: dict keys must be str, got {k!r}")
                chunk(b"k", k.encode("utf-8", "surrogatepass"))
                walk(x, f"{at}[{k!r}]")
        elif _is_dataclass_instance(v):
            fields = dataclasses.fields(v)
            chunk(b"C", f"{t.__module__}:{t.__qualname__}".encode())
            chunk(b"n", str(len(fields)).encode())
            for f in fields:
                chunk(b"f", f.name.encode())
                walk(getattr(v, f.name), f"{at}.{f.name}")
        else:
            raise TypeError(f"{at}: cannot hash a value of type {t.__module__}.{t.__qualname__}")

    walk(value, "value")
    return h.hexdigest()


# -- freezing --------------------------------------------------------------------------
def freeze(value: Any) -> Any:
    """Mark every numpy array in ``value`` read-only, in place, and return ``value``.

    Walks lists, tuples, dicts and dataclasses (whose arrays get their flags set; the
    dataclass itself is not rebuilt). Containers stay the same objects. Values of other
    types are left alone.
    """
    seen: set[int] = set()

    def walk(v: Any) -> None:
        if isinstance(v, np.ndarray):
            v.flags.writeable = False
            return
        if isinstance(v, (str, bytes, int, float, np.generic)) or v is None:
            return
        if id(v) in seen:
            return
        seen.add(id(v))
        if isinstance(v, (list, tuple)):
            for x in v:
                walk(x)
        elif isinstance(v, dict):
            for x in v.values():
                walk(x)
        elif _is_dataclass_instance(v):
            for f in dataclasses.fields(v):
                walk(getattr(v, f.name))

    walk(value)
    return value
