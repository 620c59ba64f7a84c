"""primitives.usda: one superquadric prim each, parameters as attributes, over the input."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from lightsq.geometry import superquadric
from lightsq.io.usd import primitives_usda
from lightsq.primitives import Abstraction, Frame, Primitive

Usd = pytest.importorskip("pxr.Usd", reason="usd-core is not installed")
from pxr import UsdGeom  # noqa: E402


#: A turned frame (canonicalize's rotation): outputs must apply it.
FRAME_TURN = tuple(tuple(float(v) for v in row)
                   for row in Rotation.from_euler("xyz", [30, 45, 20], degrees=True).as_matrix())


def _abstraction(n=4) -> Abstraction:
    prims = tuple(
        Primitive.make(i * 3, (0.2 + 0.4 * i, 1.0 - 0.2 * i), (0.3, 0.2 - 0.03 * i, 0.1 + 0.05 * i),
                       Rotation.from_rotvec([0.3 * i, -0.5, 0.2]).as_matrix(), (0.4 * i - 0.6, 0.1, -0.2),
                       ("block", "regrow", "fill", "multiscale")[i % 4], ("main", "connector", "offcut")[i % 3])
        for i in range(n))
    return Abstraction(frame=Frame(center=(10.0, -3.0, 2.0), scale=2.5, rotation=FRAME_TURN), primitives=prims)


def test_usda_opens_with_pxr_and_holds_every_superquadric_with_its_parameters(tmp_path):
    ab = _abstraction()
    path = tmp_path / "primitives.usda"
    path.write_bytes(primitives_usda(ab, n_lat=10, n_lon=16))
    stage = Usd.Stage.Open(str(path))
    assert stage.GetDefaultPrim().GetPath().pathString == "/lightsq"
    assert UsdGeom.GetStageUpAxis(stage) == UsdGeom.Tokens.y
    root = stage.GetDefaultPrim()
    assert tuple(root.GetAttribute("lightsq:frameCenter").Get()) == ab.frame.center
    assert root.GetAttribute("lightsq:frameScale").Get() == ab.frame.scale
    turn = root.GetAttribute("lightsq:frameRotation").Get()
    assert np.array_equal([[turn[i][j] for j in range(3)] for i in range(3)], FRAME_TURN)
    found = [p for p in stage.Traverse() if p.HasAttribute("lightsq:id")]
    assert len(found) == len(ab.primitives)
    for prim, usd in zip(ab.primitives, found, strict=True):
        assert usd.GetName() == f"sq_{prim.id}_{prim.stage}" and usd.IsA(UsdGeom.Mesh)
        def get(name, usd=usd):
            return usd.GetAttribute(f"lightsq:{name}").Get()

        assert get("id") == prim.id and get("stage") == prim.stage and get("category") == prim.category
        assert tuple(get("shape")) == prim.shape and tuple(get("scale")) == prim.scale
        assert tuple(get("translation")) == prim.translation
        rotation = np.array([[get("rotation")[i][j] for j in range(3)] for i in range(3)])
        assert np.array_equal(rotation, prim.R)  # the same rows as primitives.json
        assert get("volume") == pytest.approx(superquadric.volume(prim.shape, prim.scale) * 2.5 ** 3)
        # The tessellated mesh lies in the input's coordinates (overlays the input mesh).
        mesh = UsdGeom.Mesh(usd)
        points = np.asarray(mesh.GetPointsAttr().Get())
        v, f = superquadric.tessellate(*prim.params(), n_lat=10, n_lon=16)
        world = np.asarray(ab.frame.center) + ab.frame.scale * v @ np.asarray(FRAME_TURN).T
        assert np.allclose(points, world, atol=1e-5)
        assert list(mesh.GetFaceVertexCountsAttr().Get()) == [3] * len(f)
        assert np.array_equal(np.asarray(mesh.GetFaceVertexIndicesAttr().Get()), f.ravel())


def test_usda_is_deterministic_and_empty_abstractions_are_valid(tmp_path):
    ab = _abstraction()
    assert primitives_usda(ab) == primitives_usda(ab)
    path = tmp_path / "empty.usda"
    path.write_bytes(primitives_usda(Abstraction(ab.frame, ())))
    stage = Usd.Stage.Open(str(path))
    assert [p for p in stage.Traverse() if p.HasAttribute("lightsq:id")] == []
