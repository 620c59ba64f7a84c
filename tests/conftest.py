import os
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
SHARED_DATA = REPO.parent / "shared" / "data"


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
