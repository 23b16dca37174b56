"""The "Bilateral" baseline: the NYU Depth v2 toolbox's fill_depth_colorization.m (Levin et al. 2004's
colorization by optimisation, applied to depth)."""
from __future__ import annotations

import math
import warnings

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from ..errors import InputError
from ._common import check_inputs, gray01, positive

_OFFSETS = [(dv, du) for dv in (-1, 0, 1) for du in (-1, 0, 1) if (dv, du) != (0, 0)]


def colorization_weights(gray: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Affinities of fill_depth_colorization's 3x3 windows.

    Args:
        gray: (H, W) float64 luminance in [0, 1].

    Returns:
        (w, inside): (8, H, W) normalised weights toward the neighbour at ``_OFFSETS[k]`` (0 outside the image)
        and the (8, H, W) bool mask of neighbours inside the image. Per pixel, with g_c its grey value and
        g_n its neighbours', ``csig = max(0.6 var(g_c, g_n...), min_n (g_n - g_c)^2 / ln(100), 2e-6)``
        (var over the window including the centre, population variance),
        ``w_n = exp(-(g_n - g_c)^2 / csig) / sum_n exp(...)``.
    """
    H, W = gray.shape
    pad = np.pad(gray, 1)
    inside_pad = np.pad(np.ones((H, W), bool), 1)
    gn = np.stack([pad[1 + dv:1 + dv + H, 1 + du:1 + du + W] for dv, du in _OFFSETS])
    inside = np.stack([inside_pad[1 + dv:1 + dv + H, 1 + du:1 + du + W] for dv, du in _OFFSETS])
    count = inside.sum(axis=0) + 1.0
    mean = (np.where(inside, gn, 0.0).sum(axis=0) + gray) / count
    var = (np.where(inside, (gn - mean) ** 2, 0.0).sum(axis=0) + (gray - mean) ** 2) / count
    diff2 = np.where(inside, (gn - gray) ** 2, np.inf)
    mgv = diff2.min(axis=0)
    csig = np.maximum(np.maximum(0.6 * var, mgv / -math.log(0.01)), 2e-6)
    w = np.where(inside, np.exp(-np.where(inside, (gn - gray) ** 2, 0.0) / csig), 0.0)
    w /= w.sum(axis=0)
    return w, inside


def fill_bilateral(color, raw_depth, intrinsics=None, *, alpha: float = 1.0,
                   keep_observed: bool = False) -> np.ndarray:
    """Fill holes with the NYU toolbox's colorization fill (the paper's "Bilateral" baseline).

    Args:
        color: (H, W, 3) uint8 RGB, registered with the depth.
        raw_depth: (H, W) float metres, 0 = missing; at least one observed pixel.
        intrinsics: ignored.
        alpha: data-term weight of the observed pixels (the original's ``alpha``, default 1).
        keep_observed: put the observed depths back into the output (the original does not: its observed
            pixels come out slightly smoothed; some Python ports do).

    Returns:
        (H, W) float32 metres at every pixel.

    Notes:
        Solves ``(I - A_w + alpha * diag(known)) x = alpha * known * D0`` at full resolution, where row p of
        A_w holds the 3x3-window affinities of :func:`colorization_weights` (grey = Matlab rgb2gray of the
        color in [0, 1]). The matrix is not symmetric; like Matlab's backslash we use a sparse LU
        (scipy's spsolve, SuperLU with COLAMD), about 1 s per 320x240 frame on one core. The original also
        divides depth by its maximum before the solve and multiplies back after; the system is linear, so
        that changes nothing but rounding and is omitted. Unknowns are all pixels, row-major (the original:
        column-major; the solution is the same). A constant depth is reproduced exactly (rows of
        I - A_w sum to 0).
    """
    positive("alpha", alpha)
    c, d = check_inputs(color, raw_depth, needs_color=True)
    H, W = d.shape
    n = H * W
    w, inside = colorization_weights(gray01(c))
    idx = np.arange(n).reshape(H, W)
    rows, cols, vals = [idx.ravel()], [idx.ravel()], [np.ones(n)]
    for k, (dv, du) in enumerate(_OFFSETS):
        m = inside[k]
        rows.append(idx[m])
        cols.append(np.roll(np.roll(idx, -dv, axis=0), -du, axis=1)[m])
        vals.append(-w[k][m])
    known = (d > 0).ravel()
    A = sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n))
    A = (A + sp.diags(alpha * known.astype(np.float64))).tocsc()
    b = alpha * known * d.ravel()
    with warnings.catch_warnings():
        warnings.simplefilter("error", spla.MatrixRankWarning)
        try:
            x = spla.spsolve(A, b)
        except spla.MatrixRankWarning as exc:  # pragma: no cover - a known pixel in every component suffices
            raise InputError(f"colorization fill: singular system ({exc})") from None
    out = x.reshape(H, W)
    if keep_observed:
        out = np.where(d > 0, d, out)
    return out.astype(np.float32)
