"""depthfill.solve._kernels (numba): the compiled assembly, block split and CG update give what the numpy path
gives, and DEPTHFILL_NUMBA=0 switches them off."""
import os
import subprocess
import sys

import numpy as np
import pytest
import scipy.sparse.linalg as spla

from depthfill import Intrinsics
from depthfill.solve import _kernels, assemble_system
from depthfill.solve import schur as schur_mod

pytestmark = pytest.mark.skipif(not _kernels.HAVE_NUMBA, reason="numba is not installed (or DEPTHFILL_NUMBA=0): "
                                "the compiled kernels are off and the numpy path is what runs")


def frame(seed=0, H=23, W=31):
    """A tilted plane seen by a camera, with holes, mixed occlusion weights, some normals facing away and some
    zero normals: every branch of the tangent term."""
    rng = np.random.default_rng(seed)
    K = Intrinsics(30.0, 32.0, 15.2, 10.7, W, H)
    v, u = np.mgrid[0:H, 0:W]
    depth = (1.5 + 0.01 * u + 0.02 * v).astype(np.float64)
    raw = np.where(rng.random((H, W)) < 0.35, 0.0, depth)
    n = rng.normal(size=(H, W, 3))
    n[..., 2] = -np.abs(n[..., 2]) - 0.2
    n[rng.random((H, W)) < 0.1, 2] *= -1  # facing away: no tangent term
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    n[rng.random((H, W)) < 0.05] = 0.0  # no normal
    w = rng.random((H, W))
    w[rng.random((H, W)) < 0.1] = 0.0
    return raw, n, w, K


def both_paths(monkeypatch, fn):
    monkeypatch.setattr(_kernels, "HAVE_NUMBA", False)
    ref = fn()
    monkeypatch.setattr(_kernels, "HAVE_NUMBA", True)
    return ref, fn()


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_assembly_matches_numpy(monkeypatch, seed):
    raw, n, w, K = frame(seed)
    ref, fast = both_paths(monkeypatch, lambda: assemble_system(raw, n, w, K))
    assert fast.n_tangent == ref.n_tangent > 0
    assert np.array_equal(fast.A.indices, ref.A.indices) and np.array_equal(fast.A.indptr, ref.A.indptr)
    scale = np.abs(ref.A.data).max()
    assert np.abs(fast.A.data - ref.A.data).max() <= 1e-13 * scale
    assert np.array_equal(fast.b, ref.b)


def test_split_matches_fancy_indexing(monkeypatch):
    raw, n, w, K = frame(3)
    S = assemble_system(raw, n, w, K)
    hole = (raw == 0).ravel()
    ref, fast = both_paths(monkeypatch, lambda: schur_mod._split_blocks(S.A, hole))
    assert np.array_equal(ref[0], fast[0]) and np.array_equal(ref[1], fast[1])
    for a, b in zip(ref[2:], fast[2:]):
        a, b = a.tocsr(), b.tocsr()
        a.sort_indices()
        assert a.shape == b.shape and b.has_sorted_indices
        assert np.array_equal(a.indptr, b.indptr) and np.array_equal(a.indices, b.indices)
        assert np.array_equal(a.data, b.data)


def test_fused_cg_matches_numpy_cg_and_direct_solve(monkeypatch):
    raw, n, w, K = frame(4, H=40, W=52)
    S = assemble_system(raw, n, w, K)
    hole = (raw == 0).ravel()
    exact = spla.spsolve(S.A, S.b)

    def solve():
        return schur_mod.schur_cg_solve(S.A, S.b, hole, x0=raw.ravel(), rtol=1e-12, preconditioner="jacobi")

    (x_ref, info_ref), (x_fast, info_fast) = both_paths(monkeypatch, solve)
    assert info_fast["iterations"] == info_ref["iterations"] > 1
    assert np.allclose(info_fast["residuals"], info_ref["residuals"], rtol=1e-6, atol=0)
    assert np.abs(x_fast - x_ref).max() < 1e-9  # metres
    assert np.abs(x_fast - exact).max() < 1e-7


