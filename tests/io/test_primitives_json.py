"""primitives.json: deterministic dump, schema, validating load."""

from __future__ import annotations

import json

import jsonschema
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from lightsq.errors import InputError
from lightsq.io import dumps_primitives, load_primitives
from lightsq.io.primitives_json import FORMATS, schema
from lightsq.primitives import CATEGORIES, IDENTITY, STAGES, Abstraction, Frame, Primitive

TURN = Rotation.from_euler("xyz", [30, 45, 20], degrees=True).as_matrix()


def _abstraction() -> Abstraction:
    prims = []
    for i in range(5):
        R = Rotation.from_rotvec([0.3 * i, -0.2, 0.1 * i]).as_matrix()
        prims.append(Primitive.make(
            id=10 + i, shape=(0.1 + 0.35 * i, 1.9 - 0.3 * i), scale=(0.1 * (i + 1), 0.2, 1 / 3),
            rotation=R, translation=(0.1 * i, -0.5, 2.0 / 7), stage=STAGES[i % 4],
            category=CATEGORIES[i % 3]))
    frame = Frame(center=(1.5, -0.25, 1e-3), scale=0.123456789,
                  rotation=tuple(tuple(float(v) for v in row) for row in TURN))
    return Abstraction(frame=frame, primitives=tuple(prims))


def test_dump_is_deterministic_and_valid():
    ab = _abstraction()
    text = dumps_primitives(ab)
    assert text == dumps_primitives(_abstraction())
    assert text.endswith("}\n")
    doc = json.loads(text)
    jsonschema.Draft202012Validator(schema()).validate(doc)
    assert list(doc) == ["format", "frame", "primitives"]
    assert doc["format"] == "lightsq/primitives@2"
    assert list(doc["frame"]) == ["center", "scale", "rotation"]
    np.testing.assert_array_equal(doc["frame"]["rotation"], TURN)
    assert list(doc["primitives"][0]) == ["id", "shape", "scale", "rotation", "translation", "stage", "category"]


def test_round_trip_is_exact(tmp_path):
    ab = _abstraction()
    path = tmp_path / "primitives.json"
    path.write_text(dumps_primitives(ab))
    back = load_primitives(path)
    assert back == ab  # floats written with repr read back bit for bit
    assert dumps_primitives(back) == path.read_text()


def test_version_1_files_are_still_read_with_an_unturned_frame(tmp_path):
    doc = json.loads(dumps_primitives(_abstraction()))
    doc["format"] = "lightsq/primitives@1"
    del doc["frame"]["rotation"]
    jsonschema.Draft202012Validator(schema("lightsq/primitives@1")).validate(doc)
    path = tmp_path / "old.json"
    path.write_text(json.dumps(doc))
    back = load_primitives(path)
    assert back.frame.rotation == IDENTITY
    assert back.primitives == _abstraction().primitives
    # a version 2 frame must carry its rotation; a version 1 frame must not
    doc["format"] = "lightsq/primitives@2"
    path.write_text(json.dumps(doc))
    with pytest.raises(InputError, match="frame: missing required key 'rotation'"):
        load_primitives(path)


def test_empty_abstraction_round_trips(tmp_path):
    ab = Abstraction(frame=Frame((0.0, 0.0, 0.0), 1.0), primitives=())
    path = tmp_path / "p.json"
    path.write_text(dumps_primitives(ab))
    assert load_primitives(path) == ab


def test_non_finite_numbers_are_not_written():
    ab = _abstraction()
    bad = Abstraction(ab.frame, (Primitive.make(0, (1, 1), (1, float("nan"), 1), np.eye(3), (0, 0, 0)),))
    with pytest.raises(ValueError, match="non-finite"):
        dumps_primitives(bad)


@pytest.mark.parametrize("fmt", FORMATS)
def test_schema_is_valid_and_matches_the_dataclass_vocabularies(fmt):
    jsonschema.Draft202012Validator.check_schema(schema(fmt))
    assert schema(fmt)["properties"]["format"]["const"] == fmt
    props = schema(fmt)["$defs"]["primitive"]["properties"]
    assert tuple(props["stage"]["enum"]) == STAGES
    assert tuple(props["category"]["enum"]) == CATEGORIES


