"""Compiled loops for the solve's hot spots (numba, optional): the tangent term's assembly, the CSC fill, the
Schur block split, the CG update and the flood fill that finds underconstrained holes.

Each replaces a chain of whole-array numpy or scipy operations by one pass; the code it replaces stays in
depthfill.solve.assemble / schur / refill and runs when numba is not installed, when ``DEPTHFILL_NUMBA=0`` is
set or after ``compiled_kernels(False)``. The two paths give the same results up to the order of floating-point
additions (tests/solve/test_kernels.py). Measured at 640x480 on this 2-core machine: the tangent term 22 -> 3 ms,
the block split 15 -> 3 ms; whole frames 175 -> 142 ms (docs/results/README.md).

The kernels are compiled on first use and cached on disk (numba's ``cache=True``: ``__pycache__`` beside this
file, or ``$NUMBA_CACHE_DIR``); they release the GIL, so solves in a thread pool run in parallel.
"""
from __future__ import annotations

import importlib.util
import os

import numpy as np

#: Environment variable: "0" switches the compiled kernels off (the numpy path).
ENV = "DEPTHFILL_NUMBA"

#: Whether the solve uses the kernels: numba is installed and not switched off. numba itself is imported (and
#: the kernels compiled or loaded from its cache, ~0.3 s) only when a solve first needs them.
HAVE_NUMBA = os.environ.get(ENV, "1") != "0" and importlib.util.find_spec("numba") is not None

_COMPILED: dict = {}


def compiled_kernels(enabled: bool | None = None) -> bool:
    """Whether the solve uses the compiled kernels; ``enabled`` switches them on (where numba is installed)
    or off for this process. Off is the numpy path: the same results, slower per frame, no compile or cache
    load on first use (the single-frame command line switches them off)."""
    global HAVE_NUMBA
    if enabled is not None:
        HAVE_NUMBA = bool(enabled) and importlib.util.find_spec("numba") is not None
    return HAVE_NUMBA


def _njit(fn):
    """The kernel ``fn``, compiled on its first call (numba.njit, cached on disk, GIL released)."""
    name = fn.__name__

    def call(*args):
        kernel = _COMPILED.get(name)
        if kernel is None:
            import numba  # type: ignore[import-not-found, import-untyped, unused-ignore]

            try:
                kernel = numba.njit(cache=True, nogil=True)(fn)
            except RuntimeError:  # "cannot cache function ...: no locator available": no writable cache folder
                kernel = numba.njit(cache=False, nogil=True)(fn)  # (a read-only install, no writable $HOME)
            _COMPILED[name] = kernel
        return kernel(*args)

    call.__name__ = name
    call.__doc__ = fn.__doc__
    return call


@_njit
def tangent_term(n, w, fx, fy, cx, cy, diag, er, ed):  # pragma: no cover - compiled
    """Add the tangent residuals r = w(p) <X(q) - X(p), n(p)> (every camera-facing normal, 4 neighbours) to
    the normal equations: ``diag`` (H, W), ``er`` (H, W-1) the entries A[p, p + (0, 1)], ``ed`` (H-1, W)
    the entries A[p, p + (1, 0)]. ``n`` (H, W, 3) float64 unit normals (OpenCV frame), ``w`` (H, W) float64
    the residual weight of each pixel (0 = none). Returns the number of residuals."""
    H, W = w.shape
    count = 0
    for v in range(H):
        ray_y = (v - cy) / fy
        for u in range(W):
            wp = w[v, u]
            nx = n[v, u, 0]
            ny = n[v, u, 1]
            nz = n[v, u, 2]
            if not (nz < 0.0 and wp != 0.0):
                continue
            w2 = wp * wp
            s = nx * ((u - cx) / fx) + ny * ray_y + nz  # n(p) . ray(p)
            w2s = w2 * s
            w2ss = w2s * s
            if u + 1 < W:  # q = p + (0, 1): r = w_p (a_q D_q - s_p D_p)
                a = s + nx / fx
                diag[v, u] += w2ss
                diag[v, u + 1] += w2 * a * a
                er[v, u] -= w2s * a
                count += 1
            if u >= 1:  # q = p - (0, 1)
                a = s - nx / fx
                diag[v, u] += w2ss
                diag[v, u - 1] += w2 * a * a
                er[v, u - 1] -= w2s * a
                count += 1
            if v + 1 < H:  # q = p + (1, 0)
                a = s + ny / fy
                diag[v, u] += w2ss
                diag[v + 1, u] += w2 * a * a
                ed[v, u] -= w2s * a
                count += 1
            if v >= 1:  # q = p - (1, 0)
                a = s - ny / fy
                diag[v, u] += w2ss
                diag[v - 1, u] += w2 * a * a
                ed[v - 1, u] -= w2s * a
                count += 1
    return count


