"""solve_depth: exact recovery on a box room, the original's recorded output, backends, bad input."""
import numpy as np
import pytest

from depthfill import InputError, Intrinsics, solve_depth
from depthfill.geometry import pixel_rays
from depthfill.io import read_depth
from depthfill.solve import available_backends, solve_spd
from depthfill.samples import SAMPLES

#: The depth2depth reference frame ships with the package (the same files as ../shared/data/depth2depth-reference).
D2D_SAMPLE = SAMPLES / "d2d-reference"


def box_room(H=48, W=64, *, f=50.0):
    """Camera inside a convex room of 5 planes (left/right walls, floor, ceiling, back wall) that all face
    the camera obliquely (n_z < 0; depth2depth skips normals with n_z >= 0): exact z-depth, normals and
    plane ids per pixel, OpenCV frame."""
    K = Intrinsics(f, f, (W - 1) / 2 + 0.3, (H - 1) / 2 - 0.2, W, H)
    rays = pixel_rays(H, W, K)
    # (camera-facing normal m, distance): plane m . X = -distance, the room is m . X >= -distance
    planes = [((-0.98, 0.05, -0.2), 0.8), ((0.97, 0.0, -0.25), 0.7), ((0.05, -0.97, -0.22), 0.6),
              ((0.0, 0.98, -0.18), 0.5), ((0.1, -0.05, -1.0), 2.0)]
    best = np.full((H, W), np.inf)
    ids = np.zeros((H, W), int)
    normals = np.zeros((H, W, 3))
    for i, (m, dist) in enumerate(planes):
        m = np.asarray(m, float) / np.linalg.norm(m)
        denom = -(rays @ m)
        with np.errstate(divide="ignore"):
            t = np.where(denom > 1e-9, dist / denom, np.inf)
        closer = t < best
        best[closer] = t[closer]
        ids[closer] = i
        normals[closer] = m
    assert np.all(np.isfinite(best)) and len(np.unique(ids)) == 5
    return best, normals, ids, K


def blob_holes(H, W, fraction, seed):
    """Large blob-shaped holes covering about ``fraction`` of the image."""
    rng = np.random.default_rng(seed)
    yy, xx = np.mgrid[0:H, 0:W]
    mask = np.zeros((H, W), bool)
    while mask.mean() < fraction:
        cy, cx, r = rng.uniform(0, H), rng.uniform(0, W), rng.uniform(3, 9)
        mask |= (yy - cy) ** 2 + ((xx - cx) / 1.3) ** 2 < r * r
    return mask


def crease_weight(ids):
    """W = 0 at pixels whose 4-neighbourhood touches another plane, 1 elsewhere."""
    w = np.ones(ids.shape)
    diff_h = ids[:, 1:] != ids[:, :-1]
    diff_v = ids[1:, :] != ids[:-1, :]
    w[:, 1:][diff_h] = 0
    w[:, :-1][diff_h] = 0
    w[1:, :][diff_v] = 0
    w[:-1, :][diff_v] = 0
    return w


def isolated(ids, w):
    """Pixels with no 4-neighbour on their own plane that has W > 0: per-pixel weights leave them tied
    to nothing but the smoothness term, so no solver can recover them (they stay observed in the test)."""
    H, W = ids.shape
    out = np.ones((H, W), bool)
    for dv, du in ((0, 1), (0, -1), (1, 0), (-1, 0)):
        q_ids = np.full((H + 2, W + 2), -1)
        q_w = np.zeros((H + 2, W + 2))
        q_ids[1:-1, 1:-1], q_w[1:-1, 1:-1] = ids, w
        same = (q_ids[1 + dv:H + 1 + dv, 1 + du:W + 1 + du] == ids) & (q_w[1 + dv:H + 1 + dv, 1 + du:W + 1 + du] > 0)
        out &= ~same
    return out & (w == 0)


@pytest.mark.parametrize("fraction,seed", [(0.4, 0), (0.6, 1)])
def test_box_room_recovered_under_1mm(fraction, seed):
    depth, normals, ids, K = box_room()
    lonely = isolated(ids, crease_weight(ids))
    assert lonely.sum() < 10
    holes = blob_holes(*depth.shape, fraction, seed) & ~lonely
    assert fraction <= holes.mean() <= fraction + 0.15
    raw = np.where(holes, 0.0, depth)
    out, info = solve_depth(raw, normals, crease_weight(ids), K)
    err = np.abs(out - depth)[holes]
    assert err.max() < 1e-3, f"max error on missing pixels {err.max() * 1e3:.3f} mm"
    assert info.n_observed == int((~holes).sum()) and info.residual < 1e-8