def test_env_switch_turns_the_kernels_off():
    code = "import depthfill.solve._kernels as k; print(k.HAVE_NUMBA)"
    env = dict(os.environ, DEPTHFILL_NUMBA="0")
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_compiled_kernels_switch(monkeypatch):
    from depthfill.solve import compiled_kernels

    monkeypatch.setattr(_kernels, "HAVE_NUMBA", True)
    assert compiled_kernels() is True
    assert compiled_kernels(False) is False and _kernels.HAVE_NUMBA is False
    assert compiled_kernels(True) is True


def test_warm_up_runs_every_kernel(monkeypatch):
    from depthfill.solve.api import warm_up_kernels

    monkeypatch.setattr(_kernels, "HAVE_NUMBA", True)
    monkeypatch.setattr(_kernels, "_COMPILED", {})
    assert warm_up_kernels() is True
    assert set(_kernels._COMPILED) == {"tangent_term", "stencil5_csc_data", "split_symmetric", "sub_dot", "cg_step",
                                       "cg_direction", "tied_to_observed", "grid_hole_blocks", "grid_matvec",
                                       "grid_direction_matvec", "grid_cg_step", "hole_gather", "hole_scatter",
                                       "grid_cg_start", "grid_hole_redblack", "redblack_reduce",
                                       "redblack_expand"}
    monkeypatch.setattr(_kernels, "HAVE_NUMBA", False)
    assert warm_up_kernels() is False


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_flood_fill_matches_the_graph_components(monkeypatch, seed):
    from depthfill.solve.refill import underconstrained_regions

    rng = np.random.default_rng(seed)
    H, W = 30, 41
    raw = np.where(rng.random((H, W)) < 0.55, 0.0, 1.0)  # many holes, several cut off
    normals = np.zeros((H, W, 3))
    normals[..., 2] = np.where(rng.random((H, W)) < 0.6, -1.0, 1.0)  # 40% facing away: not tied
    weight = rng.random((H, W))
    ref, fast = both_paths(monkeypatch, lambda: underconstrained_regions(raw, normals, weight))
    assert ref.any() and not ref.all()
    assert np.array_equal(ref, fast)


@pytest.mark.parametrize("seed", [4, 5])
def test_grid_cg_matches_the_sparse_blocks_cg_and_a_direct_solve(seed):
    """The CG on the image grid (A_OO as its stencil) takes the same iterates as the CG on the split sparse
    blocks, and both reach the direct solve."""
    raw, n, w, K = frame(seed, H=40, W=52)
    raw[:, :3] = 0.0  # a hole along the image border: every edge case of the stencil at the missing pixels
    S = assemble_system(raw, n, w, K)
    assert S.stencil is not None and S.stencil[0].shape == (40, 52)
    hole = (raw == 0).ravel()
    exact = spla.spsolve(S.A, S.b)
    kw = dict(x0=raw.ravel(), rtol=1e-12)
    x_csr, info_csr = schur_mod.schur_cg_solve(S.A, S.b, hole, **kw)
    x_grid, info_grid = schur_mod.schur_cg_solve(None, S.b, hole, stencil=S.stencil, **kw)  # A is not read
    assert info_grid["iterations"] == info_csr["iterations"] > 1
    assert np.allclose(info_grid["residuals"], info_csr["residuals"], rtol=1e-6, atol=0)
    assert np.abs(x_grid - x_csr).max() < 1e-9  # metres
    assert np.abs(x_grid - exact).max() < 1e-7


def test_grid_hole_blocks_are_the_split_blocks():
    raw, n, w, K = frame(6)
    S = assemble_system(raw, n, w, K)
    hole = raw == 0
    hi, hh, nb_idx, nb_val = _kernels.grid_hole_blocks(*S.stencil, hole)
    A = S.A.tocsr()
    assert np.array_equal(hi, np.flatnonzero(hole))
    Ahh = A[hi][:, hi].toarray()
    import scipy.sparse as sp

    got = sp.csc_matrix((hh[2], hh[1], hh[0]), shape=Ahh.shape)
    assert got.has_sorted_indices and np.array_equal(got.toarray(), Ahh)
    Aho = A[hi].toarray()  # each missing pixel's row, restricted to observed columns below
    Aho[:, hi] = 0.0
    dense = np.zeros_like(Aho)
    for j in range(hi.size):
        for q, a in zip(nb_idx[j], nb_val[j]):
            if q >= 0:
                dense[j, q] = a
    assert np.array_equal(dense, Aho)


