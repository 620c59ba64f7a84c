import os
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
# experiments/ is no package of the install: its scripts run from the repository root,
# and their tests import them from there.
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))
SHARED_DATA = REPO.parent / "shared" / "data"
if os.environ.get("PYTEST_XDIST_WORKER"):
    # One worker per core: the kernels run on one thread in each, and in the runs the tests
    # start, or the workers' OpenMP threads wait on each other's cores. Set before numba is
    # imported: it reads this once and refuses another value once its threads run.
    os.environ.setdefault("NUMBA_NUM_THREADS", "1")


@pytest.fixture(scope="session")
def shared_data():
    """The real meshes beside the repository; tests that need them skip without them."""
    if not SHARED_DATA.is_dir():
        pytest.skip("shared mesh data not available")
    return SHARED_DATA


@pytest.fixture(autouse=True, scope="session")
def _single_blas_thread():
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    yield
