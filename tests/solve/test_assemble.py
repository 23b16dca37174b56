"""The vectorised assembly against an independent, slow, residual-by-residual reference."""
import numpy as np
import pytest
import scipy.sparse as sp

from depthfill.solve.assemble import OFFSETS8, assemble_system, grid_pattern


def reference_residual_rows(d0, normals, weight, K, *, wd, ws, wn, dd=None, wdd=1.0, ddw=None):
    """Loop over pixels like depth2depth.cpp (in the OpenCV frame): one row of (A, b) per residual."""
    H, W = d0.shape
    fx, fy, cx, cy = K
    n = H * W
    rows, rhs = [], []

    def row(entries, target):
        r = np.zeros(n)
        for idx, coef in entries:
            r[idx] += coef
        rows.append(r)
        rhs.append(target)

    for v in range(H):
        for u in range(W):
            p = v * W + u
            if d0[v, u] > 0:
                row([(p, wd)], wd * d0[v, u])
            for dv, du in ((0, -1), (0, 1), (-1, 0), (1, 0)):
                qv, qu = v + dv, u + du
                if 0 <= qv < H and 0 <= qu < W:
                    row([(p, ws), (qv * W + qu, -ws)], 0.0)
    if normals is not None:
        for v in range(H):
            for u in range(W):
                nx, ny, nz = normals[v, u]
                w = wn * fx * (1.0 if weight is None else weight[v, u])
                if nz >= 0 or w == 0:
                    continue
                p = v * W + u
                for dv, du in ((0, 1), (1, 0), (0, -1), (-1, 0)):
                    qv, qu = v + dv, u + du
                    if not (0 <= qv < H and 0 <= qu < W):
                        continue
                    # <X(q) - X(p), n> with X = D ((u - cx)/fx, (v - cy)/fy, 1)
                    ap = -(nx * (u - cx) / fx + ny * (v - cy) / fy + nz)
                    aq = nx * (qu - cx) / fx + ny * (qv - cy) / fy + nz
                    row([(p, w * ap), (qv * W + qu, w * aq)], 0.0)
    if dd is not None:
        for v in range(H):
            for u in range(W):
                for k, (dv, du) in enumerate(OFFSETS8):
                    qv, qu = v + dv, u + du
                    g = dd[v, u, k]
                    w = wdd * (1.0 if ddw is None else ddw[v, u])
                    if 0 <= qv < H and 0 <= qu < W and np.isfinite(g):
                        row([(v * W + u, w), (qv * W + qu, -w)], w * g)
    return np.array(rows), np.array(rhs)


@pytest.mark.parametrize("with_dd", [False, True, "weighted"])
def test_vectorised_matches_loop_reference_8x6(with_dd):
    rng = np.random.default_rng(7)
    H, W = 6, 8
    K = (7.0, 6.5, 3.7, 2.2)
    d0 = rng.uniform(0.5, 3.0, (H, W))
    d0[rng.random((H, W)) < 0.4] = 0
    n = rng.normal(size=(H, W, 3))
    n /= np.linalg.norm(n, axis=-1, keepdims=True)  # about half face away and are skipped
    weight = rng.uniform(0, 1, (H, W))
    weight[0, 0] = 0
    dd = ddw = None
    if with_dd:
        dd = rng.normal(scale=0.05, size=(H, W, 8))
        dd[rng.random((H, W, 8)) < 0.3] = np.nan
    if with_dd == "weighted":
        ddw = rng.uniform(0, 1, (H, W))
        ddw[2, 3] = 0
    wd, ws, wn = 1000.0, 0.001, 1.0
    S = assemble_system(d0, n, weight, K, data_weight=wd, smoothness_weight=ws, tangent_weight=wn,
                        depth_derivatives=dd, derivative_weight=0.7, derivative_pixel_weight=ddw)
    R, r = reference_residual_rows(d0, n, weight, K, wd=wd, ws=ws, wn=wn, dd=dd, wdd=0.7, ddw=ddw)
    AtA = R.T @ R
    Atb = R.T @ r
    dense = S.A.toarray()
    scale = np.abs(AtA).max()
    np.testing.assert_allclose(dense, AtA, rtol=0, atol=1e-12 * scale)
    np.testing.assert_allclose(S.b, Atb, rtol=1e-12, atol=1e-12 * np.abs(Atb).max())
    x = rng.uniform(0.5, 3.0, H * W)
    np.testing.assert_allclose(S.energy(x), np.sum((R @ x - r) ** 2), rtol=1e-9)
    assert S.n_observed == int((d0 > 0).sum())


def test_pattern_is_fixed_and_symmetric():
    P = grid_pattern(5, 7)
    assert P.indptr[-1] == 35 + 2 * (5 * 6 + 4 * 7)  # diagonal + both copies of each 4-neighbour pair
    P9 = grid_pattern(5, 7, diagonals=True)
    assert P9.indptr[-1] == P.indptr[-1] + 2 * 2 * (4 * 6)
    rng = np.random.default_rng(1)
    A = assemble_system(rng.uniform(1, 2, (5, 7)), None, None, None).A
    assert abs(A - A.T).max() == 0
    assert np.array_equal(A.indptr, P.indptr) and np.array_equal(A.indices, P.indices)


def test_pattern_independent_of_data():
    rng = np.random.default_rng(2)
    K = (5.0, 5.0, 3.0, 2.0)
    a = assemble_system(np.where(rng.random((4, 6)) < 0.5, 1.0, 0.0), np.tile([0, 0, -1.0], (4, 6, 1)), None, K)
    b = assemble_system(np.ones((4, 6)), np.zeros((4, 6, 3)), None, K)
    assert np.array_equal(a.A.indices, b.A.indices) and sp.isspmatrix_csc(a.A)
