"""Metrics on tiny hand-computed examples (values chosen to be exact in binary floating point)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from depthfill.errors import InputError
from depthfill.eval import (DELTA_THRESHOLDS, ORIGINAL_DELTA_THRESHOLDS, DepthMetricsAccumulator,
                            NormalMetricsAccumulator, boundary_precision_recall, depth_metrics,
                            normal_metrics, subset_mask)

# five pixels: p1 G=1 D=1.5 (observed), p2 G=2 D=2 (hole), p3 G=4 D=5 (observed), p4 no truth, p5 G=2 D=0 (hole)
G = np.array([[1.0, 2.0, 4.0, 0.0, 2.0]])
D = np.array([[1.5, 2.0, 5.0, 7.0, 0.0]])
RAW = np.array([[1.0, 0.0, 4.0, 3.0, 0.0]])


def test_all_subset_hand_computed():
    m = depth_metrics(D, G, RAW, subset="all")
    # abs [.5, 0, 1, 2], rel [.5, 0, .25, 1], ratio [1.5, 1, 1.25, inf]
    assert m.n_pixels == 4
    assert m.rel == 0.375                       # median of [0, .25, .5, 1] = (.25 + .5) / 2
    assert m.rmse_median == math.sqrt(0.625)     # sqrt(median [0, .25, 1, 4]) = sqrt((.25 + 1) / 2)
    assert m.delta == (25.0, 25.0, 25.0, 75.0, 75.0)  # 1.25 is not < 1.25; inf fails all
    assert m.rmse == math.sqrt(5.25 / 4)
    assert m.mae == 0.875
    assert m.rel_mean == 0.4375
    assert m.thresholds == ORIGINAL_DELTA_THRESHOLDS


def test_observed_and_unobserved_subsets():
    obs = depth_metrics(D, G, RAW, subset="observed")        # p1, p3
    assert (obs.n_pixels, obs.rel, obs.mae) == (2, 0.375, 0.75)
    assert obs.delta == (0.0, 0.0, 0.0, 100.0, 100.0)
    assert obs.rmse_median == math.sqrt(0.625) and obs.rmse == math.sqrt(0.625)
    un = depth_metrics(D, G, RAW, subset="unobserved")       # p2, p5
    assert (un.n_pixels, un.rel, un.mae, un.rel_mean) == (2, 0.5, 1.0, 0.5)
    assert un.rmse_median == math.sqrt(2.0) and un.rmse == math.sqrt(2.0)
    assert un.delta == (50.0,) * 5
    np.testing.assert_array_equal(subset_mask(G, RAW, subset="unobserved"), [[False, True, False, False, True]])


def test_rmse_median_is_not_the_root_mean():
    # errors 0, 0, 3: the paper's "RMSE" is 0, the true RMSE is sqrt(3)
    m = depth_metrics(np.array([[1.0, 1.0, 4.0]]), np.ones((1, 3)))
    assert m.rmse_median == 0.0
    assert m.rmse == math.sqrt(3.0)


def test_pooling_over_frames_is_not_averaging():
    acc = DepthMetricsAccumulator()
    f1 = acc.add(np.ones((1, 3)), np.ones((1, 3)), np.zeros((1, 3)), name="a")   # errors 0, 0, 0
    f2 = acc.add(np.full((1, 1), 2.0), np.ones((1, 1)), np.zeros((1, 1)), name="b")  # error 1
    assert f1["unobserved"].rel == 0.0 and f2["unobserved"].rel == 1.0
    pooled = acc.result("unobserved")
    assert pooled.n_pixels == 4
    assert pooled.rel == 0.0                     # median of [0, 0, 0, 1], not the mean of medians (0.5)
    assert pooled.delta[0] == 75.0
    assert pooled.rmse == 0.5                    # sqrt(1 / 4)
    assert acc.result("observed").n_pixels == 0 and math.isnan(acc.result("observed").rel)
    assert [name for name, _ in acc.per_frame] == ["a", "b"] and len(acc) == 2


def test_accumulator_matches_single_frame_function():
    acc = DepthMetricsAccumulator()
    frame = acc.add(D, G, RAW)
    for s in ("all", "observed", "unobserved"):
        assert frame[s] == depth_metrics(D, G, RAW, subset=s)
        assert acc.result(s) == depth_metrics(D, G, RAW, subset=s)
    assert set(acc.summary()) == {"all", "observed", "unobserved"}


def test_accumulator_float32_storage_is_close(rng):
    g = rng.uniform(0.5, 5.0, (6, 7))
    d = g + rng.normal(0.0, 0.1, g.shape)
    raw = np.where(rng.random(g.shape) < 0.5, g, 0.0)
    a64, a32 = DepthMetricsAccumulator(), DepthMetricsAccumulator(dtype=np.float32)
    a64.add(d, g, raw)
    a32.add(d, g, raw)
    r64, r32 = a64.result("all"), a32.result("all")
    assert r32.rel == pytest.approx(r64.rel, rel=1e-6)
    assert r32.delta == r64.delta


def test_original_threshold_literal_differs_from_1_25_cubed():
    d = np.array([[1.95312]])            # 1.9531 < 1.95312 < 1.953125
    g = np.ones((1, 1))
    assert depth_metrics(d, g).delta[4] == 0.0
    assert depth_metrics(d, g, thresholds=DELTA_THRESHOLDS).delta[4] == 100.0


def test_negative_prediction_counts_as_zero():
    m = depth_metrics(np.array([[-1.0]]), np.ones((1, 1)))
    assert m.rel == 1.0 and m.delta == (0.0,) * 5


def test_depth_metrics_bad_input():
    with pytest.raises(InputError, match="shape mismatch"):
        depth_metrics(np.ones((2, 2)), np.ones((2, 3)))
    with pytest.raises(InputError, match="NaN"):
        depth_metrics(np.array([[np.nan]]), np.ones((1, 1)))
    with pytest.raises(InputError, match="raw"):
        depth_metrics(np.ones((2, 2)), np.ones((2, 2)), subset="unobserved")
    with pytest.raises(InputError, match="subset"):
        depth_metrics(np.ones((2, 2)), np.ones((2, 2)), np.ones((2, 2)), subset="holes")
    with pytest.raises(InputError, match="thresholds"):
        depth_metrics(np.ones((2, 2)), np.ones((2, 2)), thresholds=(0.5,))
    acc = DepthMetricsAccumulator()
    acc.add(np.ones((2, 2)), np.ones((2, 2)))
    with pytest.raises(InputError, match="without raw"):
        acc.result("observed")
    assert set(acc.summary()) == {"all"}


def _tilted(deg: float) -> list[float]:
    a = math.radians(deg)
    return [math.sin(a), 0.0, -math.cos(a)]


def test_normal_metrics_hand_computed():
    gt = np.array([[[0.0, 0.0, -1.0]] * 5])                              # (1, 5, 3)
    pred = np.array([[_tilted(0), _tilted(10), _tilted(20), _tilted(45), [0.0, 0.0, 0.0]]])
    m = normal_metrics(pred, gt)                             # the zero prediction: 180 degrees, not left out
    assert m.n_pixels == 5
    assert m.mean_deg == pytest.approx(51.0, abs=1e-9)                   # (0 + 10 + 20 + 45 + 180) / 5
    assert m.median_deg == pytest.approx(20.0, abs=1e-9)
    assert m.within == (40.0, 60.0, 60.0)
    inside = normal_metrics(pred, gt, np.array([[False, False, True, True, False]]))
    assert inside.n_pixels == 2 and inside.mean_deg == pytest.approx(32.5, abs=1e-9)
    acc = NormalMetricsAccumulator()
    acc.add(pred[:, :2], gt[:, :2])
    acc.add(pred[:, 2:4], gt[:, 2:4])
    assert acc.result().median_deg == pytest.approx(15.0, abs=1e-9)     # pooled: median of 0, 10, 20, 45
    with pytest.raises(InputError, match="shape mismatch"):
        normal_metrics(pred, gt[:, :4])
    with pytest.raises(InputError, match="mask"):
        normal_metrics(pred, gt, np.ones((2, 2), bool))


def test_boundary_precision_recall():
    pred = np.array([[1, 1, 0], [2, 0, 0]])
    gt = np.array([[1, 0, 0], [0, 0, 2]])
    s = boundary_precision_recall(pred, gt)
    assert (s[1].n_pred, s[1].n_gt, s[1].precision, s[1].recall) == (2, 1, 0.5, 1.0)
    assert s[1].f1 == pytest.approx(2 / 3)
    assert (s[2].precision, s[2].recall) == (0.0, 0.0) and math.isnan(s[2].f1)
    tol = boundary_precision_recall(pred, gt, tolerance_px=2)          # crease pixels 2 apart now match
    assert (tol[2].precision, tol[2].recall) == (1.0, 1.0)
    pooled = s[1] + tol[1]
    assert (pooled.n_pred, pooled.matched_pred) == (4, 3)            # with tolerance (0, 1) matches (0, 0)
    masked = boundary_precision_recall(pred, gt, valid=np.array([[True, False, True], [True, True, True]]))
    assert masked[1].precision == 1.0
    none = boundary_precision_recall(np.zeros((2, 3), int), gt)
    assert math.isnan(none[1].precision) and none[1].recall == 0.0
    with pytest.raises(InputError, match="shape mismatch"):
        boundary_precision_recall(pred, gt[:, :2])


def test_the_training_and_held_out_depth_metrics_equal_the_benchmarks():
    # train.metrics (validation, benchmarks/heldout_rooms.py) and eval.metrics (the benchmark) are one definition:
    # NaN raw = missing, no ground truth left out, a negative prediction counts as 0
    from depthfill.eval.metrics import depth_metrics as bench
    from depthfill.train.metrics import depth_metrics as train

    rng = np.random.default_rng(0)
    g = rng.uniform(1, 3, (20, 30))
    g[0, :5] = 0
    raw = g.copy()
    raw[5:10, 5:20] = 0
    raw[0, 10] = np.nan
    p = g + rng.normal(0, 0.05, g.shape)
    p[6, 6] = -0.5
    a, b = bench(p, g, raw, subset="unobserved"), train(p, g, ~(raw > 0))
    assert (a.n_pixels, a.rel, a.rmse, a.mae) == (b["n"], b["rel"], b["rmse"], b["mae"]) and b["n"] == 76
    assert train(p, g, np.ones_like(g, bool))["n"] == int((g > 0).sum())     # pixels without D* never count
