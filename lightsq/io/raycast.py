"""Ray-cast preview panels: Open3D's CPU ``RaycastingScene``, no GPU or Vulkan needed.

The fallback (and the benchmark's default) of :mod:`lightsq.io.render`: the same camera
and colours (:mod:`lightsq.io.scene`), one ray per pixel; shading from normals
interpolated at the hit's barycentric coordinates, a key light and a head light.
"""

from __future__ import annotations

import numpy as np

from lightsq.io.scene import FOV_DEG, INPUT_GREY, PANEL, UP, camera, primitive_meshes
from lightsq.primitives import Abstraction


def raycast_panels(mesh, abstraction: Abstraction, size: int = PANEL) -> tuple[np.ndarray, np.ndarray]:
    """The two panels of :func:`lightsq.io.render.render_panels`, by ray casting.

    Parameters
    ----------
    mesh : lightsq.io.Mesh
    abstraction : Abstraction
    size : int
        Panel side in pixels.

    Returns
    -------
    input_image, primitives_image : (size, size, 3) uint8
    """
    import open3d as o3d

    bounds = np.stack([mesh.vertices.min(axis=0), mesh.vertices.max(axis=0)])
    eye, centre = camera(bounds)
    rays = o3d.t.geometry.RaycastingScene.create_rays_pinhole(
        fov_deg=FOV_DEG, center=centre.tolist(), eye=eye.tolist(), up=UP.tolist(),
        width_px=int(size), height_px=int(size))
    parts = [[(mesh.vertices, mesh.faces, (*INPUT_GREY, 1.0))], primitive_meshes(abstraction)]
    return tuple(_raycast(rays, geometries, int(size)) for geometries in parts)


def _raycast(rays, geometries, size: int) -> np.ndarray:
    import open3d as o3d

    scene = o3d.t.geometry.RaycastingScene()
    normals, colours = [], []
    for v, f, rgba in geometries:
        indexed = _indexed_normals(v, f)
        scene.add_triangles(o3d.core.Tensor(np.asarray(v, np.float32)),
                            o3d.core.Tensor(np.asarray(f, np.uint32)))
        normals.append((np.asarray(f, np.int64), indexed))
        colours.append(np.asarray(rgba[:3], np.float64))
    image = np.ones((size * size, 3))
    if not geometries:
        return np.full((size, size, 3), 255, np.uint8)
    hit = scene.cast_rays(rays)
    ok = np.isfinite(hit["t_hit"].numpy().reshape(-1))
    gid = hit["geometry_ids"].numpy().reshape(-1)[ok].astype(np.int64)
    pid = hit["primitive_ids"].numpy().reshape(-1)[ok].astype(np.int64)
    uv = hit["primitive_uvs"].numpy().reshape(-1, 2)[ok].astype(np.float64)
    n = np.zeros((ok.sum(), 3))
    for g, (faces, vn) in enumerate(normals):
        sel = gid == g
        corners = vn[faces[pid[sel]]]  # (k, 3 corners, 3)
        w = np.column_stack([1.0 - uv[sel].sum(axis=1), uv[sel]])
        n[sel] = np.einsum("kc,kcd->kd", w, corners)
    view = rays.numpy().reshape(-1, 6)[ok, 3:]
    view /= np.linalg.norm(view, axis=1, keepdims=True)
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)
    n *= np.where((n * view).sum(axis=1, keepdims=True) > 0, -1.0, 1.0)  # face the camera
    key = np.array([0.4, 1.0, 0.6]) / np.linalg.norm([0.4, 1.0, 0.6])
    light = 0.3 + 0.45 * np.clip(n @ key, 0, None) + 0.35 * np.clip(-(n * view).sum(axis=1), 0, None)
    albedo = np.stack(colours)[gid] ** (1 / 2.2)  # the materials' colours are linear
    image[ok] = np.clip(albedo * light[:, None], 0.0, 1.0)
    # The rays' image is the offscreen renderer's turned by 180 degrees: turn it back.
    return np.round(255.0 * image.reshape(size, size, 3)[::-1, ::-1]).astype(np.uint8)


def _indexed_normals(vertices, faces) -> np.ndarray:
    """Area-weighted vertex normals ``(v, 3)`` of an indexed mesh."""
    v = np.asarray(vertices, np.float64)
    f = np.asarray(faces, np.int64)
    fn = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    vn = np.zeros_like(v)
    for k in range(3):
        np.add.at(vn, f[:, k], fn)
    return vn / np.maximum(np.linalg.norm(vn, axis=1, keepdims=True), 1e-300)
