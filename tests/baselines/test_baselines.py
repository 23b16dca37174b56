"""Baselines on tiny images with known answers (ramps, constants, two-region scenes)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from depthfill.baselines import (BASELINES, USES_COLOR, fill_bilateral, fill_fast_bilateral, fill_garcia,
                                 fill_pde, fill_smooth, fill_tgv, get_baseline)
from depthfill.baselines._common import gray01
from depthfill.baselines.fbs import bilateral_grid
from depthfill.errors import InputError

H, W = 12, 16


def ramp() -> np.ndarray:
    v, u = np.mgrid[:H, :W]
    return 1.0 + 0.1 * u + 0.05 * v


def with_hole(depth: np.ndarray, rows=slice(3, 8), cols=slice(4, 10)) -> np.ndarray:
    out = depth.copy()
    out[rows, cols] = 0.0
    return out


def random_color(seed: int = 7, shape=(H, W)) -> np.ndarray:
    return np.random.default_rng(seed).integers(0, 256, shape + (3,)).astype(np.uint8)


# ---------------------------------------------------------------------------------------- exact fills
@pytest.mark.parametrize("fill, options, atol", [
    (fill_smooth, {}, 1e-5),           # discrete harmonic fill; float32 output
    (fill_pde, {"method": 0}, 1e-5),
    (fill_pde, {"method": 2}, 1e-5),
    (fill_garcia, {}, 5e-3),           # penalised least squares: near-exact (measured 2.3e-3)
])
def test_linear_ramp_with_interior_hole_is_filled(fill, options, atol):
    truth = ramp()
    out = fill(None, with_hole(truth), **options)
    assert out.dtype == np.float32 and out.shape == (H, W)
    np.testing.assert_allclose(out, truth, atol=atol)


def test_pde_method0_fills_a_ramp_exactly_even_at_the_border():
    truth = ramp()
    raw = with_hole(truth, slice(0, 5), slice(0, 6))     # hole in the image corner
    np.testing.assert_allclose(fill_pde(None, raw, method=0), truth, atol=1e-5)
    # method 2's corner equation (-2 u + right + below = 0) is not exact on a ramp, as in inpaint_nans
    assert np.abs(fill_pde(None, raw, method=2) - truth).max() > 0.01


@pytest.mark.parametrize("backend", ["auto", "superlu"])
def test_pde_method0_with_too_few_pixels_to_pin_a_bilinear_is_the_smoothest_fill(backend):
    # del^2 with the border terms dropped is zero on a + b u + c v + d u v: one to three observed pixels leave
    # part of that free (the normal equations are singular and used to return arbitrary, negative depths)
    one = np.zeros((24, 32))
    one[5, 7] = 3.0
    np.testing.assert_allclose(fill_pde(None, one, backend=backend), 3.0, atol=1e-4)   # a constant
    two = np.zeros((25, 32))
    two[12, 7], two[12, 20] = 3.0, 3.1          # on the middle row: a ramp along u through both, flat along v
    out = fill_pde(None, two, backend=backend)
    assert out[12, 7] == 3.0 and out[12, 20] == np.float32(3.1)
    np.testing.assert_allclose(out, out[[12]].repeat(25, axis=0), atol=1e-4)
    np.testing.assert_allclose(np.diff(out[12]), 0.1 / 13, atol=1e-4)
    corners = np.zeros((24, 32))
    corners[0, 0] = corners[0, -1] = corners[-1, 0] = corners[-1, -1] = 3.0   # they pin it: no extra term
    np.testing.assert_allclose(fill_pde(None, corners, backend=backend), 3.0, atol=1e-6)


def test_pde_pins_bilinear_rule():
    from depthfill.baselines.pde import _pins_bilinear

    m = np.zeros((6, 8), bool)
    m[1, 1] = m[1, 6] = m[4, 1] = True
    assert not _pins_bilinear(m)        # three pixels
    m[4, 6] = True
    assert _pins_bilinear(m)            # a rectangle's corners
    line = np.zeros((6, 8), bool)
    line[2, :] = True
    assert not _pins_bilinear(line)     # one row, however many


def test_tgv_refuses_an_image_narrower_than_two_pixels():
    with pytest.raises(InputError, match="at least 2x2"):
        fill_tgv(np.zeros((1, 8, 3), np.uint8), np.array([[2.0, 0, 0, 2.0, 0, 0, 0, 2.0]]))


def test_tgv_converges_to_the_ramp():
    truth = ramp()
    raw = with_hole(truth)
    grey = np.full((H, W, 3), 128, np.uint8)
    err_short = np.abs(fill_tgv(grey, raw, n_iter=50, init="nearest") - truth)[raw == 0].max()
    err_long = np.abs(fill_tgv(grey, raw, n_iter=1500, init="nearest") - truth)[raw == 0].max()
    assert err_long < 5e-3 and err_long < err_short / 2    # affine functions are in TGV^2's null space


@pytest.mark.parametrize("name", sorted(BASELINES))
def test_constant_with_hole_stays_constant(name):
    raw = with_hole(np.full((H, W), 2.5))
    out = get_baseline(name)(random_color(), raw)
    assert out.dtype == np.float32 and out.shape == (H, W)
    np.testing.assert_allclose(out, 2.5, rtol=1e-6)


@pytest.mark.parametrize("name", sorted(USES_COLOR))
def test_color_guided_fills_respect_a_color_edge(name):
    # left half black at 1 m, right half white at 2 m, a hole across the edge
    color = np.zeros((16, 16, 3), np.uint8)
    color[:, 8:] = 255
    truth = np.where(np.arange(16) < 8, 1.0, 2.0)[None, :].repeat(16, axis=0)
    raw = truth.copy()
    raw[4:12, 4:12] = 0
    out = get_baseline(name)(color, raw)
    np.testing.assert_allclose(out[4:12, 4:12], truth[4:12, 4:12], atol=0.01)
    # a color-blind fill blends across the edge
    assert np.abs(fill_smooth(None, raw) - truth)[4:12, 4:12].max() > 0.3


# ---------------------------------------------------------------------------------------- observed pixels
@pytest.mark.parametrize("fill, options", [(fill_pde, {}), (fill_pde, {"method": 2}), (fill_garcia, {}),
                                           (fill_bilateral, {"keep_observed": True})])
def test_observed_pixels_are_kept_exactly(fill, options, rng):
    raw = rng.uniform(0.5, 4.0, (H, W))
    raw[rng.random((H, W)) < 0.3] = 0
    out = fill(random_color(), raw, **options)
    obs = raw > 0
    np.testing.assert_array_equal(out[obs], raw[obs].astype(np.float32))
    assert np.all(np.isfinite(out))


@pytest.mark.parametrize("fill, options", [(fill_pde, {"method": 2}), (fill_smooth, {})])
def test_laplace_fills_obey_the_maximum_principle(fill, options, rng):
    # harmonic fills stay within the observed range (pde method 0, a least-squares fit, need not)
    raw = rng.uniform(0.5, 4.0, (H, W))
    raw[rng.random((H, W)) < 0.3] = 0
    out = fill(None, raw, **options)
    obs = raw > 0
    assert raw[obs].min() - 1e-6 <= out.min() and out.max() <= raw[obs].max() + 1e-6


def test_smooth_moves_observed_pixels_negligibly(rng):
    raw = rng.uniform(0.5, 4.0, (H, W))
    raw[rng.random((H, W)) < 0.3] = 0
    out = fill_smooth(None, raw)
    np.testing.assert_allclose(out[raw > 0], raw[raw > 0], rtol=1e-6)


def test_garcia_is_linear_in_depth_units(rng):
    raw = rng.uniform(0.5, 4.0, (H, W))
    raw[rng.random((H, W)) < 0.3] = 0
    np.testing.assert_allclose(fill_garcia(None, 1000 * raw), 1000 * fill_garcia(None, raw), rtol=1e-5)


# ---------------------------------------------------------------------------------------- bilateral (NYU)
def _colorization_reference(color: np.ndarray, depth: np.ndarray, alpha: float = 1.0) -> np.ndarray:
    """Loop-for-loop transcription of fill_depth_colorization.m (dense solve; tiny images only)."""
    gray = gray01(color)
    h, w = depth.shape
    n = h * w
    A = np.zeros((n, n))
    for j in range(w):
        for i in range(h):
            p = i * w + j
            nbrs, gvals = [], []
            for ii in range(max(0, i - 1), min(i + 2, h)):
                for jj in range(max(0, j - 1), min(j + 2, w)):
                    if ii == i and jj == j:
                        continue
                    nbrs.append(ii * w + jj)
                    gvals.append(gray[ii, jj])
            gvals = np.array(gvals)
            cur = gray[i, j]
            window = np.append(gvals, cur)
            csig = np.mean((window - window.mean()) ** 2) * 0.6
            mgv = np.min((gvals - cur) ** 2)
            if csig < -mgv / math.log(0.01):
                csig = -mgv / math.log(0.01)
            if csig < 0.000002:
                csig = 0.000002
            wts = np.exp(-(gvals - cur) ** 2 / csig)
            A[p, nbrs] = -wts / wts.sum()
            A[p, p] = 1.0
    known = (depth > 0).ravel()
    maxd = depth.max()
    A += np.diag(alpha * known)
    x = np.linalg.solve(A, alpha * known * depth.ravel() / maxd)
    return (x * maxd).reshape(h, w)


def test_bilateral_matches_the_original_loops(rng):
    color = random_color(3, (7, 9))
    depth = rng.uniform(1.0, 3.0, (7, 9))
    depth[rng.random((7, 9)) < 0.4] = 0
    np.testing.assert_allclose(fill_bilateral(color, depth), _colorization_reference(color, depth), rtol=1e-6)
    np.testing.assert_allclose(fill_bilateral(color, depth, alpha=0.3),
                               _colorization_reference(color, depth, alpha=0.3), rtol=1e-6)


# ---------------------------------------------------------------------------------------- fast bilateral
def test_bilateral_grid_structure():
    color = np.zeros((4, 4, 3), np.uint8)
    color[:, 2:] = 255                                   # two colors, one spatial cell
    S, blurs = bilateral_grid(color, sigma_spatial=8)
    assert S.shape == (2, 16)
    np.testing.assert_array_equal(S.sum(axis=0), np.ones((1, 16)))   # every pixel splats to one vertex
    assert sum(b.nnz for b in blurs) == 0               # black and white are far apart in luma
    S2, blurs2 = bilateral_grid(random_color(1, (16, 16)), sigma_spatial=4)
    for b in blurs2:
        assert (b != b.T).nnz == 0 and b.diagonal().sum() == 0


def test_fast_bilateral_opencv_backend_is_reported():
    import cv2

    raw = with_hole(np.full((H, W), 2.0))
    try:
        cv2.ximgproc.fastBilateralSolverFilter(random_color(), raw.astype(np.float32),
                                               (raw > 0).astype(np.float32))
        opencv_ok = True
    except cv2.error:
        opencv_ok = False
    if opencv_ok:
        np.testing.assert_allclose(fill_fast_bilateral(random_color(), raw, backend="opencv"), 2.0, rtol=1e-3)
    else:
        with pytest.raises(InputError, match="backend='numpy'"):
            fill_fast_bilateral(random_color(), raw, backend="opencv")


# ---------------------------------------------------------------------------------------- bad input
@pytest.mark.parametrize("name", sorted(BASELINES))
def test_bad_input_raises(name):
    fill = get_baseline(name)
    good = with_hole(np.full((H, W), 2.0))
    color = random_color()
    inf = good.copy()
    inf[0, 0] = np.inf  # NaN = missing (the depth rule, tests/reliability); inf is refused
    with pytest.raises(InputError, match="infinite"):
        fill(color, inf)
    with pytest.raises(InputError, match="no observed pixel"):
        fill(color, np.zeros((H, W)))
    with pytest.raises(InputError, match="float metres"):
        fill(color, (good * 1000).astype(np.uint16))
    with pytest.raises(InputError, match=r"\(H, W\)"):
        fill(color, good[None])
    if name in USES_COLOR:
        with pytest.raises(InputError, match="shape mismatch"):
            fill(color[:, :-1], good)
        with pytest.raises(InputError, match="uint8"):
            fill(color.astype(np.float32), good)
        with pytest.raises(InputError, match="color is required"):
            fill(None, good)


def test_get_baseline_lists_valid_names():
    assert get_baseline("tgv") is fill_tgv
    with pytest.raises(InputError, match="smooth, bilateral, fast_bilateral, tgv, garcia, pde"):
        get_baseline("fcn")


def test_bad_options_raise():
    raw = with_hole(np.full((H, W), 2.0))
    with pytest.raises(InputError, match="method"):
        fill_pde(None, raw, method=1)
    with pytest.raises(InputError, match="n_iter"):
        fill_garcia(None, raw, n_iter=0)
    with pytest.raises(InputError, match="alpha"):
        fill_bilateral(random_color(), raw, alpha=-1)
    with pytest.raises(InputError, match="init"):
        fill_tgv(random_color(), raw, init="zeros")
    with pytest.raises(InputError, match="backend"):
        fill_fast_bilateral(random_color(), raw, backend="cuda")


def test_garcia_and_occlusion_weight_refuse_non_finite_parameters():
    from depthfill.baselines.garcia import fill_garcia
    from depthfill.errors import InputError
    from depthfill.solve import occlusion_weight_from_probabilities

    raw = np.ones((4, 4), np.float32)
    raw[1, 1] = 0
    for bad in (float("nan"), float("inf")):
        with pytest.raises(InputError, match="s_start must be a finite number"):
            fill_garcia(None, raw, s_start=bad)
    with pytest.raises(InputError, match="power must be a finite number > 0"):
        occlusion_weight_from_probabilities(np.zeros((2, 2, 3)), power=-1)
    with pytest.raises(InputError, match="NaN occlusion values"):
        occlusion_weight_from_probabilities(np.full((2, 2, 3), np.nan))
    w = occlusion_weight_from_probabilities(np.array([[[0.5, 0.5, 0.0]]]), power=2)
    assert w.dtype == np.float32 and w[0, 0] == pytest.approx(0.25)
