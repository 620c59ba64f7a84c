"""Preview rendering: input | primitives, two renderers, and failing soft."""

import logging

import numpy as np
import pytest

from lightsq.io.mesh import Mesh
from lightsq.io.render import compose_preview, write_preview
from lightsq.primitives import Abstraction, Frame, Primitive


def _scene():
    from lightsq import shapes

    v, f = shapes.union_mesh(shapes.snowman(), resolution=24)
    prims = tuple(Primitive.make(i, [1, 1], [r, r, r], np.eye(3), [0, 0, z])
                  for i, (r, z) in enumerate([(0.5, -0.45), (0.36, 0.28)]))
    return Mesh(v, f), Abstraction(Frame((0.0, 0.0, 0.0), 1.0), prims)


def _check_preview(path, size):
    from PIL import Image

    with Image.open(path) as im:
        img = np.asarray(im.convert("RGB")).astype(int)
    assert img.shape == (size, 2 * size, 3)
    left, right = img[16:, :size], img[16:, size:]  # below the labels
    for panel in (left, right):
        drawn = np.abs(panel - 255).sum(axis=2) > 30
        assert 0.03 < drawn.mean() < 0.9  # something in frame, not everything
    saturation = lambda p: (p.max(axis=2) - p.min(axis=2)).mean()  # noqa: E731
    assert saturation(right) > saturation(left) + 5  # grey input, coloured primitives
    return img


def test_raycast_preview_is_input_beside_coloured_primitives(tmp_path):
    mesh, abstraction = _scene()
    out = tmp_path / "preview.png"
    assert write_preview(out, mesh, abstraction, 96, title="snowman", method="carve", renderer="raycast")
    _check_preview(out, 96)


def test_offscreen_preview_matches_the_raycast_one(tmp_path):
    from lightsq.io.render import _render_in_child

    mesh, abstraction = _scene()
    a, b = tmp_path / "offscreen.png", tmp_path / "raycast.png"
    why = _render_in_child(a, mesh, abstraction, 96, None, None, attempts=1, timeout_s=20)
    if why is not None:  # no Vulkan here, or the cores are too busy for software Vulkan
        pytest.skip(f"offscreen renderer: {why}")
    assert write_preview(b, mesh, abstraction, 96, renderer="raycast")
    drawn = [np.abs(_check_preview(p, 96)[16:] - 255).sum(axis=2) > 30 for p in (a, b)]
    # One camera, one framing: the silhouettes overlap (same orientation, same side up).
    inter, union = (drawn[0] & drawn[1]).sum(), (drawn[0] | drawn[1]).sum()
    assert inter / union > 0.6


def test_no_vulkan_is_a_warning_or_a_ray_cast_preview(tmp_path, monkeypatch, caplog):
    # No Vulkan driver: Filament aborts its process; the isolated render reports it.
    monkeypatch.setenv("VK_ICD_FILENAMES", str(tmp_path / "no_such_driver.json"))
    mesh, abstraction = _scene()
    with caplog.at_level(logging.INFO, logger="lightsq"):
        assert write_preview(tmp_path / "p.png", mesh, abstraction, 64, renderer="offscreen") is False
        assert not (tmp_path / "p.png").exists()
        assert any("not written" in r.message for r in caplog.records if r.levelno == logging.WARNING)
        caplog.clear()
        assert write_preview(tmp_path / "q.png", mesh, abstraction, 64) is True  # auto
    assert "ray casting instead" in caplog.text
    _check_preview(tmp_path / "q.png", 64)


def test_any_failure_is_a_warning(tmp_path, monkeypatch, caplog):
    import lightsq.io.raycast as raycast

    def broken(*a, **k):
        raise RuntimeError("no renderer at all")

    monkeypatch.setattr(raycast, "raycast_panels", broken)
    mesh, abstraction = _scene()
    with caplog.at_level(logging.WARNING, logger="lightsq"):
        assert write_preview(tmp_path / "p.png", mesh, abstraction, renderer="raycast") is False
    assert "no renderer at all" in caplog.text


def test_compose_preview_puts_panels_side_by_side():
    a = np.zeros((40, 40, 3), np.uint8)
    b = np.full((40, 40, 3), 255, np.uint8)
    im = np.asarray(compose_preview(a, b, ("in", "out")))
    assert im.shape == (40, 80, 3)
    assert im[30:, :40].max() == 0 and im[30:, 40:].min() == 255