def test_without_normals_is_smoothness_only_and_exact_on_constant_depth():
    raw = np.full((10, 12), 2.5)
    raw[3:7, 4:9] = 0
    out, info = solve_depth(raw)
    np.testing.assert_allclose(out, 2.5, atol=1e-6)
    assert info.n_tangent == 0


@pytest.mark.parametrize("backend", available_backends())
def test_backends_agree(backend):
    depth, normals, ids, K = box_room(24, 32, f=25.0)
    raw = np.where(blob_holes(24, 32, 0.4, 3), 0.0, depth)
    from depthfill.solve import assemble_system

    S = assemble_system(raw, normals, crease_weight(ids), K)
    ref = np.linalg.solve(S.A.toarray(), S.b).reshape(raw.shape)    # a dense reference, not one of the backends
    out, info = solve_depth(raw, normals, crease_weight(ids), K, backend=backend)
    np.testing.assert_allclose(out, ref, atol=1e-6)
    assert info.backend == ("schur" if backend == "auto" else backend)   # the one asked for (auto: 40% missing)


def test_symbolic_analysis_is_reused_for_same_size():
    if "cholmod" not in available_backends():
        pytest.skip("scikit-sparse/CHOLMOD not installed")
    depth, normals, ids, K = box_room(20, 30, f=20.0)
    _, first = solve_depth(np.where(blob_holes(20, 30, 0.4, 5), 0, depth), normals, None, K, backend="cholmod")
    _, second = solve_depth(np.where(blob_holes(20, 30, 0.5, 6), 0, depth), normals, None, K, backend="cholmod")
    assert second.symbolic_reused


def test_matches_original_depth2depth_output():
    """The original binary's own output on a real frame (ClearGrasp's sample): the solver's oracle."""
    from depthfill.samples import load_d2d_reference, quantize_like_depth2depth

    ref = load_d2d_reference(D2D_SAMPLE)
    # depth2depth reads rows bottom-up: its -cy 72 is OpenCV cy = H - 1 - 72.
    assert ref["intrinsics"].cy == ref["raw"].shape[0] - 1 - 72
    out, _ = solve_depth(ref["raw"], ref["normals"], ref["weight"], ref["intrinsics"])
    # the original writes floor(4000 * depth) into a uint16 PNG
    err_mm = np.abs(quantize_like_depth2depth(out) - ref["expected"]) * 1000
    # the numbers docs/solver.md states (median 0.00 mm, p99 0.75 mm, max 1.25 mm, 80% bit-identical), with the
    # margin of one 0.25 mm PNG step where a backend's rounding can flip a pixel
    assert np.median(err_mm) <= 0.25
    assert np.percentile(err_mm, 99) <= 1.0
    assert err_mm.max() <= 1.5
    assert np.mean(err_mm < 1e-3) >= 0.75  # the same PNG value (the arrays differ by float rounding)


def test_no_observed_pixel_is_a_clear_error():
    depth, normals, ids, K = box_room(8, 10, f=8.0)
    with pytest.raises(InputError, match="no observed pixel.*singular"):
        solve_depth(np.zeros((8, 10)), normals, None, K)


@pytest.mark.parametrize("bad,match", [
    (lambda d, n: (d, n[:-1]), "shape mismatch"),
    (lambda d, n: (np.where(d > 1.0, np.inf, d), n), "infinite"),  # NaN = missing (tests/reliability)
    (lambda d, n: (-d, n), "negative"),
    (lambda d, n: ((d * 1000).astype(np.uint16), n), "float metres"),
])
def test_bad_input_is_named(bad, match):
    depth, normals, ids, K = box_room(8, 10, f=8.0)
    d, n = bad(depth, normals)
    with pytest.raises(InputError, match=match):
        solve_depth(d, n, None, K)


