"""voxelize's cost against the face count, on spheres tessellated as finely as asked.

    python -m experiments.voxelize [--faces 100000 1000000 5000000] [--resolution 100]

Each face count is an Open3D UV sphere (radius 0.8, ``2 n (n - 1)`` triangles for ``n``
rings) voxelized by the default stage settings, after one small warm-up run (the kernels
compile on a machine's first use). Prints faces, seconds and the process's peak memory.
"""

from __future__ import annotations

import argparse
import math
import resource
import sys
import time

import numpy as np
import open3d as o3d

from lightsq.io.mesh import Mesh
from lightsq.stages.voxelize import Voxelize


def sphere(faces: int) -> Mesh:
    """A UV sphere with about ``faces`` triangles."""
    n = max(4, int(round((1 + math.sqrt(1 + faces)) / 2)))
    m = o3d.geometry.TriangleMesh.create_sphere(radius=0.8, resolution=n)
    return Mesh(np.asarray(m.vertices, np.float64), np.asarray(m.triangles, np.int64))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--faces", type=int, nargs="+", default=[100_000, 1_000_000, 5_000_000])
    ap.add_argument("--resolution", type=int, default=100)
    args = ap.parse_args(argv)
    stage = Voxelize(resolution=args.resolution)
    stage(sphere(1000))
    print(f"{'faces':>10s}{'seconds':>10s}{'peak MB':>10s}")
    for n in args.faces:
        mesh = sphere(n)
        t = time.perf_counter()
        stage(mesh)
        peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
        print(f"{len(mesh.faces):>10d}{time.perf_counter() - t:>10.2f}{peak:>10.0f}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
