"""The fast exact solver: eliminate the missing pixels with a sparse Cholesky, then conjugate gradients on
the observed pixels' Schur complement.

Why it is fast: with the paper's weights an observed pixel carries a data weight of lambda_D^2 = 1e6 on its
diagonal, so the observed block A_OO is strongly diagonal and the Schur complement
S = A_OO - A_OH A_HH^-1 A_HO is well conditioned: CG preconditioned by the diagonal of A_OO converges in
4-15 iterations. The expensive direct factorisation is needed only for A_HH,
the block of the missing pixels, whose graph is the union of the holes: typically a few times smaller than
the full grid and broken into blobs, so its factor has far less fill than the full grid's. The answer is the
same minimiser as a direct solve of the full system, up to the CG tolerance (within 0.005 mm at the default
weights and tolerances; 1e-4 to 3e-3 mm measured).

Notes:
    Unknowns keep the row-major order of depthfill.solve.assemble. ``split`` marks the pixels to eliminate
    directly (normally D0 == 0). The hole block's fill-reducing ordering (AMD) is recomputed per image
    because the holes change; it costs a few milliseconds. Two implementations of the same iteration: on the
    split sparse blocks (any SPD matrix) and, for the depth systems' 5-point stencil with numba, on the image
    grid (``stencil=``: A_OO applied as the stencil, no split of A_OO; docs/solver.md has the timings). On the
    grid the hole block is factored by halves: its checkerboard colour with more missing pixels touches only
    the other colour, so it is eliminated by division and CHOLMOD factors the rest (``redblack``).
"""
from __future__ import annotations

import time

import numpy as np
import scipy.sparse as sp

from ..errors import SolverError
from . import _kernels
from ._cholmod import HAVE_CHOLMOD, cholmod


def _split_blocks(A, hole: np.ndarray):
    """Index lists and the blocks A_HH (CSC), A_HO, A_OO (CSR) of symmetric ``A`` split by ``hole``.

    A symmetric CSC matrix is its own CSR, and A_HH its own CSC: both are reinterpreted, not converted
    (the two conversions cost 13 + 12 ms of the 53 ms this took at 640x480)."""
    if getattr(A, "format", None) == "csc":
        A = sp.csr_matrix((A.data, A.indices, A.indptr), shape=A.shape)  # A = A^T
    else:
        A = sp.csr_matrix(A)
    if _kernels.HAVE_NUMBA:  # one compiled pass over the nonzeros (15 -> 3 ms at 640x480)
        hi, oi, hh, ho, oo = _kernels.split_symmetric(A.indptr, A.indices, A.data, np.ascontiguousarray(hole))
        nh, no = hi.size, oi.size
        return (hi, oi, sp.csc_matrix((hh[2], hh[1], hh[0]), shape=(nh, nh)),
                sp.csr_matrix((ho[2], ho[1], ho[0]), shape=(nh, no)),
                sp.csr_matrix((oo[2], oo[1], oo[0]), shape=(no, no)))
    hi = np.flatnonzero(hole)
    oi = np.flatnonzero(~hole)
    Ah = A[hi]
    h = Ah[:, hi]
    if not h.has_sorted_indices:
        h.sort_indices()
    Ahh = sp.csc_matrix((h.data, h.indices, h.indptr), shape=h.shape)  # symmetric block
    return hi, oi, Ahh, Ah[:, oi], A[oi][:, oi]


def _factorize_block(Ahh: sp.csc_matrix, block_solver: str = "auto"):
    """Sparse Cholesky of the missing pixels' block: CHOLMOD (AMD, simplicial) or SuperLU ("auto": CHOLMOD when
    scikit-sparse imports)."""
    if block_solver not in ("auto", "cholmod", "superlu"):
        raise ValueError(f"block_solver must be 'auto', 'cholmod' or 'superlu', got {block_solver!r}")
    if block_solver == "cholmod" or (block_solver == "auto" and HAVE_CHOLMOD):
        try:
            factor = cholmod.analyze(Ahh, mode="simplicial", ordering_method="amd")
            factor.cholesky_inplace(Ahh)
        except cholmod.CholmodNotPositiveDefiniteError as exc:
            raise SolverError(f"the missing pixels' block is not positive definite ({exc})") from None
        return factor.solve_A, "cholmod"
    import scipy.sparse.linalg as spla

    try:
        lu = spla.splu(Ahh, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0, options=dict(SymmetricMode=True))
    except RuntimeError as exc:
        raise SolverError(f"the missing pixels' block is singular ({exc})") from None
    return lu.solve, "superlu"


