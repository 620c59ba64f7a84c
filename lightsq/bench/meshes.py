"""Which meshes a benchmark runs on: ``data=`` (folders, globs, files) to named mesh paths.

A mesh is named by its path relative to the data root (``classic/teapot.obj``): the root
is the folder given, a glob's folder before its first wildcard, a file's folder, or the
common folder of several entries. The name is what ``results.csv`` shows; :func:`slug`
turns it into a folder name for the job's run folder.

This module imports nothing heavy: it runs in the launcher process and its workers.
"""

from __future__ import annotations

import fnmatch
import glob
import os
from dataclasses import dataclass
from pathlib import Path

#: File types lightsq reads (kept equal to ``lightsq.io.mesh.SUPPORTED`` by a test; not
#: imported from there because that module loads open3d).
MESH_SUFFIXES = (".glb", ".gltf", ".obj", ".ply", ".stl", ".off")


class DataError(ValueError):
    """``data=`` names nothing to benchmark; the message says what was looked at."""


@dataclass(frozen=True)
class MeshEntry:
    """One input mesh: its name (relative to the data root) and its absolute path."""

    name: str
    path: Path


def _entries(data) -> list[str]:
    if data is None or (isinstance(data, str) and not data.strip()):
        raise DataError("data= is not set: give a folder, a glob or a list of them "
                        "(e.g. data=../shared/data or data='meshes/*.glb')")
    if isinstance(data, (str, os.PathLike)):
        return [str(data)]
    return [str(d) for d in data]


def _glob_root(pattern: str) -> Path:
    """The folder of a glob before its first wildcard."""
    parts = Path(pattern).parts
    first = next((i for i, p in enumerate(parts) if glob.has_magic(p)), len(parts))
    return Path(*parts[:first]) if first else Path(".")


def _expand(entry: str, base: Path) -> tuple[Path, list[Path]]:
    """The root and the mesh files of one ``data`` entry."""
    path = Path(os.path.expanduser(entry))
    if not path.is_absolute():
        path = base / path
    if glob.has_magic(str(path)):
        root = _glob_root(str(path))
        hits = [Path(p) for p in glob.glob(str(path), recursive=True)]
        files = []
        for hit in hits:
            files += _walk(hit) if hit.is_dir() else [hit]
        return root, files
    if path.is_dir():
        return path, _walk(path)
    if path.is_file():
        return path.parent, [path]
    raise DataError(f"data entry '{entry}': no such file or folder ({path})")


def _walk(folder: Path) -> list[Path]:
    return [p for p in folder.rglob("*") if p.is_file()]


def find_meshes(data, base=".", exclude=()) -> list[MeshEntry]:
    """The meshes ``data`` names, sorted by name.

    Parameters
    ----------
    data : str or sequence of str
        Folders (searched recursively), glob patterns (``**`` allowed) or mesh files;
        relative paths are taken from ``base``.
    base : path
        The folder the benchmark was started in.
    exclude : sequence of str
        fnmatch patterns on mesh names (``reference/*``) to leave out.

    Returns
    -------
    list of MeshEntry
        Only files with a mesh suffix; a name appears once.

    Raises
    ------
    DataError
        An entry names nothing, or nothing is left to run.
    """
    base = Path(base).resolve()
    roots, files = [], []
    for entry in _entries(data):
        root, found = _expand(entry, base)
        roots.append(root.resolve())
        files += [f.resolve() for f in found if f.suffix.lower() in MESH_SUFFIXES]
    root = Path(os.path.commonpath([str(r) for r in roots]))
    by_name: dict[str, Path] = {}
    for f in sorted(set(files)):
        name = f.relative_to(root).as_posix() if f.is_relative_to(root) else f.as_posix()
        if not any(fnmatch.fnmatchcase(name, pat) for pat in exclude):
            by_name[name] = f
    if not by_name:
        raise DataError(f"data={_show(data)}: no mesh files ({', '.join(MESH_SUFFIXES)}) "
                        f"found under {root}" + (f" after exclude={list(exclude)}" if exclude else ""))
    return [MeshEntry(n, p) for n, p in sorted(by_name.items())]


def _show(data) -> str:
    return data if isinstance(data, str) else "[" + ",".join(map(str, data)) + "]"


def slug(name: str) -> str:
    """A folder name for a mesh name: ``classic/teapot.obj`` -> ``classic__teapot.obj``."""
    out = name.replace("\\", "/").strip("/").replace("/", "__")
    return "".join(c if c.isalnum() or c in "._-+" else "_" for c in out) or "_"


def mesh_path(data, name: str, base=".", exclude=()) -> Path:
    """The path of the mesh called ``name`` in ``data``."""
    for entry in find_meshes(data, base, exclude):
        if entry.name == name:
            return entry.path
    raise DataError(f"mesh '{name}' is not in data={_show(data)}")
