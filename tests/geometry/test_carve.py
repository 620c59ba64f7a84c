import numpy as np

from lightsq.geometry.carve import carve_values, truncate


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
