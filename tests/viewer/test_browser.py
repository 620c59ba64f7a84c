"""The page in a real browser: Debian's chromium, headless, driven by Playwright.

Screenshots go to ``outputs/test-artifacts/viewer/`` (or ``$LIGHTSQ_TEST_ARTIFACTS/viewer``).
"""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import pytest

from lightsq.api import load_config
from lightsq.io import load_primitives
from test_server import snapshot

# Its tests share module-scoped runs: one worker takes them all (pytest-xdist).
pytestmark = pytest.mark.xdist_group("browser")

CHROMIUM = Path(os.environ.get("LIGHTSQ_CHROMIUM", "/usr/bin/chromium"))
playwright_api = pytest.importorskip("playwright.sync_api", reason="the playwright package is not installed")
if not CHROMIUM.exists():
    pytest.skip(f"{CHROMIUM} not found (scripts/setup.sh installs Debian's chromium)", allow_module_level=True)

# Headless, as root, on a machine with no network: no sandbox, no background traffic,
# and WebGL from SwiftShader (software) since there is no GPU.
ARGS = ["--no-sandbox", "--no-first-run", "--disable-background-networking", "--disable-component-update",
        "--disable-sync", "--disable-quic", "--use-angle=swiftshader", "--enable-unsafe-swiftshader"]


@pytest.fixture(scope="module")
def browser():
    with playwright_api.sync_playwright() as p:
        b = p.chromium.launch(executable_path=str(CHROMIUM), headless=True, args=ARGS)
        yield b
        b.close()


#: Holds every animation frame until ``window.releaseFrames()``: the page is then "ready"
#: before it has drawn anything, as on a slow machine.
HOLD_FRAMES = """
window.heldFrames = [];
window.requestAnimationFrame = (cb) => window.heldFrames.push(cb);
window.releaseFrames = () => { const t = performance.now(); window.heldFrames.splice(0).forEach((cb) => cb(t)); };
"""


class Page:
    """One tab on the viewer, recording errors and every URL it asks for."""

    def __init__(self, browser, url, artifacts, init_script=None):
        self.artifacts = artifacts
        self.page = browser.new_page(viewport={"width": 1280, "height": 800})
        if init_script:
            self.page.add_init_script(init_script)
        self.errors, self.requests = [], []
        self.page.on("pageerror", lambda e: self.errors.append(str(e)))
        self.page.on("console", lambda m: m.type == "error" and self.errors.append(m.text))
        self.page.on("request", lambda r: self.requests.append(r.url))
        self.page.goto(url)
        self.wait_ready(0)

    def wait_ready(self, index, timeout=60_000):
        self.page.wait_for_selector(f'body[data-ready="run-{index}"]', timeout=timeout)

    def js(self, expr):
        return self.page.evaluate(expr)

    def click_primitive(self, pid):
        point = self.js(f"window.lightsqViewer.screenPoint({pid})")
        assert point is not None, f"primitive {pid} is not visible anywhere in the view"
        self.page.mouse.click(point["x"], point["y"])
        self.page.wait_for_selector(f'#sel-table[data-id="{pid}"]', timeout=10_000)

    def screenshot(self, name):
        path = self.artifacts / name
        self.page.screenshot(path=str(path))
        return path


def _visible_pid(page, prims):
    """The first primitive id the view shows somewhere (largest first)."""
    for p in sorted(prims, key=lambda q: -q.scale[0] * q.scale[1] * q.scale[2]):
        if page.js(f"window.lightsqViewer.screenPoint({p.id})") is not None:
            return p.id
    pytest.fail("no primitive can be clicked in the view")