def _preconditioner(Aoo: sp.csr_matrix, kind: str):
    """(M^-1, name, 1 / diagonal or None) for the Schur system from the observed block: "jacobi" (its
    diagonal) or "sgs" (one symmetric Gauss-Seidel sweep of A_OO, pyamg's compiled kernel: about half the
    iterations, each dearer; measured slower than Jacobi on real Kinect frames at 320x256 and 640x480)."""
    diag = Aoo.diagonal()
    if np.any(diag <= 0):
        raise SolverError("an observed pixel has no positive diagonal: the system is singular")
    if kind == "sgs":
        try:
            from pyamg.relaxation.relaxation import gauss_seidel
        except ImportError:
            kind = "jacobi"
        else:
            def sgs(r):
                z = np.zeros(r.shape)
                gauss_seidel(Aoo, z, r, iterations=1, sweep="symmetric")
                return z
            return sgs, "sgs", None
    if kind != "jacobi":
        raise ValueError(f"preconditioner must be 'sgs' or 'jacobi', got {kind!r}")
    inv_d = 1.0 / diag
    return (lambda r: inv_d * r), "jacobi", inv_d


def _converged(residuals: list, bnorm: float, zmax: float, *, rtol: float, depth_tol: float, it: int,
               maxiter: int) -> bool:
    """CG's stopping rule (schur_cg_solve's ``rtol`` / ``depth_tol``), the same for both implementations; a
    SolverError once ``maxiter`` iterations have not reached it."""
    if residuals[-1] <= rtol * bnorm or (depth_tol > 0 and zmax <= depth_tol):
        return True
    if it >= maxiter:
        raise SolverError(f"Schur-complement CG did not converge in {maxiter} iterations "
                          f"(relative residual {residuals[-1] / bnorm:.2e}; a weak data term converges slowly: "
                          "backend 'cholmod' or 'superlu' solves the system directly)")
    return False


def _info(factorizer: str, preconditioner: str, factor_s: float, solve_s: float, it: int, residuals: list) -> dict:
    """schur_cg_solve's info dict."""
    return {"backend": "schur", "block_factorizer": factorizer, "preconditioner": preconditioner,
            "factor_s": factor_s, "solve_s": solve_s, "iterations": it, "residuals": residuals,
            "symbolic_reused": False}