def test_weight_out_of_range_and_intrinsics_size_mismatch():
    depth, normals, ids, K = box_room(8, 10, f=8.0)
    with pytest.raises(InputError, match=r"\[0, 1\]"):
        solve_depth(depth, normals, np.full((8, 10), 2.0), K)
    with pytest.raises(InputError, match="intrinsics are for"):
        solve_depth(depth, normals, None, Intrinsics(8, 8, 5, 4, 20, 16))


def test_solve_spd_returns_x_and_info():
    import scipy.sparse as sp

    A = sp.csc_matrix(np.array([[4.0, 1.0], [1.0, 3.0]]))
    x, info = solve_spd(A, np.array([1.0, 2.0]), backend="superlu")
    np.testing.assert_allclose(A @ x, [1.0, 2.0])
    assert set(info) >= {"backend", "factor_s", "solve_s"}


def test_schur_matches_direct_solve_on_real_frame():
    """The fast path (holes eliminated directly, CG on the observed pixels) equals a direct solve."""
    from depthfill.samples import load_d2d_reference

    ref = load_d2d_reference(D2D_SAMPLE)
    args = (ref["raw"], ref["normals"], ref["weight"], ref["intrinsics"])
    direct, _ = solve_depth(*args, backend="superlu")
    fast, info = solve_depth(*args, backend="schur")
    assert np.abs(fast - direct).max() < 1e-5  # metres: the default depth_tol's 0.01 mm
    assert 0 < info.iterations < 30 and info.backend == "schur"
    tight, tight_info = solve_depth(*args, backend="schur", depth_tol=0.0)  # the relative-residual rule alone
    assert np.abs(tight - direct).max() < 1e-6
    assert tight_info.iterations > info.iterations  # the depth rule stops earlier


def test_schur_without_holes_and_with_superlu_block(monkeypatch):
    from depthfill.solve import backends

    depth, normals, ids, K = box_room(24, 32, f=25.0)
    full, info = solve_depth(depth, normals, crease_weight(ids), K, backend="schur")
    np.testing.assert_allclose(full, depth, atol=1e-6)  # nothing missing: the raw depth is the answer
    raw = np.where(blob_holes(24, 32, 0.5, 4), 0.0, depth)
    ref, _ = solve_depth(raw, normals, crease_weight(ids), K, backend="spsolve")
    monkeypatch.setattr(backends, "HAVE_CHOLMOD", False)
    out, info = solve_depth(raw, normals, crease_weight(ids), K, backend="schur")
    np.testing.assert_allclose(out, ref, atol=1e-6)


def test_schur_callback_sees_decreasing_residuals():
    from depthfill.solve.assemble import assemble_system
    from depthfill.solve.schur import schur_cg_solve

    depth, normals, ids, K = box_room(24, 32, f=25.0)
    noisy = depth + np.random.default_rng(0).normal(scale=0.01, size=depth.shape)  # so that CG has work
    raw = np.where(blob_holes(24, 32, 0.4, 2), 0.0, noisy)
    S = assemble_system(raw, normals, crease_weight(ids), K)
    seen = []
    x, info = schur_cg_solve(S.A, S.b, raw.ravel() == 0, x0=raw.ravel(), rtol=1e-10, callback=seen.append)
    assert info["iterations"] >= 1 and len(seen) == info["iterations"]
    assert seen[-1] < 1e-3 * info["residuals"][0]
    np.testing.assert_allclose(S.A @ x, S.b, rtol=0, atol=1e-6 * np.abs(S.b).max())


@pytest.mark.parametrize("preconditioner", ["sgs", "jacobi"])
def test_schur_preconditioners_agree(preconditioner):
    from depthfill.solve.assemble import assemble_system
    from depthfill.solve.schur import schur_cg_solve

    depth, normals, ids, K = box_room(24, 32, f=25.0)
    noisy = depth + np.random.default_rng(1).normal(scale=0.01, size=depth.shape)
    raw = np.where(blob_holes(24, 32, 0.4, 7), 0.0, noisy)
    S = assemble_system(raw, normals, crease_weight(ids), K)
    ref, _ = solve_depth(raw, normals, crease_weight(ids), K, backend="spsolve")
    x, info = schur_cg_solve(S.A, S.b, raw.ravel() == 0, x0=raw.ravel(), preconditioner=preconditioner)
    assert info["preconditioner"] == preconditioner
    np.testing.assert_allclose(x.reshape(raw.shape), ref, atol=1e-6)


