"""Cheap checks of a mesh file before a C++ reader sees it.

open3d and pymeshlab allocate what a file's header claims before reading its body, so a
30-byte OFF claiming 10⁸ vertices costs gigabytes; and both drop OBJ faces whose indices
name no vertex without a word. These checks read the header (or, for OBJ, the face lines)
in Python and refuse such files with :class:`~lightsq.errors.InputError`:

* OFF, PLY: every element needs some bytes of the body (at least ``_MIN_BYTES`` per
  vertex and per face, the smallest binary encoding), so claimed counts are bounded by
  the file's size.
* binary STL: the triangle count must match the file's size (84 + 50 bytes a triangle).
* OBJ: every face index must name a vertex (1-based, or negative: relative to the last);
  and the coordinates must survive the OBJ readers' 32-bit floats (a box scaled by 1e40
  would read as infinite, one scaled by 1e-300 as a point), else the reason is said.
"""

from __future__ import annotations

import re
import struct
from pathlib import Path

import numpy as np

from lightsq.errors import InputError

#: Fewest bytes one vertex or face takes in any encoding (three 1-byte properties; a
#: 1-byte count and three 1-byte indices).
_MIN_BYTES = {"vertex": 3, "face": 4}
_HEADER_BYTES = 1 << 16


def check(path: Path, ext: str) -> None:
    """Raise InputError when ``path``'s header claims more than its size can hold."""
    size = path.stat().st_size
    if ext == ".off":
        _check_counts(path, size, _off_counts(path))
    elif ext == ".ply":
        _check_counts(path, size, _ply_counts(path))
    elif ext == ".stl":
        _check_stl(path, size)
    elif ext == ".obj":
        _check_obj(path)


def _check_counts(path: Path, size: int, counts: dict[str, int]) -> None:
    need = sum(n * _MIN_BYTES[kind] for kind, n in counts.items())
    if any(n < 0 for n in counts.values()) or need > size:
        claimed = " and ".join(f"{n} {kind}s".replace("vertexs", "vertices")
                               for kind, n in counts.items())
        raise InputError(path, f"header claims {claimed}, more than a file of {size} bytes "
                               "can hold: the file is truncated or corrupt")


def _head(path: Path) -> bytes:
    with open(path, "rb") as fh:
        return fh.read(_HEADER_BYTES)


def _off_counts(path: Path) -> dict[str, int]:
    words = []
    for line in _head(path).split(b"\n")[:64]:
        words += line.split(b"#", 1)[0].split()
        if len(words) >= 3:
            break
    # "OFF" (or COFF, NOFF, ...) then "nv nf ne", on the same line or the next ones.
    if words and not words[0].lstrip(b"-+").isdigit():
        words = words[1:]
    try:
        return {"vertex": int(words[0]), "face": int(words[1])}
    except (IndexError, ValueError):
        raise InputError(path, "not an OFF file (no vertex and face counts in its header)") from None


def _ply_counts(path: Path) -> dict[str, int]:
    head = _head(path)
    end = head.find(b"end_header")
    if end < 0:
        raise InputError(path, "not a readable PLY file (no end_header in its first 64 KiB)")
    counts = {}
    for m in re.finditer(rb"^element\s+(vertex|face)\s+(-?\d+)\s*$", head[:end], re.M):
        counts[m.group(1).decode()] = int(m.group(2))
    return counts


def _check_stl(path: Path, size: int) -> None:
    head = _head(path)
    if head[:5].lower() == b"solid" and b"facet" in head[:1024].lower():
        return  # ASCII STL: no count to trust, the reader's memory follows the file's size
    if size < 84:
        raise InputError(path, f"not an STL file ({size} bytes: shorter than a binary STL header)")
    (n,) = struct.unpack_from("<I", head, 80)
    if 84 + 50 * n > size:
        raise InputError(path, f"binary STL header claims {n} triangles, more than a file of "
                               f"{size} bytes can hold: the file is truncated or corrupt")


def _check_obj(path: Path) -> None:
    n_vertices, coords = 0, []
    for line in path.read_bytes().splitlines():
        words = line.split(b"#", 1)[0].split()
        if not words:
            continue
        if words[0] == b"v":
            n_vertices += 1
            coords.append(words[1:4])
        elif words[0] == b"f":
            for token in words[1:]:
                first = token.split(b"/", 1)[0]
                try:
                    k = int(first)
                except ValueError:
                    raise InputError(path, f"face index {first.decode(errors='replace')!r} is "
                                           "not an integer") from None
                if k == 0 or abs(k) > n_vertices:
                    raise InputError(path, f"a face refers to vertex {k}, but only {n_vertices} "
                                           "vertices are defined before it")
    _check_single_precision(path, coords)


def _check_single_precision(path: Path, coords: list[list[bytes]]) -> None:
    """Refuse coordinates whose bounding box 32-bit floats cannot hold or resolve."""
    try:
        v = np.array(coords, dtype=np.float64)
    except ValueError:
        return  # malformed vertex lines: the reader reports them
    if v.ndim != 2 or v.shape[1] != 3 or not np.isfinite(v).all():
        return  # the reader and the loader's checks name these
    with np.errstate(over="ignore"):
        extent = float(np.ptp(v, axis=0).max()) if len(v) else 0.0
        v32 = v.astype(np.float32)
    if not np.isfinite(v32).all():
        raise InputError(path, f"coordinates up to {np.abs(v).max():.3g} exceed the 32-bit "
                               "floats the OBJ reader uses: rescale the mesh")
    if extent > 0 and float(np.ptp(v32.astype(np.float64), axis=0).max()) < 0.5 * extent:
        raise InputError(path, f"the mesh's extent {extent:.3g} is too small for the 32-bit "
                               "floats the OBJ reader uses: rescale the mesh")
