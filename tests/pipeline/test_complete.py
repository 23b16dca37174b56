"""depthfill.complete: the pipeline with a stand-in network (exact normals/boundaries), no-drift guard."""
import numpy as np
import pytest

from depthfill import InputError, Intrinsics
from depthfill.pipeline import complete, underconstrained_regions
from tests.pipeline.test_bad_input import AnyNetwork
from tests.solve.test_solve_depth import blob_holes, box_room, crease_weight


class ExactNetwork:
    """Predicts given normals and boundary probabilities (what a perfect network would)."""

    def __init__(self, normals, p_occlusion):
        self.normals = normals.astype(np.float32)
        self.p = p_occlusion.astype(np.float32)
        self.calls = 0

    def predict(self, color, depth=None):
        self.calls += 1
        probs = np.stack([1 - self.p, self.p, np.zeros_like(self.p)], -1)
        return {"normals": self.normals, "boundary_probs": probs}


def room_with_floating_panel(H=48, W=64):
    """The box room plus a fronto-parallel panel in front of the back wall: the panel is entirely missing
    in the raw depth and its outline is an occlusion boundary, so nothing observed ties it down."""
    depth, normals, ids, K = box_room(H, W)
    panel = np.zeros((H, W), bool)
    panel[18:30, 24:40] = True
    depth = depth.copy()
    depth[panel] = 1.0
    normals = normals.copy()
    normals[panel] = (0, 0, -1)
    ids = ids.copy()
    ids[panel] = 9
    p_occ = 1 - crease_weight(ids)  # boundaries at creases and around the panel
    return depth, normals, ids, K, panel, p_occ


def test_complete_with_exact_network_recovers_room():
    depth, normals, ids, K = box_room()
    holes = blob_holes(*depth.shape, 0.3, 11)
    from tests.solve.test_solve_depth import isolated

    holes &= ~isolated(ids, crease_weight(ids))
    raw = np.where(holes, 0.0, depth).astype(np.float32)
    net = ExactNetwork(normals, 1 - crease_weight(ids))
    color = np.zeros(depth.shape + (3,), np.uint8)
    # W = (1 - P)^3 with P in {0, 1} is exactly the crease weight of the solver tests
    # border_band=0: the holes reaching the image's edge use the normals too (the default band leaves them to the
    # smoothness term, tests/pipeline/test_border_band.py)
    res = complete(color, raw, K, predictor=net, border_band=0)
    assert np.abs(res.depth - depth)[holes].max() < 1e-3
    assert res.method == "ours" and net.calls == 1 and not res.underconstrained.any()
    assert set(res.timings) >= {"network", "solve", "total"} and res.confidence[~holes].min() == 1
    rec = res.record()
    assert rec["underconstrained_pixels"] == 0 and rec["solver"]["backend"] in ("schur", "cholmod", "superlu")


def test_enclosed_region_is_flagged_bounded_and_does_not_drift():
    depth, normals, ids, K, panel, p_occ = room_with_floating_panel()
    raw = np.where(panel, 0.0, depth).astype(np.float32)
    under = underconstrained_regions(raw, normals, (1 - p_occ) ** 3)
    # the panel's interior is cut off (its outline pixels have W = 0 but touch observed neighbours' tangents)
    assert under[20:28, 26:38].all() and not under[~panel].any()
    res = complete(np.zeros(depth.shape + (3,), np.uint8), raw, K, predictor=ExactNetwork(normals, p_occ))
    assert res.underconstrained[20:28, 26:38].all()
    assert np.all(res.confidence[res.underconstrained] == 0)
    obs = raw[raw > 0]
    assert res.depth.min() >= 0.5 * obs.min() - 1e-6 and res.depth.max() <= 1.5 * obs.max() + 1e-6
    # the fallback (smoothness fill) stays within the surrounding depths instead of drifting
    assert np.abs(res.depth[panel] - np.median(depth[~panel])).max() < 1.5


def test_options_preserve_observed_max_range_output_size():
    depth, normals, ids, K = box_room()
    rng = np.random.default_rng(0)
    raw = np.where(blob_holes(*depth.shape, 0.3, 2), 0.0, depth + rng.normal(scale=0.005, size=depth.shape))
    raw = raw.astype(np.float32)
    net = ExactNetwork(normals, 1 - crease_weight(ids))
    color = np.zeros(depth.shape + (3,), np.uint8)
    res = complete(color, raw, K, predictor=net, preserve_observed=True)
    np.testing.assert_array_equal(res.depth[raw > 0], raw[raw > 0])
    res = complete(color, raw, K, predictor=net, max_range=1.5)
    assert res.depth.max() <= 1.5
    res = complete(color, raw, K, predictor=net, output_size=(128, 96))
    assert res.depth.shape == (96, 128) and res.intrinsics.width == 128
    assert res.intrinsics.fx == pytest.approx(2 * K.fx)


def test_sparse_lidar_like_input():
    depth, normals, ids, K = box_room()
    rng = np.random.default_rng(3)
    keep = rng.random(depth.shape) < 300 / depth.size
    raw = np.where(keep, depth, 0.0).astype(np.float32)
    res = complete(np.zeros(depth.shape + (3,), np.uint8), raw, K,
                   predictor=ExactNetwork(normals, 1 - crease_weight(ids)))
    rel = np.abs(res.depth - depth) / depth
    assert np.median(rel[~keep]) < 0.01


