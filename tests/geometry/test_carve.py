import numpy as np

from lightsq import shapes
from lightsq.geometry.carve import carve_into, carve_values, truncate
from lightsq.geometry.grid import Grid


def test_carving_cases_of_eq6():
    sdf = np.array([-0.3, -0.3, -0.3, 0.2, 0.2])
    phi = np.array([-0.1, 0.05, 0.5, -0.2, 0.3])
    out = carve_values(sdf, phi)
    # inside both: -phi (now exterior); inside shape, outside primitive: max(-phi, sdf);
    # exterior untouched even where the primitive covers it.
    assert np.allclose(out, [0.1, -0.05, -0.3, 0.2, 0.2])
    assert np.allclose(truncate(out, 0.08), [0.08, -0.05, -0.08, 0.08, 0.08])


def test_carving_keeps_dtype_and_input():
    sdf = np.full(4, -1.0, dtype=np.float32)
    before = sdf.copy()
    out = carve_values(sdf, np.array([-0.5, 0.5, 2.0, -3.0]))
    assert out.dtype == np.float32 and np.array_equal(sdf, before)


def test_carving_piece_by_piece_reads_as_carving_whole():
    grid = Grid(24)
    sdf = shapes.union_sdf(grid.centers(), shapes.table())[0].reshape(grid.shape).astype(np.float32)
    prim = shapes.part([0.5, 1.0], [0.5, 0.3, 0.2], [0.1, 0.0, 0.1])
    whole, pieces = sdf.copy(), sdf.copy()
    carve_into(whole, grid, prim)
    # Three boxes that tile the grid, each carved on its own.
    for lo, hi in (((0, 0, 0), (12, 24, 24)), ((12, 0, 0), (24, 12, 24)), ((12, 12, 0), (24, 24, 24))):
        carve_into(pieces, grid, prim, within=(lo, hi))
    assert np.array_equal(whole, pieces) and not np.array_equal(whole, sdf)