@_njit
def cg_step(alpha, x, r, p, Sp, inv_d, z):  # pragma: no cover - compiled
    """One Jacobi-preconditioned CG update in one pass: x += alpha p, r -= alpha Sp, z = inv_d r.
    Returns (r . z, ||r||, max |z|)."""
    rz = 0.0
    rr = 0.0
    zmax = 0.0
    for i in range(x.size):
        x[i] += alpha * p[i]
        ri = r[i] - alpha * Sp[i]
        r[i] = ri
        zi = inv_d[i] * ri
        z[i] = zi
        rz += ri * zi
        rr += ri * ri
        if abs(zi) > zmax:
            zmax = abs(zi)
    return rz, np.sqrt(rr), zmax


@_njit
def split_symmetric(indptr, indices, data, hole):  # pragma: no cover - compiled
    """Split a symmetric CSR matrix by ``hole`` (n,) bool into its blocks A_HH, A_HO, A_OO, each returned as
    CSR (indptr, indices, data) with the unknowns of each set numbered in ascending order (column indices stay
    sorted when they were). Returns (hi, oi, hh, ho, oo), hi / oi the original indices of each set. A counting
    pass sizes every block exactly (no allocation of the worst case: at 640x480 those were 54 MB of fresh pages
    per frame)."""
    n = hole.size
    pos = np.empty(n, np.int64)
    nh = 0
    for i in range(n):
        if hole[i]:
            pos[i] = nh
            nh += 1
        else:
            pos[i] = i - nh
    no = n - nh
    n_hh = 0
    n_ho = 0
    n_oo = 0
    for i in range(n):
        hi_row = hole[i]
        for k in range(indptr[i], indptr[i + 1]):
            if hole[indices[k]]:
                if hi_row:
                    n_hh += 1
            elif hi_row:
                n_ho += 1
            else:
                n_oo += 1
    hi = np.empty(nh, np.int64)
    oi = np.empty(no, np.int64)
    hh_ptr = np.zeros(nh + 1, indptr.dtype)  # the input's index type (scipy: int32 below 2^31 nonzeros)
    ho_ptr = np.zeros(nh + 1, indptr.dtype)
    oo_ptr = np.zeros(no + 1, indptr.dtype)
    hh_idx = np.empty(n_hh, indices.dtype)
    hh_val = np.empty(n_hh, data.dtype)
    ho_idx = np.empty(n_ho, indices.dtype)
    ho_val = np.empty(n_ho, data.dtype)
    oo_idx = np.empty(n_oo, indices.dtype)
    oo_val = np.empty(n_oo, data.dtype)
    a = 0
    b = 0
    c = 0
    for i in range(n):
        r = pos[i]
        if hole[i]:
            hi[r] = i
            for k in range(indptr[i], indptr[i + 1]):
                j = indices[k]
                if hole[j]:
                    hh_idx[a] = pos[j]
                    hh_val[a] = data[k]
                    a += 1
                else:
                    ho_idx[b] = pos[j]
                    ho_val[b] = data[k]
                    b += 1
            hh_ptr[r + 1] = a
            ho_ptr[r + 1] = b
        else:
            oi[r] = i
            for k in range(indptr[i], indptr[i + 1]):
                j = indices[k]
                if not hole[j]:
                    oo_idx[c] = pos[j]
                    oo_val[c] = data[k]
                    c += 1
            oo_ptr[r + 1] = c
    return hi, oi, (hh_ptr, hh_idx, hh_val), (ho_ptr, ho_idx, ho_val), (oo_ptr, oo_idx, oo_val)


