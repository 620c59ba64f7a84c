"""Loading and repairing input meshes.

Readers
-------
* ``.glb`` / ``.gltf``: :func:`lightsq.io.gltf.read_gltf_triangles`, which merges every
  triangle primitive of the default scene with its node transforms applied. pymeshlab
  loads each glTF mesh without its node transform, so it is not used for these.
* ``.obj`` / ``.ply`` / ``.stl`` / ``.off``: open3d first, because it keeps the file's
  data as it is (non-finite coordinates, the unshared vertices of STL), so the checks
  and repair notes below are truthful. Where open3d reads nothing (it rejects, e.g., OBJ
  files mixing ``f a`` and ``f a/b`` faces), pymeshlab is tried; its error message is
  the one reported when neither can read the file. Both first pass
  :mod:`lightsq.io.headers`, so a header's claimed counts are bounded by the file's size
  and OBJ face indices name existing vertices. Both C++ readers can crash the
  process on corrupt files, so they run in a forked child process.

Checks and repairs
------------------
Bad input raises :class:`~lightsq.errors.InputError` (missing, empty, unknown format,
unreadable, no faces, non-finite coordinates, flat). Sound repairs are made with
pymeshlab and each one that changed something is reported: merging duplicate vertices
(closer than 1e-6 of the bounding-box diagonal), removing duplicate faces, zero-area
faces and unreferenced vertices. Open meshes, several connected components and
non-manifold edges are not errors; they are reported as warnings with what is done.
"""

from __future__ import annotations

import faulthandler
import hashlib
import os
import pickle
import select
import signal
import time
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import open3d as o3d
import pymeshlab
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from lightsq.errors import InputError
from lightsq.io import headers
from lightsq.io.gltf import GLTFError, read_gltf_triangles

SUPPORTED = (".glb", ".gltf", ".obj", ".ply", ".stl", ".off")
#: A mesh whose thinnest principal extent is below this fraction of its largest bbox
#: extent has no interior to abstract.
FLAT_TOL = 1e-5
#: Vertices closer than this fraction of the bbox diagonal are merged (pymeshlab takes
#: a percentage).
MERGE_TOL = 1e-6
#: A reader that takes longer than this on one file is stopped.
READ_TIMEOUT_S = 300.0


@dataclass(frozen=True)
class Mesh:
    """A triangle mesh in the input file's coordinates.

    Attributes
    ----------
    vertices : (n, 3) float64
    faces : (m, 3) int64
        Indices into ``vertices``. Treat both arrays as read-only.
    """

    vertices: np.ndarray
    faces: np.ndarray

    @property
    def bounds(self) -> np.ndarray:
        """``(2, 3)``: the bounding box's lower and upper corners."""
        return np.stack([self.vertices.min(axis=0), self.vertices.max(axis=0)])


def mesh_file_hash(path) -> str:
    """sha256 hex digest of the file's bytes."""
    digest = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def _read_open3d(path: Path) -> tuple[np.ndarray, np.ndarray]:
    # open3d reports failures by printing, not raising: silence it and judge the result.
    with o3d.utility.VerbosityContextManager(o3d.utility.VerbosityLevel.Error):
        mesh = o3d.io.read_triangle_mesh(str(path))
    return np.asarray(mesh.vertices, dtype=np.float64), np.asarray(mesh.triangles, dtype=np.int64)


def _read_pymeshlab(path: Path) -> tuple[np.ndarray, np.ndarray]:
    ms = pymeshlab.MeshSet()
    ms.load_new_mesh(str(path))
    m = ms.current_mesh()
    return np.asarray(m.vertex_matrix(), dtype=np.float64), np.asarray(m.face_matrix(), dtype=np.int64)


def _read_native(path: Path, ext: str) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """open3d, then pymeshlab where open3d read nothing (C++ readers: run isolated)."""
    v, f = _read_open3d(path)
    if len(v) and len(f):
        return v, f, []
    try:
        v2, f2 = _read_pymeshlab(path)
    except pymeshlab.PyMeshLabException as err:
        detail = str(err).strip().splitlines()[-1].replace("Error details:", "").strip()
        raise InputError(path, f"not a readable {ext[1:].upper()} mesh ({detail or 'parse error'})") from None
    if len(v2) > len(v) or len(f2) > len(f):
        return v2, f2, ["read with pymeshlab (open3d could not parse the file)"]
    return v, f, []


def _child(path: Path, ext: str, fd: int) -> None:
    """Forked reader: silence the C++ libraries, send the result, never return."""
    try:
        faulthandler.disable()  # a crash here is expected and reported by the parent
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, 1)
        os.dup2(devnull, 2)
        try:
            result = ("ok", _read_native(path, ext))
        except InputError as err:
            result = ("error", err.problem)
        except Exception as err:  # noqa: BLE001 - reported to the parent as a bad file
            result = ("error", f"could not read the file ({err.__class__.__name__})")
        with os.fdopen(fd, "wb") as out:
            pickle.dump(result, out, protocol=pickle.HIGHEST_PROTOCOL)
    finally:
        os._exit(0)


