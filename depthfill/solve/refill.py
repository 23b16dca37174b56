"""The no-drift step after a solve: regions the occlusion boundaries cut off from every observed depth are
refilled harmonically and the depth is bounded; and the confidence map of a completion. Numpy / scipy / OpenCV
(no torch). Depth is (H, W) float metres, 0 = missing.
"""
from __future__ import annotations

import numpy as np

from . import _kernels


def underconstrained_regions(raw_depth: np.ndarray, normals: np.ndarray | None, weight: np.ndarray | None, *,
                             threshold: float = 0.05) -> np.ndarray:
    """(H, W) bool: missing pixels whose region is cut off from every observed pixel.

    Two 4-neighbours are tied when either has a camera-facing normal with occlusion weight > ``threshold``
    (a tangent residual links them). Components of tied pixels without an observed pixel are held only by
    the tiny smoothness term and can drift by metres.
    """
    import scipy.sparse as sp
    from scipy.sparse.csgraph import connected_components

    H, W = raw_depth.shape
    missing = raw_depth == 0
    if normals is None or not missing.any():
        return np.zeros((H, W), bool)
    strong = normals[..., 2] < 0
    if weight is not None:
        strong &= weight > threshold
    if _kernels.HAVE_NUMBA:  # a compiled flood fill from the observed pixels (5 -> 0.5 ms at 640x480)
        return missing & ~_kernels.tied_to_observed(np.ascontiguousarray(missing), np.ascontiguousarray(strong))
    # The graph of the missing pixels only, plus one node standing for every observed pixel: a path from a
    # missing pixel to observed depth enters it at its first observed pixel, so the components are the same
    # as on the whole grid, at the cost of the holes (7% of a Kinect frame) instead of every pixel.
    n = int(missing.sum())
    idx = np.full((H, W), -1, np.int64)
    idx[missing] = np.arange(n)
    obs = raw_depth > 0
    row_parts: list[np.ndarray] = []
    col_parts: list[np.ndarray] = []
    for a, b in (((slice(None), slice(None, -1)), (slice(None), slice(1, None))),
                 ((slice(None, -1), slice(None)), (slice(1, None), slice(None)))):
        tied = strong[a] | strong[b]
        ma, mb = missing[a], missing[b]
        for m, u, v in ((tied & ma & mb, idx[a], idx[b]), (tied & ma & obs[b], idx[a], None),
                        (tied & mb & obs[a], idx[b], None)):
            row_parts.append(u[m])
            col_parts.append(v[m] if v is not None else np.full(int(m.sum()), n))
    rows = np.concatenate(row_parts)
    cols = np.concatenate(col_parts)
    G = sp.coo_matrix((np.ones(rows.size, np.int8), (rows, cols)), shape=(n + 1, n + 1))
    _, label = connected_components(G, directed=False)
    out = np.zeros((H, W), bool)
    out[missing] = label[:n] != label[n]
    return out


def harmonic_fill(depth: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """Replace ``mask`` pixels of (H, W) ``depth`` by the harmonic (Laplace) interpolation of the depths around
    them: the smoothest surface that meets the unmasked neighbours. Cost grows with mask.sum() only."""
    import scipy.sparse as sp
    import scipy.sparse.linalg as spla

    H, W = depth.shape
    idx = -np.ones((H, W), np.int64)
    vs, us = np.nonzero(mask)
    n = vs.size
    if n == 0:
        return depth
    idx[vs, us] = np.arange(n)
    row_parts: list[np.ndarray] = []
    col_parts: list[np.ndarray] = []
    val_parts: list[np.ndarray] = []
    b = np.zeros(n)
    deg = np.zeros(n)
    for dv, du in ((0, 1), (0, -1), (1, 0), (-1, 0)):
        qv, qu = vs + dv, us + du
        inside = (qv >= 0) & (qv < H) & (qu >= 0) & (qu < W)
        p = np.flatnonzero(inside)
        q_idx = idx[qv[p], qu[p]]
        deg[p] += 1
        unknown = q_idx >= 0
        row_parts.append(p[unknown])
        col_parts.append(q_idx[unknown])
        val_parts.append(-np.ones(unknown.sum()))
        np.add.at(b, p[~unknown], depth[qv[p[~unknown]], qu[p[~unknown]]])
    rows = np.concatenate(row_parts + [np.arange(n)])
    cols = np.concatenate(col_parts + [np.arange(n)])
    vals = np.concatenate(val_parts + [deg])
    L = sp.csc_matrix((vals, (rows, cols)), shape=(n, n))
    out = depth.copy()
    from .backends import HAVE_CHOLMOD

    if HAVE_CHOLMOD:  # L is SPD (a Laplacian held at the mask's rim): a sparse Cholesky, 2.3x SuperLU's speed on
        # a 640x480 Kinect frame's ~2,400 underconstrained pixels (1.2 vs 2.8 ms), the same values to 1e-14
        from sksparse.cholmod import cholesky

        out[vs, us] = cholesky(L, ordering_method="amd", mode="simplicial")(b)
    else:
        out[vs, us] = spla.splu(L).solve(b)
    return out


#: The observed-range bound's margin: depths clamped to [min_obs (1 - m), max_obs (1 + m)] (complete()'s default).
BOUND_MARGIN = 0.5


def refill_and_bound(depth: np.ndarray, raw_depth: np.ndarray, normals: np.ndarray | None,
                     weight: np.ndarray | None, *, bound_margin: float | None = BOUND_MARGIN,
                     max_range: float | None = None) -> tuple[np.ndarray, np.ndarray, int]:
    """The no-drift step after a solve: regions cut off from all observed depth (see
    :func:`underconstrained_regions`) are refilled harmonically from the depth around them, then the whole
    map is clamped to [min_obs (1 - m), max_obs (1 + m)] (m = ``bound_margin``; None = no bound) and to
    ``max_range``.

    Args:
        depth: (H, W) float metres, the solve's output.
        raw_depth: (H, W) float metres, 0 = missing (what the solve was given).
        normals, weight: the (H, W, 3) normals and (H, W) occlusion weight the solve used (None allowed).

    Returns:
        (depth (H, W) float, underconstrained (H, W) bool, number of clamped pixels).
    """
    under = underconstrained_regions(raw_depth, normals, weight)
    if under.any():
        depth = harmonic_fill(depth, under)
    obs = raw_depth[raw_depth > 0]
    lo, hi = 0.0, np.inf
    if bound_margin is not None:
        lo = float(obs.min()) * max(0.0, 1.0 - bound_margin)
        hi = float(obs.max()) * (1.0 + bound_margin)
    if max_range is not None:
        hi = min(hi, max_range)
    n_clamped = int(np.count_nonzero((depth < lo) | (depth > hi)))
    return np.clip(depth, lo, hi), under, n_clamped


def confidence_map(raw_depth: np.ndarray, underconstrained: np.ndarray, *, scale_px: float | None = None
                   ) -> np.ndarray:
    """(H, W) float32: 1 on observed pixels, exp(-distance / scale) in holes, 0 where underconstrained.

    ``scale_px`` defaults to 5% of the image diagonal."""
    import cv2

    H, W = raw_depth.shape
    scale = scale_px or 0.05 * float(np.hypot(H, W))
    missing = (raw_depth == 0).astype(np.uint8)
    if missing.all():
        dist = np.full((H, W), np.inf, np.float32)
    else:
        dist = cv2.distanceTransform(missing, cv2.DIST_L2, 3)
    conf = np.exp(-dist / scale).astype(np.float32)
    conf[underconstrained] = 0
    return conf
