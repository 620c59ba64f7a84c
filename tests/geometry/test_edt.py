"""The compiled distance transform against SciPy's."""

import numpy as np
import pytest
from scipy import ndimage

from lightsq.geometry import edt


# The last two boxes are over edt.PARALLEL_MIN: their lines run on all threads.
@pytest.mark.parametrize("shape", [(9, 11, 7), (1, 10, 10), (30, 25, 20), (40, 36, 30)])
def test_squared_edt_is_scipys(shape):
    rng = np.random.default_rng(sum(shape))
    for share in (0.02, 0.4):
        features = rng.random(shape) < share
        features.flat[0] = True
        want = ndimage.distance_transform_edt(~features) ** 2
        got = edt.squared_edt(features)
        np.testing.assert_array_equal(got, np.round(want))
    assert np.all(np.isinf(edt.squared_edt(np.zeros((3, 4, 5), bool))))