@pytest.mark.parametrize("parity", [-1, 0, 1])
def test_grid_hole_redblack_is_the_red_pixels_schur_complement(parity):
    """S = A_BB - A_BR A_RR^-1 A_RB over the black missing pixels, A_RR diagonal, against scipy's products."""
    import scipy.sparse as sp

    raw, n, w, K = frame(10)
    raw[:, :4] = 0.0  # holes along the border
    S = assemble_system(raw, n, w, K)
    hole = raw == 0
    ok, black, red, s, (bpos, bnb, bcoef, rpos, rinv, rnb, rcoef) = _kernels.grid_hole_redblack(*S.stencil, hole,
                                                                                             parity)
    assert ok
    H, W = hole.shape
    colour = (np.add.outer(np.arange(H), np.arange(W)) % 2).ravel()
    flat = hole.ravel()
    if parity < 0:  # the colour with more missing pixels is eliminated
        parity = int(np.count_nonzero(flat & (colour == 1)) > np.count_nonzero(flat & (colour == 0)))
    assert np.array_equal(red, np.flatnonzero(flat & (colour == parity)))
    assert np.array_equal(black, np.flatnonzero(flat & (colour != parity)))
    place = np.cumsum(flat) - 1  # each missing pixel's place among all of them
    assert np.array_equal(bpos, place[black]) and np.array_equal(rpos, place[red])
    A = S.A.tocsr()
    Arr = A[red][:, red].toarray()
    assert np.array_equal(Arr, np.diag(np.diag(Arr)))  # the red pixels do not touch each other
    assert np.array_equal(rinv, 1.0 / np.diag(Arr))
    Abr = A[black][:, red].toarray()
    # the neighbour lists: A_BR / A_RR from the black side (places among all missing pixels), A_RB from the red
    dense_b = np.zeros_like(Abr)
    for j in range(black.size):
        for q, c in zip(bnb[j], bcoef[j]):
            if q >= 0:
                dense_b[j, np.searchsorted(red, np.flatnonzero(flat)[q])] = c
    assert np.allclose(dense_b, Abr / np.diag(Arr)[None, :], rtol=1e-15, atol=0)
    dense_r = np.zeros_like(Abr.T)
    for i in range(red.size):
        for kk, c in zip(rnb[i], rcoef[i]):
            if kk >= 0:
                dense_r[i, kk] = c
    assert np.array_equal(dense_r, Abr.T)
    expect = A[black][:, black].toarray() - Abr @ np.diag(1.0 / np.diag(Arr)) @ Abr.T
    got = sp.csc_matrix((s[2], s[1], s[0]), shape=expect.shape)
    assert got.has_sorted_indices
    assert np.abs(got.toarray() - expect).max() <= 1e-12 * np.abs(expect).max()
    assert np.array_equal(got.toarray() != 0, expect != 0)  # no entry left out, none stored needlessly


