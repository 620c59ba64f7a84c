"""The ``lightsq/primitives@2`` file: deterministic writer and validating reader.

Layout (the JSON Schema is ``lightsq/io/schema/primitives@2.json``)::

    {"format": "lightsq/primitives@2",
     "frame": {"center": [cx, cy, cz], "scale": s,
               "rotation": [[f00, f01, f02], [f10, f11, f12], [f20, f21, f22]]},
     "primitives": [{"id": 0, "shape": [e1, e2], "scale": [ax, ay, az],
                     "rotation": [[r00, r01, r02], [r10, r11, r12], [r20, r21, r22]],
                     "translation": [tx, ty, tz], "stage": "fill", "category": "main"}]}

Primitives live in the normalized frame (``world = center + scale * F p``, ``F`` the
frame's rotation: its columns are the canonical axes the grid was laid along, in the
input's coordinates); the columns of a primitive's ``rotation`` are its axes. Beyond the
schema the reader checks that every rotation is orthonormal with determinant +1 (within
:data:`ROTATION_TOL`) and that ids are unique, and reports the first problem found with its
JSON path. It still reads ``lightsq/primitives@1`` files (no frame rotation: the identity).
"""

from __future__ import annotations

import json
from functools import lru_cache
from importlib import resources
from pathlib import Path

import jsonschema
import numpy as np

from lightsq.errors import InputError
from lightsq.primitives import IDENTITY, Abstraction, Frame, Primitive

FORMAT = "lightsq/primitives@2"
#: Every format the reader accepts, oldest first; the writer writes the last.
FORMATS = ("lightsq/primitives@1", FORMAT)
ROTATION_TOL = 1e-6
_KEYS = ("id", "shape", "scale", "rotation", "translation", "stage", "category")


@lru_cache(maxsize=len(FORMATS))
def schema(fmt: str = FORMAT) -> dict:
    """The JSON Schema (draft 2020-12) of format ``fmt`` (one of :data:`FORMATS`)."""
    name = fmt.split("/", 1)[1] + ".json"
    text = resources.files("lightsq.io").joinpath("schema", name).read_text("utf-8")
    return json.loads(text)


def _num(x) -> float:
    v = float(x)
    if not np.isfinite(v):
        raise ValueError(f"cannot write a non-finite number ({v}) to primitives.json")
    return v


def _dump(obj) -> str:
    # json writes floats with repr(), the shortest string that reads back exactly.
    return json.dumps(obj, ensure_ascii=True, allow_nan=False)


def dumps_primitives(abstraction: Abstraction) -> str:
    """Serialise an abstraction as ``lightsq/primitives@2`` text.

    The output is byte-identical for identical input: fixed key order, floats written
    with ``repr``, one primitive per line, a trailing newline.

    Raises
    ------
    ValueError
        If a number is NaN or infinite.
    """
    head = abstraction.frame.record()
    for v in [*head["center"], head["scale"], *np.ravel(head["rotation"])]:
        _num(v)
    lines = ["{", f'  "format": {_dump(FORMAT)},', f'  "frame": {_dump(head)},']
    rows = []
    for p in abstraction.primitives:
        rec = {
            "id": int(p.id),
            "shape": [_num(v) for v in p.shape],
            "scale": [_num(v) for v in p.scale],
            "rotation": [[_num(v) for v in row] for row in p.rotation],
            "translation": [_num(v) for v in p.translation],
            "stage": str(p.stage),
            "category": str(p.category),
        }
        rows.append("    " + _dump(rec))
    if rows:
        lines += ['  "primitives": [', ",\n".join(rows), "  ]"]
    else:
        lines.append('  "primitives": []')
    lines.append("}")
    return "\n".join(lines) + "\n"


def _where(path) -> str:
    out = ""
    for part in path:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out or "(document)"