@_njit
def cg_direction(p, z, beta):  # pragma: no cover - compiled
    """p = z + beta p, in place."""
    for i in range(p.size):
        p[i] = z[i] + beta * p[i]


@_njit
def sub_dot(a, b, p):  # pragma: no cover - compiled
    """a -= b in place; returns p . a."""
    acc = 0.0
    for i in range(a.size):
        ai = a[i] - b[i]
        a[i] = ai
        acc += p[i] * ai
    return acc


@_njit
def stencil5_csc_data(diag, er, ed, data):  # pragma: no cover - compiled
    """Fill ``data`` (the values of the symmetric 5-point CSC pattern of depthfill.solve.assemble.grid_pattern)
    from the diagonal (H, W) and the right / down entries ``er`` (H, W-1), ``ed`` (H-1, W): column p = (v, u)
    holds, by increasing row, p - W, p - 1, p, p + 1, p + W where they exist."""
    H, W = diag.shape
    k = 0
    for v in range(H):
        for u in range(W):
            if v > 0:
                data[k] = ed[v - 1, u]
                k += 1
            if u > 0:
                data[k] = er[v, u - 1]
                k += 1
            data[k] = diag[v, u]
            k += 1
            if u + 1 < W:
                data[k] = er[v, u]
                k += 1
            if v + 1 < H:
                data[k] = ed[v, u]
                k += 1
    return k


@_njit
def tied_to_observed(missing, strong):  # pragma: no cover - compiled
    """(H, W) bool: the missing pixels joined to an observed pixel by a chain of 4-neighbour ties (two
    neighbours are tied when either is ``strong``); a flood fill from the observed pixels."""
    H, W = missing.shape
    seen = np.zeros((H, W), np.bool_)
    stack = np.empty(H * W, np.int64)
    top = 0
    for v in range(H):
        for u in range(W):
            if not missing[v, u]:
                continue
            for dv, du in ((0, 1), (0, -1), (1, 0), (-1, 0)):
                qv = v + dv
                qu = u + du
                if 0 <= qv < H and 0 <= qu < W and not missing[qv, qu] and (strong[v, u] or strong[qv, qu]):
                    seen[v, u] = True
                    stack[top] = v * W + u
                    top += 1
                    break
    while top > 0:
        top -= 1
        v = stack[top] // W
        u = stack[top] % W
        for dv, du in ((0, 1), (0, -1), (1, 0), (-1, 0)):
            qv = v + dv
            qu = u + du
            if 0 <= qv < H and 0 <= qu < W and missing[qv, qu] and not seen[qv, qu] and \
                    (strong[v, u] or strong[qv, qu]):
                seen[qv, qu] = True
                stack[top] = qv * W + qu
                top += 1
    return seen


# --- the Schur CG on the image grid (5-point systems): vectors are (H, W) arrays, A_OO applied as its stencil ---