def test_page_draws_every_primitive_and_a_click_selects_one(browser, serve, small_run, artifacts):
    s = serve(small_run)
    page = Page(browser, s.url, artifacts)
    n = len(load_primitives(small_run / "primitives.json").primitives)
    assert page.js("window.lightsqViewer.webgl()"), "no WebGL in headless chromium"
    assert page.js("window.lightsqViewer.drawnPrimitives()") == n
    assert page.page.get_attribute("#n-drawn", "data-visible") == str(n)
    assert page.page.locator("#prim-list li").count() == n

    pid = _visible_pid(page, load_primitives(small_run / "primitives.json").primitives)
    page.click_primitive(pid)  # a real mouse click on the canvas, picked by ray casting
    assert page.js("window.lightsqViewer.selected()") == pid
    table = page.page.text_content("#sel-table")
    for word in ("id", str(pid), "stage", "category", "ε1", "scales", "volume", "local fit error"):
        assert word in table
    # Without multiscale the page says so and Refine is off.
    assert page.page.is_disabled("#refine")
    assert "multiscale is not available" in page.page.text_content("#refine-note").lower()
    # Isolate, hide and show all act on what is drawn.
    page.page.click("#isolate")
    assert page.js("window.lightsqViewer.drawnPrimitives()") == 1
    page.page.click("#show-all")
    page.page.click("#hide")
    assert page.js("window.lightsqViewer.drawnPrimitives()") == n - 1
    page.page.click("#show-all")
    assert page.js("window.lightsqViewer.drawnPrimitives()") == n
    # Metrics and the four downloads are on the page.
    assert "voxel IoU" in page.page.text_content("#metrics")
    links = page.page.locator("#downloads a")
    assert sorted(links.all_text_contents()) == ["parts.glb", "primitives.glb", "primitives.json", "primitives.usda"]
    shot = page.screenshot("viewer_selected.png")
    assert shot.stat().st_size > 10_000
    # Offline: nothing but this server was asked for.
    assert all(u.startswith(s.url) or u.startswith(("data:", "blob:")) for u in page.requests), page.requests
    assert not page.errors, page.errors


def test_a_point_found_before_the_first_frame_is_hit_after_it(browser, serve, small_run, artifacts):
    """Picking uses the matrices the next frame draws with, not the ones before it: a pick
    point computed while no frame has been drawn still hits after the frame."""
    s = serve(small_run)
    page = Page(browser, s.url, artifacts, init_script=HOLD_FRAMES)
    prims = load_primitives(small_run / "primitives.json").primitives
    pid = _visible_pid(page, prims)  # computed while no frame has been drawn
    point = page.js(f"window.lightsqViewer.screenPoint({pid})")
    assert page.js("window.heldFrames.length") > 0, "the page drew without asking for a frame"
    page.js("window.releaseFrames()")
    page.page.mouse.click(point["x"], point["y"])
    assert page.js("window.lightsqViewer.selected()") == pid
    assert not page.errors, page.errors


def test_refine_in_the_page_shows_the_new_run(browser, serve, multiscale_run, fake_refine, artifacts):
    """Refine through the page, with a stand-in for the multiscale job (see conftest)."""
    s = serve(multiscale_run, refine=fake_refine)
    page = Page(browser, s.url, artifacts)
    prims = load_primitives(multiscale_run / "primitives.json").primitives
    pid = _visible_pid(page, prims)
    page.click_primitive(pid)
    assert not page.page.is_disabled("#refine")
    page.page.click("#refine")
    page.wait_ready(1)
    new = load_primitives(multiscale_run.parent / f"{multiscale_run.name}_refine{pid}" / "primitives.json")
    assert len(new.primitives) == len(prims) + 1
    assert page.js("window.lightsqViewer.drawnPrimitives()") == len(new.primitives)
    assert f"N {len(prims)} → {len(new.primitives)}" in page.page.text_content("#refine-status")
    assert page.page.locator("#run-select option").count() == 2
    page.screenshot("viewer_refined.png")
    assert not page.errors, page.errors


def _multiscale_pipeline():
    cfg = load_config("lightsq")
    return cfg if any(str(n.name) == "multiscale" for n in cfg.pipeline.nodes) else None


