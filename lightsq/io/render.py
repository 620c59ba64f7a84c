"""Preview images: the input mesh beside its primitives, rendered offscreen with Open3D.

A preview is two square panels side by side, ``input | primitives``, seen by one camera
(so the panels line up), each labelled in its top-left corner. Primitives are the same
tessellation as the GLB (:func:`lightsq.geometry.superquadric.tessellate`), mapped to the
input's coordinates by the frame, one colour per primitive (the GLB's hues).

Two renderers, both Open3D's (``renderer=``):

* ``offscreen``: Open3D's offscreen renderer (Filament). It needs a GPU driver or, on a
  CPU-only machine, software Vulkan (Debian: ``libvulkan1`` and ``mesa-vulkan-drivers``;
  one to a few seconds an image). It runs in a child process, because the C++ renderer
  aborts its process rather than raise when there is no Vulkan driver, allows one engine
  per process, and can stall when destroyed (the child leaves with ``os._exit``), and it is
  given a time limit: on software Vulkan with the cores busy its frame loop sometimes
  takes tens of seconds or never finishes.
* ``raycast``: :func:`lightsq.io.raycast.raycast_panels`, one ray per pixel through
  Open3D's CPU ``RaycastingScene`` from the same camera, smooth normals, two lights. No
  driver, no child process, a fraction of a second; cannot hang.
* ``auto`` (the default): the offscreen renderer with one short try, then ray casting.

A failure of every renderer is a warning and :func:`write_preview` returns ``False``: a
preview never stops a run.

What we learned running Filament on software Vulkan (llvmpipe): vertex colours make a
frame ~20x slower than one colour per material; clearing the scene or changing the lights
between two frames, and indexed meshes with non-manifold edges, make the frame loop hang;
so every geometry is added once, as a triangle soup with its own material, and the two
panels are two frames of one scene with visibility toggled.

    python -m lightsq.io.render MESH PRIMITIVES_JSON OUT.png [SIZE [TITLE [METHOD]]]

renders the preview of a finished run from the command line.
"""

from __future__ import annotations

import logging
import os
import signal
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from lightsq.io.scene import FOV_DEG, INPUT_GREY, PANEL, UP, camera, primitive_meshes
from lightsq.primitives import Abstraction

log = logging.getLogger("lightsq")

_BACKGROUND = (1.0, 1.0, 1.0, 1.0)
#: Per attempt. A preview takes 1-10 s; Filament on software Vulkan now and then never
#: finishes a frame, and a second attempt then succeeds.
_RENDER_TIMEOUT_S = 45.0
_RENDER_ATTEMPTS = 2
#: ``renderer="auto"`` gives the offscreen renderer one try of this long.
_AUTO_TIMEOUT_S = 10.0


def _o3d_mesh(vertices, faces):
    """A triangle soup with the indexed mesh's smooth normals.

    Filament's frame loop can hang on indexed meshes with non-manifold edges (it never
    finished a frame of ``classic/mp_chair4.obj``), never on a soup.
    """
    import open3d as o3d

    faces = np.asarray(faces, dtype=np.int64)
    # open3d wants writeable arrays; the pipeline's are read-only.
    indexed = o3d.geometry.TriangleMesh(o3d.utility.Vector3dVector(np.array(vertices, np.float64)),
                                        o3d.utility.Vector3iVector(np.array(faces, np.int32)))
    indexed.compute_vertex_normals()
    corners = faces.reshape(-1)
    soup = o3d.geometry.TriangleMesh(
        o3d.utility.Vector3dVector(np.asarray(indexed.vertices)[corners]),
        o3d.utility.Vector3iVector(np.arange(len(corners), dtype=np.int32).reshape(-1, 3)))
    soup.vertex_normals = o3d.utility.Vector3dVector(np.asarray(indexed.vertex_normals)[corners])
    return soup


def _material(rgba):
    from open3d.visualization import rendering

    material = rendering.MaterialRecord()
    material.shader = "defaultLit"
    # A colour per material, not per vertex: vertex colours make software Vulkan ~20x slower.
    material.base_color = [float(c) for c in rgba]
    material.base_roughness = 0.85
    material.base_reflectance = 0.2
    return material