@pytest.mark.parametrize("pattern", ["random", "checkerboard", "one_pixel", "border"])
def test_redblack_hole_solve_is_the_whole_block_solve(pattern):
    """Factoring only the black half of the missing pixels gives the answer of factoring all of them: on random
    holes, on holes of one colour only (nothing left to factor), one missing pixel, a band along the border."""
    raw, n, w, K = frame(11, H=30, W=37)
    H, W = raw.shape
    depth = 1.5 + 0.01 * np.arange(W)[None, :] + 0.02 * np.arange(H)[:, None]
    if pattern == "checkerboard":
        raw = np.where(np.add.outer(np.arange(H), np.arange(W)) % 2 == 0, 0.0, depth)
    elif pattern == "one_pixel":
        raw = depth.copy()
        raw[7, 9] = 0.0
    elif pattern == "border":
        raw = depth.copy()
        raw[:, :5] = 0.0
        raw[-3:] = 0.0
    S = assemble_system(raw, n, w, K)
    hole = (raw == 0).ravel()
    kw = dict(x0=raw.ravel(), rtol=1e-13, stencil=S.stencil)
    x_all, info_all = schur_mod.schur_cg_solve(None, S.b, hole, redblack=False, **kw)
    x_rb, info_rb = schur_mod.schur_cg_solve(None, S.b, hole, **kw)
    assert info_all["block_factorizer"] == ("cholmod" if schur_mod.HAVE_CHOLMOD else "superlu")
    assert info_rb["block_factorizer"].endswith("redblack")
    assert info_rb["iterations"] == info_all["iterations"]
    assert np.abs(x_rb - x_all).max() < 1e-9  # metres
    assert np.abs(x_rb - spla.spsolve(S.A, S.b)).max() < 1e-7


def test_grid_matvec_is_the_sparse_product():
    raw, n, w, K = frame(7)
    S = assemble_system(raw, n, w, K)
    x = np.random.default_rng(0).normal(size=raw.size)
    assert np.allclose(S.matvec(x), S.A @ x, rtol=1e-13, atol=1e-9)


def test_grid_cg_refuses_an_observed_pixel_without_a_positive_diagonal():
    from depthfill.errors import SolverError

    raw, n, w, K = frame(8)
    S = assemble_system(raw, n, w, K)
    diag = S.stencil[0].copy()
    diag[np.unravel_index(np.flatnonzero(raw.ravel() > 0)[3], raw.shape)] = 0.0
    with pytest.raises(SolverError, match="no positive diagonal"):
        schur_mod.schur_cg_solve(None, S.b, (raw == 0).ravel(), stencil=(diag, *S.stencil[1:]))


@pytest.mark.parametrize("redblack", [False, True])
def test_grid_cg_refuses_a_missing_pixel_without_a_positive_diagonal(redblack):
    from depthfill.errors import SolverError

    raw, n, w, K = frame(12)
    S = assemble_system(raw, n, w, K)
    diag = S.stencil[0].copy()
    hole = raw == 0
    for k in (0, 1):  # one missing pixel of each colour
        v, u = np.argwhere(hole & (np.add.outer(np.arange(raw.shape[0]), np.arange(raw.shape[1])) % 2 == k))[2]
        diag[v, u] = 0.0
    with pytest.raises(SolverError, match="not positive definite"):
        schur_mod.schur_cg_solve(None, S.b, hole.ravel(), stencil=(diag, *S.stencil[1:]), redblack=redblack)


@pytest.mark.parametrize("grid", [False, True])
def test_both_cg_implementations_stop_at_maxiter_with_a_solver_error(grid):
    from depthfill.errors import SolverError

    raw, n, w, K = frame(9, H=40, W=52)
    S = assemble_system(raw, n, w, K)
    with pytest.raises(SolverError, match="did not converge in 1 iterations"):
        schur_mod.schur_cg_solve(S.A, S.b, (raw == 0).ravel(), x0=raw.ravel(), rtol=1e-14, maxiter=1,
                                 stencil=S.stencil if grid else None)


def test_kernels_compile_without_a_disk_cache_where_none_is_writable(monkeypatch):
    """numba's cache=True raises "cannot cache function ...: no locator available" at compile time when neither the
    install folder nor $HOME is writable (a read-only install, docker --user): the kernel is compiled uncached."""
    numba = pytest.importorskip("numba")
    real = numba.njit

    def njit(*args, cache=False, **kw):
        if cache:
            raise RuntimeError("cannot cache function 'k': no locator available for file 'x.py'")
        return real(*args, cache=cache, **kw)

    def k(x):
        return x + 1

    monkeypatch.setattr(numba, "njit", njit)
    monkeypatch.setattr(_kernels, "_COMPILED", {})
    assert _kernels._njit(k)(41) == 42
