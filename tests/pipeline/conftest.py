"""Fixtures of the pipeline tests."""
import numpy as np
import pytest

from tests.pipeline.test_complete import ExactNetwork
from tests.solve.test_solve_depth import blob_holes, box_room, crease_weight


@pytest.fixture(scope="module")
def room():
    """A box room with 30% blob holes and a perfect stand-in network: color, raw depth (m), K, network."""
    depth, normals, ids, K = box_room(48, 64)
    raw = np.where(blob_holes(48, 64, 0.3, seed=3), 0, depth).astype(np.float32)
    color = np.full((48, 64, 3), 128, np.uint8)
    return color, raw, K, ExactNetwork(normals, 1 - crease_weight(ids))
