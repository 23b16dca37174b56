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


def test_decode_outputs_softmax_matches_the_definition_for_any_memory_layout():
    from depthfill.model.encoding import decode_outputs

    rng = np.random.default_rng(4)
    logits = rng.normal(scale=5.0, size=(3, 6, 8)).astype(np.float32)
    e = np.exp(logits.astype(np.float64) - logits.max(axis=0))
    want = (e / e.sum(axis=0)).transpose(1, 2, 0)
    channels_last = np.ascontiguousarray(logits.transpose(1, 2, 0)).transpose(2, 0, 1)  # torch's CL layout
    for y in (logits, channels_last):
        got = decode_outputs({"boundaries": y}, (6, 8), (6, 8))["boundary_probs"]
        assert got.shape == (6, 8, 3) and got.dtype == np.float32
        np.testing.assert_allclose(got, want, atol=1e-6)
    np.testing.assert_array_equal(logits, channels_last)  # the input is not modified
    up = decode_outputs({"boundaries": logits}, (6, 8), (12, 16))["boundary_probs"]  # resized: still sums to 1
    assert up.shape == (12, 16, 3)
    np.testing.assert_allclose(up.sum(axis=-1), 1.0, atol=1e-6)