def render_panels(mesh, abstraction: Abstraction, size: int = PANEL) -> tuple[np.ndarray, np.ndarray]:
    """Render the input and the primitives from one camera, in this process.

    Parameters
    ----------
    mesh : lightsq.io.Mesh
        The input, in its own coordinates.
    abstraction : Abstraction
    size : int
        Panel side in pixels.

    Returns
    -------
    input_image, primitives_image : (size, size, 3) uint8

    Raises
    ------
    RuntimeError
        When no renderer can be created (e.g. no Vulkan library).
    """
    import open3d as o3d

    renderer = o3d.visualization.rendering.OffscreenRenderer(int(size), int(size))
    scene = renderer.scene
    scene.set_background(list(_BACKGROUND))
    scene.set_lighting(scene.LightingProfile.NO_SHADOWS, (-0.4, -1.0, -0.6))
    # Filament's tone mapping greys the white background and washes out the hues.
    scene.view.set_post_processing(False)
    bounds = np.stack([mesh.vertices.min(axis=0), mesh.vertices.max(axis=0)])
    eye, centre = camera(bounds)
    scene.add_geometry("input", _o3d_mesh(mesh.vertices, mesh.faces), _material((*INPUT_GREY, 1.0)))
    names = []
    for i, (v, f, rgba) in enumerate(primitive_meshes(abstraction)):
        names.append(f"sq_{i}")
        scene.add_geometry(names[-1], _o3d_mesh(v, f), _material(rgba))
    renderer.setup_camera(FOV_DEG, centre, eye, UP)
    images = []
    # One scene, two renders: toggle visibility. (Clearing the scene between two renders
    # makes Filament's software-Vulkan frame loop hang now and then.)
    for show_input in (True, False):
        scene.show_geometry("input", show_input)
        for name in names:
            scene.show_geometry(name, not show_input)
        images.append(_encode(np.asarray(renderer.render_to_image())))
    return images[0], images[1]


def _encode(linear: np.ndarray) -> np.ndarray:
    """sRGB-like encoding ``(h, w, 3) uint8 -> uint8``: with Filament's post-processing off
    (its tone mapping greys the white background), the frame holds linear values."""
    return np.round(255.0 * (linear.astype(np.float64) / 255.0) ** (1 / 2.2)).astype(np.uint8)


def compose_preview(input_image: np.ndarray, primitives_image: np.ndarray,
                    labels: tuple[str, str] = ("input", "primitives")):
    """Two panels side by side, each labelled in its top-left corner (a PIL image)."""
    from PIL import Image, ImageDraw

    panels = []
    for image, label in zip((input_image, primitives_image), labels):
        panel = Image.fromarray(np.asarray(image, dtype=np.uint8)).convert("RGB")
        ImageDraw.Draw(panel).text((6, 4), label, fill=(40, 40, 40))
        panels.append(panel)
    out = Image.new("RGB", (panels[0].width * 2, panels[0].height), "white")
    out.paste(panels[0], (0, 0))
    out.paste(panels[1], (panels[0].width, 0))
    return out


def _labels(mesh, abstraction: Abstraction, title: str | None, method: str | None) -> tuple[str, str]:
    left = f"{len(mesh.faces):,} faces"
    right = f"{len(abstraction.primitives)} primitives"
    return f"{title or 'input'}: {left}", (f"{method}: {right}" if method else right)


RENDERERS = ("auto", "offscreen", "raycast")


def _panels(renderer: str, mesh, abstraction: Abstraction, size: int):
    if renderer == "offscreen":
        return render_panels(mesh, abstraction, size)
    from lightsq.io.raycast import raycast_panels

    return raycast_panels(mesh, abstraction, size)


def _render_to_file(path: Path, mesh, abstraction: Abstraction, size: int, title=None, method=None,
                    renderer: str = "offscreen") -> None:
    a, b = _panels(renderer, mesh, abstraction, size)
    tmp = path.with_name(path.name + ".tmp.png")
    compose_preview(a, b, _labels(mesh, abstraction, title, method)).save(tmp)
    os.replace(tmp, path)