@_njit
def grid_hole_blocks(diag, er, ed, hole, with_block=True):  # pragma: no cover - compiled
    """The missing pixels' blocks of the symmetric 5-point matrix with diagonal ``diag`` (H, W) and entries
    A[p, p + (0, 1)] = ``er`` (H, W-1), A[p, p + (1, 0)] = ``ed`` (H-1, W); ``hole`` (H, W) bool.

    Returns (hi, hh, nb_idx, nb_val): hi (nh,) the missing pixels' flat indices in row-major order; hh = A_HH
    as CSC (indptr, indices, data) in that order (rows sorted); nb_idx (nh, 4) the flat indices of each missing
    pixel's observed 4-neighbours (-1: none) and nb_val (nh, 4) their entries: the coupling A_HO.
    ``with_block`` False: hh is left empty (the red-black path builds its own block)."""
    H, W = diag.shape
    rank = np.full(H * W, -1, np.int64)
    nh = 0
    for v in range(H):
        for u in range(W):
            if hole[v, u]:
                rank[v * W + u] = nh
                nh += 1
    hi = np.empty(nh, np.int64)
    indptr = np.zeros(nh + 1, np.int32)
    indices = np.empty(5 * nh, np.int32)
    data = np.empty(5 * nh, np.float64)
    nb_idx = np.full((nh, 4), -1, np.int64)
    nb_val = np.zeros((nh, 4), np.float64)
    k = 0
    j = 0
    for v in range(H):
        for u in range(W):
            if not hole[v, u]:
                continue
            p = v * W + u
            hi[j] = p
            m = 0
            # by increasing index: up, left, self, right, down
            if v > 0:
                q = p - W
                if hole[v - 1, u]:
                    if with_block:
                        indices[k] = rank[q]
                        data[k] = ed[v - 1, u]
                        k += 1
                else:
                    nb_idx[j, m] = q
                    nb_val[j, m] = ed[v - 1, u]
                    m += 1
            if u > 0:
                q = p - 1
                if hole[v, u - 1]:
                    if with_block:
                        indices[k] = rank[q]
                        data[k] = er[v, u - 1]
                        k += 1
                else:
                    nb_idx[j, m] = q
                    nb_val[j, m] = er[v, u - 1]
                    m += 1
            if with_block:
                indices[k] = j
                data[k] = diag[v, u]
                k += 1
            if u + 1 < W:
                q = p + 1
                if hole[v, u + 1]:
                    if with_block:
                        indices[k] = rank[q]
                        data[k] = er[v, u]
                        k += 1
                else:
                    nb_idx[j, m] = q
                    nb_val[j, m] = er[v, u]
                    m += 1
            if v + 1 < H:
                q = p + W
                if hole[v + 1, u]:
                    if with_block:
                        indices[k] = rank[q]
                        data[k] = ed[v, u]
                        k += 1
                else:
                    nb_idx[j, m] = q
                    nb_val[j, m] = ed[v, u]
                    m += 1
            j += 1
            indptr[j] = k
    return hi, (indptr, indices[:k], data[:k]), nb_idx, nb_val


