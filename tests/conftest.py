"""Test setup: CUDA kernels run in numba's simulator (no GPU here), set before numba loads.

Tests marked `gpu` need a real GPU and run only where one is present (`GSPH_TEST_GPU=1`, which
also turns the simulator off)."""

import os
import sys
from pathlib import Path

# numba's OpenMP threads spin between the many tiny parallel launches of the test cases; on a
# loaded 2-core machine that costs milliseconds per launch (passive: tens of microseconds).
os.environ.setdefault("OMP_WAIT_POLICY", "passive")

if os.environ.get("GSPH_TEST_GPU") != "1":
    os.environ["NUMBA_ENABLE_CUDASIM"] = "1"

import pytest

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared"
sys.path.insert(0, str(Path(__file__).parent))


def pytest_collection_modifyitems(config, items):
    if os.environ.get("GSPH_TEST_GPU") == "1":
        return
    skip = pytest.mark.skip(reason="needs a real CUDA GPU (set GSPH_TEST_GPU=1 on a GPU machine)")
    for item in items:
        if "gpu" in item.keywords:
            item.add_marker(skip)


@pytest.fixture
def root():
    return ROOT


@pytest.fixture
def single_thread():
    """Small runs: numba's parallel launches cost more than they save on a few hundred particles."""
    import numba

    n = numba.get_num_threads()
    numba.set_num_threads(1)
    yield
    numba.set_num_threads(n)