def write_preview(path, mesh, abstraction: Abstraction, size: int = PANEL, *,
                  title: str | None = None, method: str | None = None, renderer: str = "auto",
                  isolated: bool = True) -> bool:
    """Write ``input | primitives`` as a PNG; on any failure warn and return ``False``.

    Parameters
    ----------
    path : path
        The PNG to write (replaced atomically).
    mesh : lightsq.io.Mesh
    abstraction : Abstraction
    size : int
        Panel side; the image is ``(2 size) x size``.
    title, method : str, optional
        Labels of the input panel (e.g. the mesh's name) and of the primitives panel
        (e.g. the pipeline); the face and primitive counts follow them.
    renderer : {"auto", "offscreen", "raycast"}
        ``offscreen``: Open3D's offscreen renderer (Filament); ``raycast``: ray casting on
        the CPU (:func:`raycast_panels`); ``auto``: the offscreen renderer, and ray casting
        when it fails or does not finish a frame in time.
    isolated : bool
        Run the offscreen renderer in a child process (default), so a renderer that
        crashes or aborts cannot take the caller down.

    Returns
    -------
    bool
        Whether the file was written.
    """
    path = Path(path)
    if renderer not in RENDERERS:
        raise ValueError(f"renderer '{renderer}': expected one of {', '.join(RENDERERS)}")
    try:
        if renderer != "raycast":
            if not isolated:
                _render_to_file(path, mesh, abstraction, size, title, method)
                return True
            auto = renderer == "auto"
            why = _render_in_child(path, mesh, abstraction, size, title, method,
                                   attempts=1 if auto else _RENDER_ATTEMPTS,
                                   timeout_s=_AUTO_TIMEOUT_S if auto else _RENDER_TIMEOUT_S)
            if why is None:
                return True
            if not auto:
                log.warning("preview %s not written: %s", path, why)
                return False
            log.info("preview %s: offscreen renderer: %s; ray casting instead", path, why)
        _render_to_file(path, mesh, abstraction, size, title, method, renderer="raycast")
        return True
    except Exception as err:  # a preview is a convenience: never fail the run for it
        log.warning("preview %s not written: %s", path, _one_line(err))
        return False


def _one_line(err) -> str:
    text = str(err).strip().splitlines()
    return f"{type(err).__name__}: {text[-1] if text else ''}".rstrip(": ")


def _render_in_child(path: Path, mesh, abstraction: Abstraction, size: int, title, method,
                     attempts: int, timeout_s: float) -> str | None:
    """Run the offscreen renderer in a child process; ``None``, or why it wrote nothing."""
    from lightsq.io.primitives_json import dumps_primitives

    with tempfile.TemporaryDirectory(prefix="lightsq-render-") as tmp:
        tmp = Path(tmp)
        np.savez(tmp / "mesh.npz", vertices=mesh.vertices, faces=mesh.faces)
        (tmp / "primitives.json").write_text(dumps_primitives(abstraction))
        args = [sys.executable, "-m", "lightsq.io.render", str(tmp / "mesh.npz"),
                str(tmp / "primitives.json"), str(path), str(int(size)), title or "", method or ""]
        env = {**os.environ, "OMP_NUM_THREADS": os.environ.get("OMP_NUM_THREADS", "1")}
        for attempt in range(1, attempts + 1):
            try:
                proc = subprocess.run(args, capture_output=True, text=True, timeout=timeout_s,
                                      env=env, stdin=subprocess.DEVNULL)
                break
            except subprocess.TimeoutExpired:
                if attempt == attempts:
                    return f"renderer timed out ({attempts} x {timeout_s:.0f} s)"
                log.info("preview %s: renderer timed out, trying again", path)
    if proc.returncode != 0 or not path.is_file():
        lines = [ln.strip() for ln in proc.stderr.strip().splitlines() if ln.strip()]
        why = lines[-1] if lines else f"renderer exited with status {proc.returncode}"
        if proc.returncode < 0:
            why = f"renderer crashed ({signal.Signals(-proc.returncode).name}): {why}"
        return why
    return None


def _load_any_mesh(path: Path):
    if path.suffix == ".npz":
        from lightsq.io.mesh import Mesh

        data = np.load(path)
        return Mesh(vertices=data["vertices"], faces=data["faces"])
    from lightsq.io import load_mesh

    return load_mesh(path)[0]


def main(argv=None) -> int:
    """``python -m lightsq.io.render MESH PRIMITIVES_JSON OUT.png [SIZE [TITLE [METHOD]]]``."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if len(argv) < 3:
        print(main.__doc__, file=sys.stderr)
        return 2
    from lightsq.io import load_primitives

    mesh = _load_any_mesh(Path(argv[0]))
    abstraction = load_primitives(argv[1])
    size = int(argv[3]) if len(argv) > 3 else PANEL
    title = (argv[4] if len(argv) > 4 else "") or None
    method = (argv[5] if len(argv) > 5 else "") or None
    try:
        _render_to_file(Path(argv[2]), mesh, abstraction, size, title, method)
    except Exception as err:
        print(f"render: {_one_line(err)}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    code = main()
    sys.stdout.flush()
    sys.stderr.flush()
    # Skip interpreter teardown: destroying the Filament engine can stall for seconds.
    os._exit(code)