def _read_isolated(path: Path, ext: str) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """Run :func:`_read_native` in a forked child.

    Both open3d and pymeshlab crash the whole process (segfault, abort) on some corrupt
    files, e.g. a PLY face index past the vertex count; in a child that becomes an
    InputError. Forking costs ~10 ms; without fork (not POSIX) it runs in-process.
    """
    if not hasattr(os, "fork"):
        return _read_native(path, ext)
    rfd, wfd = os.pipe()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)  # 3.12+: fork with threads
        pid = os.fork()
    if pid == 0:
        os.close(rfd)
        _child(path, ext, wfd)
    os.close(wfd)
    chunks, deadline = [], time.monotonic() + READ_TIMEOUT_S
    with os.fdopen(rfd, "rb") as pipe:
        while True:
            ready, _, _ = select.select([pipe], [], [], max(0.0, deadline - time.monotonic()))
            if not ready:
                os.kill(pid, signal.SIGKILL)
                os.waitpid(pid, 0)
                raise InputError(path, f"reading took longer than {READ_TIMEOUT_S:.0f} s; the file may be corrupt")
            chunk = os.read(pipe.fileno(), 1 << 20)
            if not chunk:
                break
            chunks.append(chunk)
    _, status = os.waitpid(pid, 0)
    if not chunks:
        how = f"signal {os.WTERMSIG(status)}" if os.WIFSIGNALED(status) else f"exit {os.WEXITSTATUS(status)}"
        raise InputError(path, f"the {ext[1:].upper()} reader crashed on this file ({how}); it is probably corrupt")
    kind, payload = pickle.loads(b"".join(chunks))
    if kind == "error":
        raise InputError(path, payload)
    return payload


def _read(path: Path, ext: str) -> tuple[np.ndarray, np.ndarray, list[str]]:
    if ext in (".glb", ".gltf"):
        try:
            return read_gltf_triangles(path)
        except GLTFError as err:
            raise InputError(path, f"not a readable glTF file: {err}") from None
    if ext == ".ply":
        with open(path, "rb") as fh:
            if fh.read(3) != b"ply":
                raise InputError(path, "not a PLY file (no 'ply' header)")
    headers.check(path, ext)
    return _read_isolated(path, ext)


def _check_geometry(path: Path, v: np.ndarray, f: np.ndarray) -> None:
    """Raise InputError for data no repair can make sense of."""
    if len(v) == 0:
        raise InputError(path, "file contains no vertices: not a mesh")
    if len(f) == 0:
        raise InputError(path, f"mesh has no faces ({len(v)} vertices only; a point cloud is not supported)")
    bad = ~np.isfinite(v).all(axis=1)
    if bad.any():
        raise InputError(path, f"{int(bad.sum())} vertices have NaN or infinite coordinates")
    if f.min() < 0 or f.max() >= len(v):
        raise InputError(path, "faces reference vertices that do not exist")


def _check_flat(path: Path, v: np.ndarray) -> None:
    with np.errstate(over="ignore"):
        extent = np.ptp(v, axis=0)
    largest = float(extent.max())
    if not np.isfinite(largest):
        raise InputError(path, "coordinates are too large to process (beyond float64 range)")
    if largest == 0.0:
        raise InputError(path, "all vertices coincide: the mesh has no extent")
    # Thinnest extent along the principal axes, so a tilted plane is caught too (scaled
    # to the size first, so the covariance cannot overflow).
    centred = (v - v.mean(axis=0)) / largest
    _, vecs = np.linalg.eigh(centred.T @ centred)
    thin = float(np.ptp(centred @ vecs[:, 0])) * largest
    if thin <= FLAT_TOL * largest:
        raise InputError(path, f"mesh is flat (thickness {thin:.3g} vs size {largest:.3g}): it has no volume to abstract")