@_njit
def grid_hole_redblack(diag, er, ed, hole, parity):  # pragma: no cover - compiled
    """The missing pixels' block of the 5-point matrix (``diag``, ``er``, ``ed``, ``hole`` as in grid_hole_blocks)
    with its checkerboard half eliminated. Pixels (v, u) with (v + u) % 2 == ``parity`` ("red") have only
    neighbours of the other colour ("black"), so A_RR is diagonal and A_HH's Cholesky can take the red pixels
    first at no cost (``parity`` -1: the colour with more missing pixels): the black pixels' Schur complement
    S = A_BB - A_BR A_RR^-1 A_RB is what is left to factor (half the unknowns; each black pixel couples with the
    black pixels 2 steps away, (+-2, 0), (0, +-2) and (+-1, +-1), through their common red neighbours).

    Returns (ok, black, red, s, lists); ok False (and the rest empty) where a missing pixel's diagonal is not
    positive (the block is then not positive definite). black (nb,) and red (nr,) the flat indices of the black /
    red missing pixels in row-major order; s = S as CSC (indptr, indices, data) over the black pixels in that order
    (rows sorted; both triangles); lists = (bpos, bnb, bcoef, rpos, rinv, rnb, rcoef), what redblack_reduce /
    redblack_expand read: each black pixel's place in grid_hole_blocks' order of all the missing pixels, its red
    missing neighbours' places (nb, 4; -1: none) and A[b, r] / A[r, r]; each red pixel's place, 1 / A[r, r], its
    black missing neighbours' ranks among the black pixels (nr, 4; -1: none) and A[r, b]."""
    H, W = diag.shape
    pos = np.full((H, W), -1, np.int64)  # place among all the missing pixels
    crank = np.empty((H, W), np.int64)  # rank among the missing pixels of the same colour
    n0 = 0
    n1 = 0
    for v in range(H):
        for u in range(W):
            if hole[v, u]:
                if not diag[v, u] > 0.0:  # not positive definite: nothing to factor (the caller raises)
                    return False, pos.ravel()[:0], pos.ravel()[:0], None, None
                pos[v, u] = n0 + n1
                if (v + u) % 2:
                    crank[v, u] = n1
                    n1 += 1
                else:
                    crank[v, u] = n0
                    n0 += 1
    if parity < 0:  # eliminate the colour with more missing pixels
        parity = 1 if n1 > n0 else 0
    nr = n1 if parity == 1 else n0
    nb = n0 + n1 - nr
    black = np.empty(nb, np.int64)
    red = np.empty(nr, np.int64)
    bpos = np.empty(nb, np.int64)
    bnb = np.full((nb, 4), -1, np.int64)
    bcoef = np.zeros((nb, 4))
    rpos = np.empty(nr, np.int64)
    rinv = np.empty(nr)
    rnb = np.full((nr, 4), -1, np.int64)
    rcoef = np.zeros((nr, 4))
    indptr = np.zeros(nb + 1, np.int32)
    indices = np.empty(9 * nb, np.int32)
    data = np.empty(9 * nb, np.float64)
    k = 0
    j = 0
    i = 0
    for v in range(H):
        for u in range(W):
            if not hole[v, u]:
                continue
            if (v + u) % 2 == parity:  # red: its black missing neighbours (up, left, right, down)
                red[i] = v * W + u
                rpos[i] = pos[v, u]
                rinv[i] = 1.0 / diag[v, u]
                m = 0
                if v > 0 and hole[v - 1, u]:
                    rnb[i, m] = crank[v - 1, u]
                    rcoef[i, m] = ed[v - 1, u]
                    m += 1
                if u > 0 and hole[v, u - 1]:
                    rnb[i, m] = crank[v, u - 1]
                    rcoef[i, m] = er[v, u - 1]
                    m += 1
                if u + 1 < W and hole[v, u + 1]:
                    rnb[i, m] = crank[v, u + 1]
                    rcoef[i, m] = er[v, u]
                    m += 1
                if v + 1 < H and hole[v + 1, u]:
                    rnb[i, m] = crank[v + 1, u]
                    rcoef[i, m] = ed[v, u]
                    m += 1
                i += 1
                continue
            black[j] = v * W + u
            bpos[j] = pos[v, u]
            # the red missing neighbours U, L, R, D and g = A[b, r] / A[r, r] (0 where there is none)
            hu = v > 0 and hole[v - 1, u]
            hl = u > 0 and hole[v, u - 1]
            hr = u + 1 < W and hole[v, u + 1]
            hd = v + 1 < H and hole[v + 1, u]
            gu = ed[v - 1, u] / diag[v - 1, u] if hu else 0.0
            gl = er[v, u - 1] / diag[v, u - 1] if hl else 0.0
            gr = er[v, u] / diag[v, u + 1] if hr else 0.0
            gd = ed[v, u] / diag[v + 1, u] if hd else 0.0
            m = 0
            if hu:
                bnb[j, m] = pos[v - 1, u]
                bcoef[j, m] = gu
                m += 1
            if hl:
                bnb[j, m] = pos[v, u - 1]
                bcoef[j, m] = gl
                m += 1
            if hr:
                bnb[j, m] = pos[v, u + 1]
                bcoef[j, m] = gr
                m += 1
            if hd:
                bnb[j, m] = pos[v + 1, u]
                bcoef[j, m] = gd
                m += 1
            # S's column, by increasing flat index: (-2, 0), (-1, -1), (-1, 1), (0, -2), (0, 0), (0, 2), (1, -1),
            # (1, 1), (2, 0); each entry -sum over the paths b - r - b2 of g(r) A[r, b2], present where b2 is
            # missing and a path exists
            if hu and v > 1 and hole[v - 2, u]:
                indices[k] = crank[v - 2, u]
                data[k] = -gu * ed[v - 2, u]
                k += 1
            if (hu or hl) and v > 0 and u > 0 and hole[v - 1, u - 1]:
                indices[k] = crank[v - 1, u - 1]
                data[k] = -(gu * er[v - 1, u - 1] + gl * ed[v - 1, u - 1])
                k += 1
            if (hu or hr) and v > 0 and u + 1 < W and hole[v - 1, u + 1]:
                indices[k] = crank[v - 1, u + 1]
                data[k] = -(gu * er[v - 1, u] + gr * ed[v - 1, u + 1])
                k += 1
            if hl and u > 1 and hole[v, u - 2]:
                indices[k] = crank[v, u - 2]
                data[k] = -gl * er[v, u - 2]
                k += 1
            indices[k] = crank[v, u]
            data[k] = diag[v, u] - (gu * (ed[v - 1, u] if hu else 0.0) + gl * (er[v, u - 1] if hl else 0.0)
                                    + gr * (er[v, u] if hr else 0.0) + gd * (ed[v, u] if hd else 0.0))
            k += 1
            if hr and u + 2 < W and hole[v, u + 2]:
                indices[k] = crank[v, u + 2]
                data[k] = -gr * er[v, u + 1]
                k += 1
            if (hd or hl) and v + 1 < H and u > 0 and hole[v + 1, u - 1]:
                indices[k] = crank[v + 1, u - 1]
                data[k] = -(gd * er[v + 1, u - 1] + gl * ed[v, u - 1])
                k += 1
            if (hd or hr) and v + 1 < H and u + 1 < W and hole[v + 1, u + 1]:
                indices[k] = crank[v + 1, u + 1]
                data[k] = -(gd * er[v + 1, u] + gr * ed[v, u + 1])
                k += 1
            if hd and v + 2 < H and hole[v + 2, u]:
                indices[k] = crank[v + 2, u]
                data[k] = -gd * ed[v + 1, u]
                k += 1
            j += 1
            indptr[j] = k
    return True, black, red, (indptr, indices[:k], data[:k]), (bpos, bnb, bcoef, rpos, rinv, rnb, rcoef)


