"""The geometry core: pure functions and compiled kernels (see the modules).

The kernels that loop over points or lines run on every core numba is given
(``NUMBA_NUM_THREADS``, by default all); each thread writes only its own points, and sums
are taken in one thread in a fixed order, so results do not depend on the thread count.
numba picks its threading layer at the first parallel call, TBB first; the TBB that open3d
loads is older than numba accepts (numba warns and passes over it), so the order here is
OpenMP, then numba's own work queue, TBB last. ``NUMBA_THREADING_LAYER`` still decides when
set.
"""

import os

import numba

if "NUMBA_THREADING_LAYER" not in os.environ and "NUMBA_THREADING_LAYER_PRIORITY" not in os.environ:
    numba.config.THREADING_LAYER_PRIORITY = ["omp", "workqueue", "tbb"]