def schur_cg_solve(A, b: np.ndarray, split: np.ndarray, *, x0: np.ndarray | None = None, rtol: float = 1e-8,
                   depth_tol: float = 0.0, maxiter: int = 500, callback=None, preconditioner: str = "jacobi",
                   block_solver: str = "auto", stencil=None, redblack: bool = True) -> tuple[np.ndarray, dict]:
    """Solve SPD A x = b by direct elimination of the ``split`` unknowns and PCG on the rest.

    Args:
        A: (n, n) symmetric positive-definite sparse matrix (both triangles stored; a CSC matrix is used as
            its own CSR).
        b: (n,) right-hand side.
        split: (n,) bool, True for unknowns eliminated directly (the missing pixels).
        x0: initial guess for all unknowns (only the other unknowns' part is used), e.g. the raw depth.
        rtol: the relative residual ||r|| / ||b_O|| of the Schur system (b_O: the observed unknowns' part of
            ``b``) at which CG stops.
        depth_tol: CG also stops when the largest entry of the preconditioned residual M^-1 r (an estimate of
            the largest change the remaining iterations would make, in the unknowns' units: metres for depth)
            is at most this; 0 = the ``rtol`` rule alone. Measured on the depth systems (the depth2depth
            reference frame and real Kinect frames, 320x256 and 640x480): the true largest error was 1.0-2.0x
            this estimate (both preconditioners).
        maxiter: CG iteration limit; reaching it raises SolverError.
        callback: called with the residual norm after every iteration (pyamg style).
        preconditioner: "jacobi" (the observed block's diagonal; its update is one compiled pass where numba
            is installed) or "sgs" (a symmetric Gauss-Seidel sweep of the observed block: half the iterations,
            each dearer; falls back to "jacobi" when pyamg is not installed).
        block_solver: the missing pixels' factorisation: "cholmod", "superlu" or "auto" (CHOLMOD when
            scikit-sparse imports).
        stencil: ``A`` as a 5-point stencil on an (H, W) grid, (diag (H, W), er (H, W-1), ed (H-1, W)): the
            diagonal and the entries A[p, p + (0, 1)], A[p, p + (1, 0)] (DepthSystem.stencil). Given, with numba
            and the Jacobi preconditioner, CG runs on the image grid: A_OO is applied as the stencil, with the
            new direction in the same pass, and only the missing pixels' blocks are extracted (640x480, 7%
            missing: 2-3 ms an iteration instead of 5-6, and no split of A_OO); the same iterates up to the
            order of additions. ``A`` is then not read.
        redblack: on the image grid, factor only the checkerboard half of the missing pixels and eliminate
            the other half by division (exact: a 5-point stencil couples a pixel only with the other colour;
            a Cholesky of A_HH with those pixels ordered first). False: factor the whole block.

    Returns:
        (x, info) with info = {"backend": "schur", "factor_s", "solve_s", "iterations", "residuals"}.
    """
    if stencil is not None and _kernels.HAVE_NUMBA and preconditioner == "jacobi":
        return _schur_cg_grid(stencil, b, split, x0=x0, rtol=rtol, depth_tol=depth_tol, maxiter=maxiter,
                              callback=callback, block_solver=block_solver, redblack=redblack)
    t0 = time.perf_counter()
    b = np.asarray(b, dtype=np.float64)
    hole = np.asarray(split, dtype=bool).ravel()
    hi, oi, Ahh, Aho, Aoo = _split_blocks(A, hole)
    Aoh = Aho.T  # CSC view of the transpose
    if hi.size:
        solve_h, factorizer = _factorize_block(Ahh, block_solver)
    else:
        factorizer = "none"

        def solve_h(r):
            return r
    t1 = time.perf_counter()
    bh, bo = b[hi], b[oi]
    prec, prec_name, inv_d = _preconditioner(Aoo, preconditioner)
    xo = np.zeros(oi.size) if x0 is None else np.asarray(x0, dtype=np.float64).ravel()[oi].copy()
    # The missing pixels' depths for the current xo, xh = A_HH^-1 (b_H - A_HO xo), are kept up to date by the
    # same steps as xo (xh -= alpha w, w = A_HH^-1 A_HO p), so one solve with A_HH per iteration is all it takes.
    xh = solve_h(bh - Aho @ xo) if hi.size else np.zeros(0)
    r = bo - Aoo @ xo - (Aoh @ xh if hi.size else 0.0)  # the Schur residual: (b_O - A_OH A_HH^-1 b_H) - S xo
    z = prec(r)
    p = z.copy()
    rz = r @ z
    bnorm = max(float(np.sqrt(bo @ bo)), 1e-300)
    residuals = [float(np.sqrt(r @ r))]
    it = 0

    zmax = float(np.abs(z).max(initial=0.0))  # the largest remaining change, estimated (depth_tol)
    fused = _kernels.HAVE_NUMBA and inv_d is not None

    while not _converged(residuals, bnorm, zmax, rtol=rtol, depth_tol=depth_tol, it=it, maxiter=maxiter):
        Sp = Aoo @ p
        w = solve_h(Aho @ p) if hi.size else None
        if fused:  # the same recurrences, each a single compiled pass over the observed pixels
            pSp = _kernels.sub_dot(Sp, Aoh @ w, p) if w is not None else float(p @ Sp)
            alpha = rz / pSp
            rz_new, rnorm, zmax = _kernels.cg_step(alpha, xo, r, p, Sp, inv_d, z)
            _kernels.cg_direction(p, z, rz_new / rz)
            residuals.append(float(rnorm))
        else:
            if w is not None:
                Sp -= Aoh @ w
            alpha = rz / (p @ Sp)
            xo += alpha * p
            r -= alpha * Sp
            z = prec(r)
            rz_new = r @ z
            p *= rz_new / rz  # p = z + beta p, in place
            p += z
            residuals.append(float(np.sqrt(r @ r)))
            zmax = float(np.abs(z).max(initial=0.0))
        if w is not None:
            xh -= alpha * w
        rz = rz_new
        it += 1
        if callback is not None:
            callback(residuals[-1])
    x = np.empty(b.shape[0])
    x[oi] = xo
    x[hi] = xh
    t2 = time.perf_counter()
    return x, _info(factorizer, prec_name, t1 - t0, t2 - t1, it, residuals)


def _factorize_redblack(diag, er, ed, hole, nh: int, block_solver: str):
    """A solve with the missing pixels' block A_HH (nh, in grid_hole_blocks' order) that factors only its
    checkerboard half: the other half has only neighbours of the first colour, so it is eliminated exactly
    by a division (_kernels.grid_hole_redblack). Its Cholesky factor is a Cholesky factor of A_HH in an order
    that takes those pixels first; at 640x480 on the reference frame the half's AMD ordering and factor cost
    about half / 0.85x of the whole block's and have 0.84x its fill (docs/solver.md)."""
    ok, black, _red, s, lists = _kernels.grid_hole_redblack(diag, er, ed, hole, -1)
    if not ok:
        raise SolverError("the missing pixels' block is not positive definite (a missing pixel has no positive "
                          "diagonal)")
    bpos, bnb, bcoef, rpos, rinv, rnb, rcoef = lists
    nb = black.size
    solve_s = None
    factorizer = "redblack"  # every missing pixel eliminated by division: nothing left to factor
    if nb:
        solve_s, name = _factorize_block(sp.csc_matrix((s[2], s[1], s[0]), shape=(nb, nb)), block_solver)
        factorizer = f"{name}+redblack"
    t = np.empty(nb)
    y = np.zeros(nb)

    def solve_h(rhs):
        rhs = np.ascontiguousarray(rhs, dtype=np.float64)
        out = np.empty(nh)
        if nb:
            _kernels.redblack_reduce(bpos, bnb, bcoef, rhs, t)
            y[:] = solve_s(t)
        _kernels.redblack_expand(bpos, rpos, rinv, rnb, rcoef, rhs, y, out)
        return out

    return solve_h, factorizer