@_njit
def redblack_reduce(bpos, bnb, bcoef, rhs, t):  # pragma: no cover - compiled
    """t = r_B - A_BR A_RR^-1 r_R: the right-hand side ``rhs`` (nh,), in grid_hole_blocks' order of the missing
    pixels, brought to the black pixels of grid_hole_redblack (t (nb,); its lists bpos, bnb, bcoef)."""
    for j in range(bpos.shape[0]):
        s = rhs[bpos[j]]
        for m in range(4):
            q = bnb[j, m]
            if q < 0:
                break
            s -= bcoef[j, m] * rhs[q]
        t[j] = s


@_njit
def redblack_expand(bpos, rpos, rinv, rnb, rcoef, rhs, y, out):  # pragma: no cover - compiled
    """A_HH^-1 rhs from the black pixels' solution y (nb,) of S y = t: out (nh,), in the order of redblack_reduce,
    gets y at the black pixels and A_RR^-1 (r_R - A_RB y) at the red ones (grid_hole_redblack's lists)."""
    for j in range(bpos.shape[0]):
        out[bpos[j]] = y[j]
    for i in range(rpos.shape[0]):
        s = rhs[rpos[i]]
        for m in range(4):
            k = rnb[i, m]
            if k < 0:
                break
            s -= rcoef[i, m] * y[k]
        out[rpos[i]] = s * rinv[i]


@_njit
def grid_matvec(diag, er, ed, x, y):  # pragma: no cover - compiled
    """y = A x for the symmetric 5-point matrix (``diag``, ``er``, ``ed`` as in grid_hole_blocks); x, y (H, W)."""
    H, W = diag.shape
    for v in range(H):
        for u in range(W):
            s = diag[v, u] * x[v, u]
            if u > 0:
                s += er[v, u - 1] * x[v, u - 1]
            if u + 1 < W:
                s += er[v, u] * x[v, u + 1]
            if v > 0:
                s += ed[v - 1, u] * x[v - 1, u]
            if v + 1 < H:
                s += ed[v, u] * x[v + 1, u]
            y[v, u] = s


