"""The network's input encoding (depthfill.model.encoding)."""
from __future__ import annotations

import numpy as np


def test_the_networks_depth_resize_is_the_training_datas():
    from depthfill.geometry import resize_with_intrinsics
    from depthfill.model.encoding import resize_depth
    from depthfill.types import Intrinsics

    d = np.arange(1, 7, dtype=np.float32)[None].repeat(3, 0)        # 6 px wide
    ref, _ = resize_with_intrinsics(d, Intrinsics(5.0, 5.0, 2.5, 1.0, 6, 3), (4, 3), interpolation="nearest")
    np.testing.assert_array_equal(resize_depth(d, (3, 4)), ref)     # INTER_NEAREST gave [1 2 4 5], not [1 3 4 6]