def test_refine_with_the_real_multiscale_stage(browser, serve, tmp_path, make_run, artifacts):
    if _multiscale_pipeline() is None:
        pytest.skip("the multiscale stage is not in this repository yet (pipeline 'lightsq' has no "
                    "multiscale node); the page's refine path is covered with a stand-in job above")
    run_dir = make_run(tmp_path, pipeline="lightsq")
    s = serve(run_dir)
    page = Page(browser, s.url, artifacts)
    prims = load_primitives(run_dir / "primitives.json").primitives
    pid = _visible_pid(page, prims)
    page.click_primitive(pid)
    page.page.click("#refine")
    page.wait_ready(1, timeout=300_000)
    new_dir = next(p for p in tmp_path.iterdir() if p.name.startswith(f"{run_dir.name}_refine"))
    new = load_primitives(new_dir / "primitives.json")
    assert page.js("window.lightsqViewer.drawnPrimitives()") == len(new.primitives)
    assert f"→ {len(new.primitives)}" in page.page.text_content("#refine-status")
    page.screenshot("viewer_refined_multiscale.png")
    shutil.rmtree(new_dir)


def test_edit_in_the_page_drags_a_handle_changes_e1_and_saves_a_new_run(browser, serve, small_run, tmp_path, artifacts):
    run_dir = tmp_path / "run"
    shutil.copytree(small_run, run_dir)
    before = snapshot(run_dir)
    s = serve(run_dir)
    page = Page(browser, s.url, artifacts)
    # The page draws every primitive with its own port of the exports' tessellation.
    assert page.js("window.lightsqViewer.tessellationError()") < 1e-5
    prims = load_primitives(run_dir / "primitives.json").primitives
    n = len(prims)
    pid = _visible_pid(page, prims)
    page.click_primitive(pid)
    start = page.js("window.lightsqViewer.records()")[pid]

    # Drag the X arrow of the move handles.
    x, y = (page.js("window.lightsqViewer.handlePoint('X')")[k] for k in ("x", "y"))
    page.page.mouse.move(x, y)
    assert page.js("window.lightsqViewer.hoveredAxis()") == "X"
    page.page.mouse.down()
    page.page.mouse.move(x + 60, y, steps=6)
    page.page.mouse.up()
    moved = page.js("window.lightsqViewer.records()")[pid]
    assert moved["translation"][0] != pytest.approx(start["translation"][0], abs=1e-3)
    assert moved["translation"][1:] == pytest.approx(start["translation"][1:])
    assert moved["rotation"] == start["rotation"] and moved["scale"] == start["scale"]
    assert page.js("window.lightsqViewer.selected()") == pid  # the drag picked nothing else
    assert "changed" in page.page.get_attribute(f'#prim-list li[data-id="{pid}"]', "class")
    page.screenshot("viewer_editing.png")

    # ε1 from its field; undo and redo step through it.
    page.page.fill("#edit-e1", "0.6")
    page.page.press("#edit-e1", "Tab")
    assert page.js("window.lightsqViewer.records()")[pid]["shape"][0] == 0.6
    page.page.click("#undo")
    assert page.js("window.lightsqViewer.records()")[pid]["shape"] == start["shape"]
    page.page.click("#redo")
    assert page.js("window.lightsqViewer.records()")[pid]["shape"][0] == 0.6
    # Duplicate adds a marked copy; delete removes it again.
    page.page.click("#duplicate")
    assert page.js("window.lightsqViewer.drawnPrimitives()") == n + 1
    assert page.page.locator("#prim-list li.changed").count() == 2
    page.page.click("#delete")
    assert page.js("window.lightsqViewer.drawnPrimitives()") == n
    assert page.page.is_disabled("#refine") or "multiscale" in page.page.text_content("#refine-note")

    page.page.click("#save")
    page.wait_ready(1)
    new_dir = run_dir.parent / "run_edit1"
    saved = load_primitives(new_dir / "primitives.json").primitives
    assert len(saved) == n
    assert saved[pid].shape[0] == 0.6 and saved[pid].translation[0] == pytest.approx(moved["translation"][0])
    old_metrics, new_metrics = (json.loads((d / "metrics.json").read_text()) for d in (run_dir, new_dir))
    assert new_metrics["iou"] != old_metrics["iou"] and new_metrics["N"] == n
    assert "Saved as run_edit1" in page.page.text_content("#edit-status")
    assert page.page.locator("#run-select option").all_text_contents() == ["run", "run_edit1  ← run"]
    assert page.page.locator("#prim-list li.changed").count() == 0  # the new run is as saved
    page.screenshot("viewer_edited.png")
    assert snapshot(run_dir) == before
    assert not page.errors, page.errors