@_njit
def grid_direction_matvec(diag, er, ed, inv_d, r, p, beta, Sp):  # pragma: no cover - compiled
    """One pass: p = inv_d r + beta p (the new CG direction; inv_d = 0 at the missing pixels keeps p = 0 there),
    then Sp = A_OO p at the observed pixels (0 at the missing ones), p updated one row ahead of the rows that
    read it. Returns p . Sp. The stencil's row sum is written out here as in grid_matvec on purpose: the same sum
    as a shared numba function (inline="always") made both kernels 6-10x slower at 640x480."""
    H, W = diag.shape
    acc = 0.0
    for u in range(W):
        p[0, u] = inv_d[0, u] * r[0, u] + beta * p[0, u]
    for v in range(H):
        if v + 1 < H:
            for u in range(W):
                p[v + 1, u] = inv_d[v + 1, u] * r[v + 1, u] + beta * p[v + 1, u]
        for u in range(W):
            if inv_d[v, u] == 0.0:
                Sp[v, u] = 0.0
                continue
            s = diag[v, u] * p[v, u]
            if u > 0:
                s += er[v, u - 1] * p[v, u - 1]
            if u + 1 < W:
                s += er[v, u] * p[v, u + 1]
            if v > 0:
                s += ed[v - 1, u] * p[v - 1, u]
            if v + 1 < H:
                s += ed[v, u] * p[v + 1, u]
            Sp[v, u] = s
            acc += s * p[v, u]
    return acc


@_njit
def grid_cg_step(alpha, x, r, p, Sp, inv_d):  # pragma: no cover - compiled
    """x += alpha p, r -= alpha Sp in one pass (all (H, W)); returns (r . z, ||r||, max |z|) for z = inv_d r,
    which is not stored (grid_direction_matvec recomputes it)."""
    xf = x.reshape(-1)
    rf = r.reshape(-1)
    pf = p.reshape(-1)
    sf = Sp.reshape(-1)
    df = inv_d.reshape(-1)
    rz = 0.0
    rr = 0.0
    zmax = 0.0
    for i in range(xf.size):
        xf[i] += alpha * pf[i]
        ri = rf[i] - alpha * sf[i]
        rf[i] = ri
        zi = df[i] * ri
        rz += ri * zi
        rr += ri * ri
        if abs(zi) > zmax:
            zmax = abs(zi)
    return rz, np.sqrt(rr), zmax


@_njit
def hole_gather(nb_idx, nb_val, x, out):  # pragma: no cover - compiled
    """out = A_HO x: each missing pixel's sum over its observed neighbours (x (H, W), out (nh,))."""
    xf = x.reshape(-1)
    for j in range(nb_idx.shape[0]):
        s = 0.0
        for m in range(4):
            q = nb_idx[j, m]
            if q < 0:
                break
            s += nb_val[j, m] * xf[q]
        out[j] = s


@_njit
def hole_scatter(nb_idx, nb_val, w, y):  # pragma: no cover - compiled
    """y -= A_OH w: each missing pixel's value w (nh,) times its entries, taken from its observed neighbours
    in y (H, W)."""
    yf = y.reshape(-1)
    for j in range(nb_idx.shape[0]):
        for m in range(4):
            q = nb_idx[j, m]
            if q < 0:
                break
            yf[q] -= nb_val[j, m] * w[j]


@_njit
def grid_cg_start(diag, hole, b, Ax, r, inv_d):  # pragma: no cover - compiled
    """The grid CG's start in one pass: inv_d = 1 / diag at the observed pixels (0 at the missing ones), r = b - Ax
    there (0 at the missing ones). Returns (ok, r . z, max |z|, ||r||, ||b_O||) for z = inv_d r; ok = False (and
    zeros) as soon as an observed pixel's diagonal is not positive."""
    H, W = diag.shape
    rz = 0.0
    zmax = 0.0
    rr = 0.0
    bb = 0.0
    for v in range(H):
        for u in range(W):
            if hole[v, u]:
                inv_d[v, u] = 0.0
                r[v, u] = 0.0
                continue
            d = diag[v, u]
            if not d > 0.0:
                return False, 0.0, 0.0, 0.0, 0.0
            di = 1.0 / d
            inv_d[v, u] = di
            ri = b[v, u] - Ax[v, u]
            r[v, u] = ri
            zi = di * ri
            rz += ri * zi
            rr += ri * ri
            bb += b[v, u] * b[v, u]
            if abs(zi) > zmax:
                zmax = abs(zi)
    return True, rz, zmax, np.sqrt(rr), np.sqrt(bb)
