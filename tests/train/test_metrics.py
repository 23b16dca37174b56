"""Validation metrics with exact answers."""
import numpy as np
import pytest

from depthfill.train.metrics import (BoundaryAccumulator, NormalAccumulator, angles_deg, depth_metrics,
                                     normal_stats)


def test_angles_and_stats():
    z = np.array([0, 0, -1.0])
    x = np.array([1.0, 0, 0])
    d45 = np.array([1.0, 0, -1.0])
    pred = np.stack([z, x, d45, np.zeros(3)])
    ang = angles_deg(pred, np.stack([z] * 4))
    np.testing.assert_allclose(ang[:3], [0, 90, 45], atol=1e-9)
    assert np.isnan(ang[3])
    s = normal_stats(ang)
    assert s["n"] == 3 and s["median"] == pytest.approx(45) and s["mean"] == pytest.approx(45)
    assert s["a11"] == pytest.approx(100 / 3) and s["a30"] == pytest.approx(100 / 3)


def test_normal_accumulator_separates_holes():
    target = np.zeros((1, 3, 3), np.float32)
    target[..., 2] = -1
    target[0, 2] = 0  # no target at the last pixel
    pred = target.copy()
    pred[0, 0] = [1, 0, 0]  # 90 degrees, observed
    pred[0, 1] = [0, 1, -1]  # 45 degrees, a hole
    raw = np.array([[1.0, 0.0, 0.0]])
    acc = NormalAccumulator()
    acc.add(pred, target, raw)
    r = acc.result()
    assert r["all"]["n"] == 2 and r["all"]["median"] == pytest.approx(67.5, abs=1e-4)
    assert r["holes"]["n"] == 1 and r["holes"]["median"] == pytest.approx(45, abs=1e-4)


def test_normal_accumulator_counts_a_prediction_without_direction_as_wrong():
    """The pixel set is the target's: a NaN or zero predicted normal is 180 degrees off, not left out."""
    target = np.zeros((1, 4, 3), np.float32)
    target[..., 2] = -1
    pred = target.copy()
    pred[0, 1] = [1, 0, 0]        # 90 degrees
    pred[0, 2] = np.nan           # no direction
    pred[0, 3] = 0                # no direction
    acc = NormalAccumulator()
    acc.add(pred, target, np.zeros((1, 4)))
    r = acc.result()
    assert r["all"]["n"] == 4 and r["all"]["median"] == pytest.approx(135.0)
    assert r["holes"]["n"] == 4 and r["all"]["a11"] == pytest.approx(25.0)
    acc = NormalAccumulator()
    acc.add(pred, target, np.ones((1, 4)), valid=np.array([[True, True, False, False]]))
    assert acc.result()["all"]["n"] == 2 and acc.result()["holes"]["n"] == 0


def test_boundary_precision_recall():
    labels = np.array([[0, 1, 1, 2]])
    pred = np.array([[1, 1, 0, 2]])
    acc = BoundaryAccumulator()
    acc.add(pred, labels, np.ones_like(labels, bool))
    r = acc.result()
    assert r["occlusion"] == {"precision": 0.5, "recall": 0.5}
    assert r["crease"] == {"precision": 1.0, "recall": 1.0}


def test_depth_metrics():
    g = np.array([1.0, 2.0, 4.0])
    d = np.array([1.1, 2.0, 3.0])
    m = depth_metrics(d, g, np.ones(3, bool))
    assert m["rel"] == pytest.approx(0.1) and m["mae"] == pytest.approx(1.1 / 3)
    assert m["d125"] == pytest.approx(200 / 3)  # 4 vs 3 is off by 1.33 > 1.25


def test_depth_metrics_refuses_shapes_that_would_broadcast():
    from depthfill.errors import InputError

    with pytest.raises(InputError, match="must have one shape"):
        depth_metrics(np.ones((2, 2, 1)), np.ones((2, 2)), np.ones((2, 2), bool))