def exact_derivatives(depth):
    """g_k(p) = D(p) - D(p + o_k) for the 8 offsets; NaN where p + o_k leaves the image."""
    from depthfill.solve import OFFSETS8

    H, W = depth.shape
    pad = np.pad(depth, 1, constant_values=np.nan)
    return np.stack([depth - pad[1 + dv:H + 1 + dv, 1 + du:W + 1 + du] for dv, du in OFFSETS8], -1)


@pytest.mark.parametrize("with_normals", [False, True])
def test_depth_derivative_variant_recovers_depth(with_normals):
    """The "DD" (and "N+DD") representation: exact derivatives + a few observed pixels give the depth."""
    depth, normals, ids, K = box_room(24, 32, f=25.0)
    raw = np.zeros_like(depth)
    raw[::8, ::8] = depth[::8, ::8]  # 12 observed pixels
    out, info = solve_depth(raw, normals if with_normals else None, crease_weight(ids) if with_normals else None,
                            K, depth_derivatives=exact_derivatives(depth))
    np.testing.assert_allclose(out, depth, atol=1e-4)


def test_depth2depth_cli_reads_derivatives_in_the_originals_convention(tmp_path):
    """-input_derivatives: 8 channels (8, H, W), direction i = (sx, sy) with y up, D(p) - D(p + s)."""
    import h5py

    from depthfill.cli import main
    from depthfill.io import write_depth

    depth, normals, ids, K = box_room(24, 32, f=25.0)
    H, W = depth.shape
    d2d_dirs = [(-1, 1), (0, 1), (1, 1), (-1, 0), (1, 0), (-1, -1), (0, -1), (1, -1)]
    pad = np.pad(depth, 1, constant_values=np.nan)
    chans = [depth - pad[1 - sy:H + 1 - sy, 1 + sx:W + 1 + sx] for sx, sy in d2d_dirs]  # y up: row - sy
    with h5py.File(tmp_path / "dd.h5", "w") as f:
        f.create_dataset("result", data=np.nan_to_num(np.stack(chans), nan=100.0).astype(np.float32))
    raw = np.zeros_like(depth)
    raw[::6, ::6] = depth[::6, ::6]
    write_depth(tmp_path / "in.png", raw, scale=4000)
    assert main(["depth2depth", str(tmp_path / "in.png"), str(tmp_path / "out.png"), "-fx", "25", "-fy", "25",
                 "-input_derivatives", str(tmp_path / "dd.h5")]) == 0
    out = read_depth(tmp_path / "out.png", scale=4000)
    assert np.abs(out - depth).max() < 1e-3


def test_auto_takes_the_schur_path_below_85_percent_missing():
    from depthfill.solve.backends import HAVE_CHOLMOD, SCHUR_MAX_MISSING, resolve_backend

    direct = "cholmod" if HAVE_CHOLMOD else "superlu"
    assert SCHUR_MAX_MISSING == 0.85
    assert [resolve_backend("auto", f) for f in (0.0, 0.42, 0.84)] == ["schur"] * 3
    assert [resolve_backend("auto", f) for f in (0.85, 0.99, None)] == [direct] * 3


@pytest.mark.skipif("cholmod" not in available_backends(), reason="needs scikit-sparse (CHOLMOD)")
def test_cholmod_solves_in_threads_equal_serial_solves():
    # one cached Factor per image size is shared: threads used to overwrite each other's numbers between its
    # refactorisation and its solve (depths off by 10^7 m without an error, e.g. complete_batch on sparse input)
    from concurrent.futures import ThreadPoolExecutor

    from depthfill.samples import load_d2d_reference
    from depthfill.solve import backends

    backends.clear_caches()
    ref = load_d2d_reference()
    rng = np.random.default_rng(0)
    frames = [np.where(rng.random(ref["raw"].shape) < 0.3, 0, ref["raw"]).astype(np.float32) for _ in range(4)]

    def solve(d):
        return solve_depth(d, ref["normals"], ref["weight"], ref["intrinsics"], backend="cholmod")[0]

    serial = [solve(d) for d in frames]
    with ThreadPoolExecutor(4) as pool:
        for _ in range(3):
            for got, want in zip(pool.map(solve, frames * 2), serial * 2):
                np.testing.assert_allclose(got, want, atol=1e-6)