def _schur_cg_grid(stencil, b, split, *, x0, rtol, depth_tol, maxiter, callback, block_solver, redblack=True):
    """schur_cg_solve on the image grid (see its ``stencil``): every vector is (H, W), 0 at the missing pixels
    where it belongs to the observed unknowns; the missing pixels' depths are kept in ``xh``."""
    t0 = time.perf_counter()
    diag, er, ed = (np.ascontiguousarray(a, dtype=np.float64) for a in stencil)
    H, W = diag.shape
    if er.shape != (H, W - 1) or ed.shape != (H - 1, W):
        raise ValueError(f"stencil must be (H, W), (H, W-1), (H-1, W) arrays, got {diag.shape}, {er.shape}, "
                         f"{ed.shape}")
    hole = np.ascontiguousarray(np.asarray(split, dtype=bool).reshape(H, W))
    hi, hh, nb_idx, nb_val = _kernels.grid_hole_blocks(diag, er, ed, hole, not redblack)
    nh = hi.size
    factorizer = "none"
    solve_h = None
    if nh and redblack:
        solve_h, factorizer = _factorize_redblack(diag, er, ed, hole, nh, block_solver)
    elif nh:
        Ahh = sp.csc_matrix((hh[2], hh[1], hh[0]), shape=(nh, nh))
        solve_h, factorizer = _factorize_block(Ahh, block_solver)
    t1 = time.perf_counter()
    B = np.ascontiguousarray(np.asarray(b, dtype=np.float64).reshape(H, W))
    X = np.zeros((H, W)) if x0 is None else np.array(x0, dtype=np.float64).reshape(H, W)
    X[hole] = 0.0
    ph = np.empty(nh)
    xh = np.zeros(0)
    if nh:  # the missing pixels' depths for the observed ones: A_HH^-1 (b_H - A_HO x_O)
        _kernels.hole_gather(nb_idx, nb_val, X, ph)
        xh = solve_h(B.reshape(-1)[hi] - ph)
        X.reshape(-1)[hi] = xh
    AX = np.empty((H, W))
    _kernels.grid_matvec(diag, er, ed, X, AX)
    X.reshape(-1)[hi] = 0.0
    # the Schur residual at the observed pixels, b_O - A_OO x_O - A_OH x_H, and the Jacobi preconditioner
    r = np.empty((H, W))
    inv_d = np.empty((H, W))
    ok, rz, zmax, rnorm, bnorm = _kernels.grid_cg_start(diag, hole, B, AX, r, inv_d)
    if not ok:
        raise SolverError("an observed pixel has no positive diagonal: the system is singular")
    bnorm = max(bnorm, 1e-300)
    residuals = [float(rnorm)]
    p = np.zeros((H, W))
    Sp = np.empty((H, W))
    beta = 0.0
    it = 0
    while not _converged(residuals, bnorm, zmax, rtol=rtol, depth_tol=depth_tol, it=it, maxiter=maxiter):
        pSp = _kernels.grid_direction_matvec(diag, er, ed, inv_d, r, p, beta, Sp)
        w = None
        if nh:  # Sp -= A_OH A_HH^-1 A_HO p; p . Sp changes by -(A_HO p) . w
            _kernels.hole_gather(nb_idx, nb_val, p, ph)
            w = solve_h(ph)
            _kernels.hole_scatter(nb_idx, nb_val, w, Sp)
            pSp -= float(ph @ w)
        alpha = rz / pSp
        rz_new, rnorm, zmax = _kernels.grid_cg_step(alpha, X, r, p, Sp, inv_d)
        beta = rz_new / rz
        residuals.append(float(rnorm))
        if w is not None:
            xh -= alpha * w
        rz = rz_new
        it += 1
        if callback is not None:
            callback(residuals[-1])
    x = X.reshape(-1)
    x[hi] = xh
    t2 = time.perf_counter()
    return x, _info(factorizer, "jacobi", t1 - t0, t2 - t1, it, residuals)