def _repair(v: np.ndarray, f: np.ndarray) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """Sound clean-up with pymeshlab; a note for every step that changed something."""
    ms = pymeshlab.MeshSet()
    ms.add_mesh(pymeshlab.Mesh(vertex_matrix=v, face_matrix=f.astype(np.int32)))
    notes = []

    def step(name: str, message: str, **kwargs) -> None:
        before = ms.current_mesh()
        nv, nf = before.vertex_number(), before.face_number()
        getattr(ms, name)(**kwargs)
        after = ms.current_mesh()
        dv, df = nv - after.vertex_number(), nf - after.face_number()
        if dv > 0 or df > 0:
            notes.append(message.format(v=dv, f=df))

    step("meshing_merge_close_vertices", "merged {v} duplicate vertices",
         threshold=pymeshlab.PercentageValue(100.0 * MERGE_TOL))
    if notes and ms.current_mesh().face_number() < len(f):
        # Merging collapses faces whose corners coincide; pymeshlab drops them at once.
        notes[-1] += f" ({len(f) - ms.current_mesh().face_number()} faces collapsed and were removed)"
    step("meshing_remove_duplicate_faces", "removed {f} duplicate faces")
    step("meshing_remove_null_faces", "removed {f} degenerate (zero-area) faces")
    step("meshing_remove_unreferenced_vertices", "removed {v} unreferenced vertices")
    m = ms.current_mesh()
    return (np.ascontiguousarray(m.vertex_matrix(), dtype=np.float64),
            np.ascontiguousarray(m.face_matrix(), dtype=np.int64), notes)


def topology_warnings(n_vertices: int, faces: np.ndarray) -> list[str]:
    """Warnings about boundary edges, non-manifold edges and connected components.

    Parameters
    ----------
    n_vertices : int
    faces : (m, 3) int64
    """
    edges = np.sort(faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1)
    _, uses = np.unique(edges[:, 0] * np.int64(n_vertices) + edges[:, 1], return_counts=True)
    out = []
    n_boundary = int((uses == 1).sum())
    if n_boundary:
        out.append(f"mesh is open ({n_boundary} boundary edges): inside/outside by generalized winding number, which bridges holes (stage.voxelize.sign)")
    n_nonmanifold = int((uses > 2).sum())
    if n_nonmanifold:
        out.append(f"mesh has {n_nonmanifold} non-manifold edges (shared by more than two faces)")
    # Vertex graph along the edges; every vertex is referenced after the repair, so its
    # components are the mesh's (isolated vertices would count as components otherwise).
    used = np.unique(faces)
    graph = coo_matrix((np.ones(len(edges)), (edges[:, 0], edges[:, 1])), shape=(n_vertices, n_vertices))
    _, labels = connected_components(graph, directed=False)
    n_comp = len(np.unique(labels[used]))
    if n_comp > 1:
        out.append(f"mesh has {n_comp} connected components: treated as one shape")
    return out


def load_mesh(path) -> tuple[Mesh, list[str]]:
    """Read, check and repair a triangle mesh.

    Parameters
    ----------
    path : str or Path
        A ``.glb``, ``.gltf``, ``.obj``, ``.ply``, ``.stl`` or ``.off`` file (any case).

    Returns
    -------
    mesh : Mesh
        Vertices ``(n, 3)`` float64 and faces ``(m, 3)`` int64, in the file's coordinates.
    notes : list of str
        Human-readable notes on what was repaired and warnings on what was noticed.

    Raises
    ------
    InputError
        Missing, empty, unknown or unreadable file; no faces; NaN/inf coordinates; a flat
        mesh.
    """
    path = Path(path)
    if not path.exists():
        raise InputError(path, "file not found")
    if not path.is_file():
        raise InputError(path, "not a file")
    ext = path.suffix.lower()
    if ext not in SUPPORTED:
        raise InputError(path, f"unknown mesh format '{path.suffix}' (supported: {', '.join(SUPPORTED)})")
    if path.stat().st_size == 0:
        raise InputError(path, "file is empty (0 bytes)")
    try:
        v, f, notes = _read(path, ext)
    except InputError:
        raise
    except Exception as err:  # noqa: BLE001 - a reader library failing on bad bytes
        detail = str(err).strip().splitlines()[0][:200] if str(err).strip() else ""
        raise InputError(path, f"could not read the file ({err.__class__.__name__}: {detail})") from None
    v = np.asarray(v, dtype=np.float64).reshape(-1, 3)
    f = np.asarray(f, dtype=np.int64).reshape(-1, 3)
    _check_geometry(path, v, f)
    # Flatness is judged on the referenced vertices only: a stray far-away vertex must
    # not hide that the surface itself is a plane.
    _check_flat(path, v[np.unique(f)])
    v, f, repairs = _repair(v, f)
    notes = notes + repairs
    if len(f) == 0:
        raise InputError(path, "mesh has no faces left after removing degenerate ones")
    _check_flat(path, v)
    notes += topology_warnings(len(v), f)
    return Mesh(vertices=v, faces=f), notes


@dataclass(frozen=True)
class SourceFile:
    """The input file itself, for writers that read more than geometry (materials, UVs).

    ``sha256`` makes the file's content part of the cache key of whatever reads it; both
    fields are empty when the mesh did not come from a file.
    """

    path: str = ""
    sha256: str = ""