def _explain(err: jsonschema.ValidationError) -> str:
    """One short sentence for a schema violation."""
    v, val, inst = err.validator, err.validator_value, err.instance
    if v == "exclusiveMinimum":
        return f"must be > {val} (got {inst!r})"
    if v == "exclusiveMaximum":
        return f"must be < {val} (got {inst!r})"
    if v == "minimum":
        return f"must be >= {val} (got {inst!r})"
    if v == "const":
        return f"must be {val!r} (got {inst!r})"
    if v == "enum":
        return f"must be one of {', '.join(map(repr, val))} (got {inst!r})"
    if v == "type":
        return f"must be of type {val} (got {type(inst).__name__} {inst!r})"[:200]
    if v in ("minItems", "maxItems"):
        return f"must have {'at least' if v == 'minItems' else 'at most'} {val} items (got {len(inst)})"
    if v == "required":
        missing = [k for k in val if k not in inst]
        return f"missing required key {missing[0]!r}"
    if v == "additionalProperties":
        extra = sorted(k for k in inst if k not in err.schema.get("properties", {}))
        return f"unknown key {extra[0]!r}"
    return err.message


def _sort_key(err: jsonschema.ValidationError):
    # Document order for arrays (primitives[1] before primitives[3]); keys alphabetically.
    return tuple((0, p, "") if isinstance(p, int) else (1, 0, str(p)) for p in err.absolute_path)


def _rotation_problem(rotation, where: str) -> str | None:
    R = np.asarray(rotation, dtype=np.float64)
    dev = float(np.abs(R.T @ R - np.eye(3)).max())
    if dev > ROTATION_TOL:
        return f"{where}: not orthonormal (max |R^T R - I| = {dev:.3g} > {ROTATION_TOL:g})"
    det = float(np.linalg.det(R))
    if abs(det - 1.0) > ROTATION_TOL:
        return f"{where}: determinant is {det:.6g}, must be +1 (a reflection is not a rotation)"
    return None


def document_problem(doc) -> str | None:
    """The first problem of a parsed document (its JSON path and what is wrong), or None
    when it is valid."""
    # An unknown format is judged by the newest schema, which names the format it wants.
    known = isinstance(doc, dict) and doc.get("format") in FORMATS
    validator = jsonschema.Draft202012Validator(schema(doc["format"] if known else FORMAT))
    errors = sorted(validator.iter_errors(doc), key=_sort_key)
    if errors:
        err = errors[0]
        return f"{_where(err.absolute_path)}: {_explain(err)}"
    if "rotation" in doc["frame"]:
        problem = _rotation_problem(doc["frame"]["rotation"], "frame.rotation")
        if problem:
            return problem
    seen: dict[int, int] = {}
    for i, rec in enumerate(doc["primitives"]):
        problem = _rotation_problem(rec["rotation"], f"primitives[{i}].rotation")
        if problem:
            return problem
        if rec["id"] in seen:
            return f"primitives[{i}].id: duplicate id {rec['id']} (also primitives[{seen[rec['id']]}])"
        seen[rec["id"]] = i
    return None


def _reject_constant(name: str):
    raise ValueError(f"invalid number {name}")


def loads_primitives(text: str, path="<string>") -> Abstraction:
    """Parse and validate ``primitives.json`` text (any of :data:`FORMATS`); ``path`` names
    it in errors.

    Raises
    ------
    InputError
        ``InputError(path, "primitives[3].scale[1]: must be > 0 (got -1.0)")`` for the
        first problem found.
    """
    try:
        doc = json.loads(text, parse_constant=_reject_constant)
    except json.JSONDecodeError as err:
        raise InputError(path, f"not valid JSON (line {err.lineno}, column {err.colno}: {err.msg})") from None
    except ValueError as err:  # NaN / Infinity, which JSON does not allow
        raise InputError(path, f"not valid JSON ({err})") from None
    problem = document_problem(doc)
    if problem:
        raise InputError(path, problem)
    fr = doc["frame"]
    frame = Frame(center=tuple(float(c) for c in fr["center"]), scale=float(fr["scale"]),
                  rotation=tuple(tuple(float(v) for v in row) for row in fr.get("rotation", IDENTITY)))
    prims = tuple(Primitive.make(*(rec[k] for k in _KEYS)) for rec in doc["primitives"])
    return Abstraction(frame=frame, primitives=prims)


def load_primitives(path) -> Abstraction:
    """Read and validate a ``primitives.json`` file (see :func:`loads_primitives`)."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError(path, "file not found") from None
    except (OSError, UnicodeDecodeError) as err:
        raise InputError(path, f"could not read the file ({err.__class__.__name__})") from None
    return loads_primitives(text, path)