def test_baseline_method_and_depth_estimation_mode():
    depth, normals, ids, K = box_room(24, 32, f=25.0)
    raw = np.where(blob_holes(24, 32, 0.3, 1), 0.0, depth).astype(np.float32)
    res = complete(np.zeros((24, 32, 3), np.uint8), raw, K, method="smooth")
    assert res.method == "smooth" and res.normals is None and np.all(res.depth > 0)
    with pytest.raises(InputError, match="anchor"):
        complete(np.zeros((24, 32, 3), np.uint8), np.zeros((24, 32), np.float32), K, method="smooth")
    res = complete(np.zeros((24, 32, 3), np.uint8), np.zeros((24, 32), np.float32), K,
                   predictor=ExactNetwork(normals, 1 - crease_weight(ids)), anchor_depth=3.0)
    assert res.depth[12, 16] == pytest.approx(3.0, abs=1e-3)
    assert not res.confidence.any()  # nothing was observed: the made-up anchor is no observation


@pytest.mark.parametrize("case,match", [
    ("size", "must be registered at the same size"),
    ("uint16", "float metres"),
    ("inf", "infinite"),  # NaN = missing: tests/reliability
    ("pp", "principal point"),
    ("color", "uint8"),
])
def test_bad_input(case, match):
    depth, normals, ids, K = box_room(24, 32, f=25.0)
    color = np.zeros((24, 32, 3), np.uint8)
    raw = depth.astype(np.float32)
    if case == "size":
        color = np.zeros((20, 32, 3), np.uint8)
    if case == "uint16":
        raw = (depth * 1000).astype(np.uint16)
    if case == "inf":
        raw = raw.copy()
        raw[0, 0] = np.inf
    if case == "pp":
        K = Intrinsics(25.0, 25.0, 80.0, 12.0)
    if case == "color":
        color = color.astype(np.float32)
    with pytest.raises(InputError, match=match):
        complete(color, raw, K, method="smooth")


@pytest.mark.parametrize("cholmod", [True, False])
def test_harmonic_fill_is_exact_on_a_ramp_and_touches_only_the_mask(cholmod, monkeypatch):
    from depthfill.pipeline import harmonic_fill
    from depthfill.solve import backends

    if cholmod and not backends.HAVE_CHOLMOD:
        pytest.skip("scikit-sparse (CHOLMOD) is not installed: the SuperLU case runs")
    monkeypatch.setattr(backends, "HAVE_CHOLMOD", cholmod)

    yy, xx = np.mgrid[0:20, 0:30]
    ramp = 1.0 + 0.02 * xx + 0.01 * yy
    mask = np.zeros((20, 30), bool)
    mask[5:12, 8:20] = True
    broken = np.where(mask, 7.0, ramp)
    out = harmonic_fill(broken, mask)
    np.testing.assert_allclose(out, ramp, atol=1e-10)  # a linear function is harmonic
    np.testing.assert_array_equal(out[~mask], broken[~mask])


def test_the_refill_replaces_a_drifted_region_by_the_smoothness_fill_of_its_surroundings():
    # refill_and_bound's own job, apart from the bound: a cut-off region's solved depth (here 50 m: drifted) is
    # replaced by the harmonic fill from the depth around it
    from depthfill.solve.refill import harmonic_fill, refill_and_bound

    depth, normals, ids, K, panel, p_occ = room_with_floating_panel()
    raw = np.where(panel, 0.0, depth).astype(np.float32)
    w = (1 - p_occ) ** 3
    solved = depth.astype(np.float64).copy()
    under = underconstrained_regions(raw, normals, w)
    solved[under] = 50.0
    out, got_under, n_clamped = refill_and_bound(solved, raw, normals, w, bound_margin=None)
    np.testing.assert_array_equal(got_under, under)
    np.testing.assert_allclose(out[under], harmonic_fill(solved, under)[under])
    ring = depth[~panel]
    assert n_clamped == 0 and ring.min() - 1e-6 <= out[under].min() and out[under].max() <= ring.max() + 1e-6


def test_hole_tangent_scale_and_bound_margin_change_what_they_say():
    from depthfill import solve_depth

    depth, normals, ids, K = box_room()
    raw = np.where(blob_holes(*depth.shape, 0.3, 2), 0.0, depth).astype(np.float32)
    noisy = normals + np.random.default_rng(1).normal(scale=0.1, size=normals.shape)   # a network's, not exact:
    noisy[..., 2] = -np.abs(noisy[..., 2])                                              # the hole scale matters
    normals = (noisy / np.linalg.norm(noisy, axis=-1, keepdims=True)).astype(np.float32)
    net = ExactNetwork(normals, 1 - crease_weight(ids))
    color = np.zeros(depth.shape + (3,), np.uint8)
    hole = raw == 0
    # scale 1 and no band: the paper's energy, solve_depth's with the network's weights
    paper = complete(color, raw, K, predictor=net, hole_tangent_scale=1.0, border_band=0.0).depth
    ref, _ = solve_depth(raw, normals, crease_weight(ids) ** 3, K)
    np.testing.assert_allclose(paper, ref, atol=1e-5)
    scaled = complete(color, raw, K, predictor=net, hole_tangent_scale=0.1, border_band=0.0).depth
    assert np.abs(scaled - paper)[hole].max() > 1e-3
    # normals no surface has, outweighing the data, pull the solve towards 0 m, below the observed range:
    # clamped at min_obs (1 - m), or not at all
    import warnings

    bad = dict(predictor=AnyNetwork(seed=0), data_weight=1e-12, tangent_weight=1e9)
    lo = float(raw[raw > 0].min())
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")        # (the clamped-most-pixels warning: tests/pipeline/test_bad_input.py)
        free = complete(color, raw, K, bound_margin=None, **bad).depth
        bounded = complete(color, raw, K, bound_margin=0.1, **bad).depth
    assert free.min() < 0.5 * lo
    np.testing.assert_allclose(bounded.min(), 0.9 * lo, rtol=1e-6)