def _mutate(fn):
    doc = json.loads(dumps_primitives(_abstraction()))
    fn(doc)
    return json.dumps(doc)


def _set_rotation(doc, i, R):
    doc["primitives"][i]["rotation"] = np.asarray(R).tolist()


BAD = {
    "format": (lambda d: d.update(format="lightsq/primitives@3"), "format: must be 'lightsq/primitives@2'"),
    "frame_reflection": (lambda d: d["frame"].update(rotation=np.diag([1.0, -1.0, 1.0]).tolist()),
                         "frame.rotation: determinant is -1"),
    "frame_rotation_shape": (lambda d: d["frame"]["rotation"].pop(), "frame.rotation: must have at least 3"),
    "negative_scale": (lambda d: d["primitives"][3]["scale"].__setitem__(1, -0.5),
                       "primitives[3].scale[1]: must be > 0"),
    "zero_frame_scale": (lambda d: d["frame"].update(scale=0), "frame.scale: must be > 0"),
    "shape_range": (lambda d: d["primitives"][0]["shape"].__setitem__(0, 2.5),
                    "primitives[0].shape[0]: must be < 2"),
    "non_orthonormal": (lambda d: _set_rotation(d, 2, np.diag([1.0, 1.0, 1.01])),
                        "primitives[2].rotation: not orthonormal"),
    "reflection": (lambda d: _set_rotation(d, 1, np.diag([1.0, 1.0, -1.0])),
                   "primitives[1].rotation: determinant is -1"),
    "rotation_shape": (lambda d: d["primitives"][4]["rotation"].pop(), "primitives[4].rotation: must have at least 3"),
    "duplicate_id": (lambda d: d["primitives"][4].update(id=11), "primitives[4].id: duplicate id 11 (also primitives[1])"),
    "stage": (lambda d: d["primitives"][0].update(stage="carve"), "primitives[0].stage: must be one of"),
    "missing_key": (lambda d: d["primitives"][2].pop("translation"), "primitives[2]: missing required key 'translation'"),
    "unknown_key": (lambda d: d.update(extra=1), "unknown key 'extra'"),
    "id_type": (lambda d: d["primitives"][0].update(id="a"), "primitives[0].id: must be of type integer"),
}


@pytest.mark.parametrize("name", sorted(BAD))
def test_bad_files_are_rejected_with_the_first_problem(tmp_path, name):
    fn, message = BAD[name]
    path = tmp_path / f"{name}.json"
    path.write_text(_mutate(fn))
    with pytest.raises(InputError) as info:
        load_primitives(path)
    assert str(info.value).startswith(f"{path}: ")
    assert message in info.value.problem, info.value.problem


def test_first_problem_is_reported_in_document_order(tmp_path):
    def two_problems(d):
        d["primitives"][4]["scale"][0] = -1.0
        d["primitives"][1]["scale"][2] = 0.0
    path = tmp_path / "p.json"
    path.write_text(_mutate(two_problems))
    with pytest.raises(InputError, match=r"primitives\[1\]\.scale\[2\]: must be > 0"):
        load_primitives(path)


@pytest.mark.parametrize("text,message", [
    ("", "not valid JSON"),
    ("{\"format\": ", "not valid JSON (line 1"),
    ('{"format": "lightsq/primitives@1", "frame": {"center": [0, 0, NaN], "scale": 1}, "primitives": []}',
     "invalid number NaN"),
    ("[]", "must be of type object"),
])
def test_unparsable_files(tmp_path, text, message):
    path = tmp_path / "p.json"
    path.write_text(text)
    with pytest.raises(InputError) as info:
        load_primitives(path)
    assert message in info.value.problem


def test_missing_file(tmp_path):
    with pytest.raises(InputError, match="file not found"):
        load_primitives(tmp_path / "nope.json")


def test_nearly_orthonormal_rotation_is_accepted(tmp_path):
    R = Rotation.from_rotvec([0.1, 0.2, 0.3]).as_matrix() + 1e-8
    path = tmp_path / "p.json"
    path.write_text(_mutate(lambda d: _set_rotation(d, 0, R)))
    assert load_primitives(path).primitives[0].R[0, 0] == pytest.approx(R[0, 0], abs=0)
