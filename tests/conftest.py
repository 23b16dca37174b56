"""Shared fixtures: the read-only data folder beside the checkout, tiny synthetic scenes."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[1]
SHARED_DATA = (REPO.parent / "shared" / "data").resolve()


def shared_data(sub: str) -> Path:
    """Path of a folder in ../shared/data; skips the test with a clear message when it is absent."""
    path = SHARED_DATA / sub
    if not path.exists():
        pytest.skip(f"needs ../shared/data/{sub} beside the checkout (not found at {path})")
    return path


@pytest.fixture
def rng():
    return np.random.default_rng(12345)


@pytest.fixture(scope="module")
def ray_cluster():
    """A local Ray cluster for one test module (2 CPUs, a 200 MB object store, no dashboard), shut down after
    it; skips without the ray extra."""
    ray = pytest.importorskip("ray", reason="needs the ray extra: pip install 'depthfill[ray]'")
    ray.init(num_cpus=2, object_store_memory=200 * 1024 ** 2, include_dashboard=False, log_to_driver=False,
             logging_level="error")
    try:
        yield ray
    finally:
        ray.shutdown()