def test_solve_depth_reports_nonpositive_depths_and_auto_fallback(monkeypatch):
    from depthfill.solve import backends

    depth, normals, ids, K = box_room(24, 32, f=25.0)
    raw = np.where(blob_holes(24, 32, 0.4, 3), 0.0, depth)
    _, info = solve_depth(raw, normals, None, K)
    assert (info.n_nonpositive, info.fallback) == (0, None)
    # grazing normals (n_z < 0, yet facing away along their rays) on the right half: negative depths are the
    # energy's minimiser there, counted, not hidden
    raw = depth.copy()
    raw[:, 12:] = 0
    g = np.array([0.9, 0.0, -0.436])
    bad = normals.copy()
    bad[:, 12:] = g / np.linalg.norm(g)
    out, info = solve_depth(raw, bad, None, K)
    assert info.n_nonpositive == int((out <= 0).sum()) > 0

    def no_convergence(*args, **kwargs):
        raise backends.SolverError("Schur-complement CG did not converge in 500 iterations")

    monkeypatch.setattr(backends, "schur_cg_solve", no_convergence)
    ref, _ = solve_depth(np.where(blob_holes(24, 32, 0.4, 3), 0.0, depth), normals, None, K, backend="spsolve")
    out, info = solve_depth(np.where(blob_holes(24, 32, 0.4, 3), 0.0, depth), normals, None, K)
    assert info.backend in ("cholmod", "superlu") and info.fallback.startswith("schur: Schur-complement CG")
    np.testing.assert_allclose(out, ref, atol=1e-6)


def test_solve_depth_takes_a_crops_intrinsics_and_warns_only_without_its_size():
    import warnings

    from depthfill.errors import InputWarning
    from depthfill.geometry import crop_with_intrinsics

    depth, normals, ids, K = box_room(24, 32, f=25.0)
    raw = depth.copy()
    raw[8:16, 25:29] = 0                                   # a hole inside the crop: the intrinsics decide its fill
    (d2, K2), (n2, _), (g2, _) = (crop_with_intrinsics(a, K, (22, 0, 10, 24)) for a in (raw, normals, depth))
    assert not K2.principal_point_inside(10, 24)          # the right-hand third: cx < 0
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        out, _ = solve_depth(d2, n2, None, K2)             # its size stated: silent
    hole = d2 == 0
    assert np.abs(out - g2)[hole].max() < 1e-3             # the room's true depth, with the shifted principal point
    wrong, _ = solve_depth(d2, n2, None, Intrinsics(K2.fx, K2.fy, K.cx, K.cy, 10, 24))
    assert np.abs(wrong - g2)[hole].max() > 1e-2           # the uncropped cx would not give it
    with pytest.warns(InputWarning, match="principal point"):
        solve_depth(d2, n2, None, (K2.fx, K2.fy, K2.cx, K2.cy))


def test_smoothness_weight_zero_with_unconstrained_holes_says_why():
    from depthfill.errors import SolverError

    depth, normals, ids, K = box_room(12, 16, f=12.0)
    raw = np.where(blob_holes(12, 16, 0.3, 3), 0.0, depth)
    with pytest.raises(SolverError, match="smoothness_weight = 0 a missing pixel without a tangent term"):
        solve_depth(raw, None, None, K, smoothness_weight=0.0, backend="superlu")
    with pytest.raises(InputError, match="up to a constant .*anchor_depth="):
        solve_depth(np.zeros((12, 16)), None, None, K)


def test_depth_derivatives_refuse_infinities_fill_values_and_weights_above_one():
    depth, normals, ids, K = box_room(12, 16, f=12.0)
    raw = np.where(blob_holes(12, 16, 0.3, 3), 0.0, depth)
    dd = np.full((12, 16, 8), np.nan)
    for bad, match in ((np.inf, "infinite values"), (65535.0, "a fill value")):
        g = dd.copy()
        g[3, 4, 0] = bad
        with pytest.raises(InputError, match=match):
            solve_depth(raw, None, None, K, depth_derivatives=g)
    with pytest.raises(InputError, match=r"values in \[0, 1\]"):
        solve_depth(raw, None, None, K, depth_derivatives=dd, derivative_pixel_weight=np.full((12, 16), 5.0))
    solve_depth(raw, None, None, K, depth_derivatives=dd, derivative_pixel_weight=np.full((12, 16), 0.5))
