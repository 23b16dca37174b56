"""PDE inpainting: John D'Errico's inpaint_nans (MATLAB File Exchange #4551), methods 0 and 2."""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from ..errors import InputError, SolverError
from ._common import check_inputs


def _second_differences(H: int, W: int, rows: np.ndarray) -> sp.csr_matrix:
    """(len(rows), H*W) matrix: for each pixel index in ``rows``, the sum of its 1-D second differences
    along v and along u, each only where the pixel is not on that axis's border (inpaint_nans' ``fda``)."""
    v, u = np.divmod(rows, W)
    r_idx, c_idx, vals = [], [], []
    eq = np.arange(rows.size)
    for ok, step in (((v > 0) & (v < H - 1), W), ((u > 0) & (u < W - 1), 1)):
        e, p = eq[ok], rows[ok]
        r_idx += [e, e, e]
        c_idx += [p - step, p, p + step]
        vals += [np.ones(e.size), np.full(e.size, -2.0), np.ones(e.size)]
    return sp.csr_matrix((np.concatenate(vals), (np.concatenate(r_idx), np.concatenate(c_idx))),
                         shape=(rows.size, H * W))


#: Weight of the 4-neighbour smoothness term that fixes the bilinear part the observed pixels leave free.
_FREE_WEIGHT = 1e-6


def _pins_bilinear(known: np.ndarray) -> bool:
    """True when the observed pixels of the (H, W) mask ``known`` determine a bilinear a + b u + c v + d u v
    (the null space of inpaint_nans' border-dropped del^2): its 4 columns at those pixels have rank 4."""
    H, W = known.shape
    v, u = np.nonzero(known)
    u = (u - (W - 1) / 2.0) / max(W, 1)  # centred and scaled: the rank test is well conditioned
    v = (v - (H - 1) / 2.0) / max(H, 1)
    phi = np.stack([np.ones_like(u), u, v, u * v], axis=1)
    return bool(np.linalg.matrix_rank(phi.T @ phi, tol=1e-9) == 4)


def _smoothness_on_missing(H: int, W: int, missing: np.ndarray, x_known: np.ndarray):
    """(L, r): the normal equations of sum over 4-neighbour pairs (x_p - x_q)^2 in the missing pixels'
    unknowns (row-major), the observed pixels' values moved to the right-hand side."""
    idx = np.arange(H * W).reshape(H, W)
    p = np.concatenate([idx[:, :-1].ravel(), idx[:-1, :].ravel()])
    q = np.concatenate([idx[:, 1:].ravel(), idx[1:, :].ravel()])
    D = sp.csr_matrix((np.concatenate([np.ones(p.size), -np.ones(p.size)]),
                       (np.tile(np.arange(p.size), 2), np.concatenate([p, q]))), shape=(p.size, H * W))
    Dm = D[:, np.flatnonzero(missing)]
    return (Dm.T @ Dm).tocsc(), -(Dm.T @ (D @ x_known))


def fill_pde(color, raw_depth, intrinsics=None, *, method: int = 0, backend: str = "auto") -> np.ndarray:
    """Fill holes by D'Errico's inpaint_nans: a Laplacian (del^2 = 0) on the missing pixels.

    Args:
        color: ignored (may be None); accepted for the common baseline signature.
        raw_depth: (H, W) float metres, 0 = missing; at least one observed pixel.
        intrinsics: ignored.
        method: 0 (inpaint_nans' default) = least squares on del^2 written at every missing pixel *and* its
            4-neighbours; 2 = del^2 = 0 at the missing pixels only (a square system, solved directly).
        backend: sparse SPD solver for method 0's normal equations (depthfill.solve.solve_spd).

    Returns:
        (H, W) float32 metres; observed pixels are returned unchanged (exactly).

    Notes:
        As in inpaint_nans, del^2 at a pixel is the sum of the 1-D second differences along rows and
        columns, each dropped at the image border of its axis, so a linear ramp is reproduced exactly by
        both methods (also in holes touching the border). Method 2 fixes the four image corners with
        ``-2 u + u_right + u_below`` as the original does. Unknowns are the missing pixels, row-major.
        The border-dropped del^2 is zero on every bilinear function a + b u + c v + d u v, so method 0's fill
        is unique only where the observed pixels pin that down (four or more, not all on one line or on two
        lines through a rectangle's sides; any real frame's do). Where they do not (one to three pixels, a
        single row or column of them), the part of the fill they leave free is chosen the smoothest: a
        1e-6-weighted 4-neighbour smoothness term, added only then, makes one observed pixel give a constant
        and two a ramp (:func:`_pins_bilinear`).
    """
    from ..solve import solve_spd

    if method not in (0, 2):
        raise InputError(f"method must be 0 or 2 (inpaint_nans' Laplacian methods), got {method!r}")
    _, d = check_inputs(color, raw_depth, needs_color=False)
    H, W = d.shape
    missing = (d == 0).ravel()
    if not missing.any():
        return d.astype(np.float32)
    nan_idx = np.flatnonzero(missing)
    known = ~missing
    x_known = d.ravel() * known
    if method == 0:
        m2 = missing.reshape(H, W)
        work = m2.copy()
        work[1:] |= m2[:-1]
        work[:-1] |= m2[1:]
        work[:, 1:] |= m2[:, :-1]
        work[:, :-1] |= m2[:, 1:]
        fda = _second_differences(H, W, np.flatnonzero(work.ravel()))
        A = fda[:, nan_idx]
        keep = np.diff(A.indptr) > 0          # equations touching an unknown
        A = A[keep]
        rhs = -(fda[keep] @ x_known)
        N = (A.T @ A).tocsc()
        g = A.T @ rhs
        if not _pins_bilinear(known.reshape(H, W)):
            L, r = _smoothness_on_missing(H, W, missing, x_known)
            N, g = (N + _FREE_WEIGHT * L).tocsc(), g + _FREE_WEIGHT * r
        try:
            x, _ = solve_spd(N, g, backend=backend)
        except SolverError as exc:
            raise InputError(f"inpaint_nans method 0: too few observed pixels for a unique fill ({exc})") from None
    else:
        fda = _second_differences(H, W, nan_idx).tolil()
        pos = {int(p): i for i, p in enumerate(nan_idx) if p in (0, W - 1, (H - 1) * W, H * W - 1)}
        corners = {0: (1, W), W - 1: (-1, W), (H - 1) * W: (1, -W), H * W - 1: (-1, -W)}
        for p, i in pos.items():
            du, dv = corners[p]
            fda.rows[i], fda.data[i] = [], []
            for q, val in ((p, -2.0), (p + du, 1.0), (p + dv, 1.0)):
                fda[i, q] = val
        fda = fda.tocsr()
        A = fda[:, nan_idx].tocsc()
        rhs = -(fda @ x_known)
        import warnings

        with warnings.catch_warnings():
            warnings.simplefilter("error", spla.MatrixRankWarning)
            try:
                x = spla.spsolve(A, rhs)
            except spla.MatrixRankWarning as exc:
                raise InputError(f"inpaint_nans method 2: singular system ({exc})") from None
    out = d.ravel().copy()
    out[nan_idx] = x
    return out.reshape(H, W).astype(np.float32)
