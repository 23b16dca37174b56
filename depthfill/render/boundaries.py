"""Ground-truth boundary labels from a (rendered) depth map and its normals. Numpy only.

Labels: 0 none, 1 occlusion (a depth discontinuity between 4-neighbours), 2 crease (a normal discontinuity
between 4-neighbours without a depth jump). The paper's release has no code for this; the definitions are
the paper's words (see ../shared/design/PAPER.md).
"""
from __future__ import annotations

import numpy as np

from .._checks import as_depth, as_normals
from ..geometry import pixel_rays

NONE, OCCLUSION, CREASE = 0, 1, 2


def _plane_prediction(P: np.ndarray, n: np.ndarray, ray: np.ndarray) -> np.ndarray:
    """Depth at which ``ray`` meets the plane through P with normal n (inf where parallel or no normal)."""
    num = np.einsum("...i,...i->...", n, P)
    den = np.einsum("...i,...i->...", n, ray)
    with np.errstate(divide="ignore", invalid="ignore"):
        d = num / den
    ok = np.abs(den) > 1e-3  # also false where there is no normal
    return np.where(ok & (d > 0), d, np.inf)


def boundary_labels(depth, normals, intrinsics, *, jump_rel: float = 0.03, jump_abs: float = 0.01,
                    crease_deg: float = 30.0) -> np.ndarray:
    """Label occlusion and crease boundaries of a depth map.

    Args:
        depth: (H, W) float metres, 0 = missing.
        normals: (H, W, 3) unit normals in the OpenCV camera frame (0 = missing), e.g. rendered with the depth.
        intrinsics: Intrinsics or (fx, fy, cx, cy) of the depth map.
        jump_rel, jump_abs: two neighbours p, q are across a depth discontinuity when
            ``|d_p - d_q| > jump_abs + jump_rel * min(d_p, d_q)`` and neither pixel's tangent plane predicts the
            other's depth within that tolerance (so grazing planes are not occlusions).
        crease_deg: angle in degrees between neighbouring normals above which (without a depth jump) both
            pixels are labelled crease.

    Returns:
        (H, W) uint8: 0 none, 1 occlusion, 2 crease. Both pixels of a discontinuous pair are labelled; occlusion
        wins over crease. Pixels with depth 0 are 0, and a pixel next to a missing one is not labelled.

    Notes:
        Pairs are the horizontal (u, u+1) and vertical (v, v+1) neighbours.
    """
    d = as_depth(depth).astype(np.float32)
    H, W = d.shape
    n = as_normals(normals, (H, W)).astype(np.float32)
    rays = pixel_rays(H, W, intrinsics).astype(np.float32)
    P = rays * d[..., None]
    valid = d > 0
    labels = np.zeros((H, W), np.uint8)
    occ = np.zeros((H, W), bool)
    cre = np.zeros((H, W), bool)
    cos_t = np.cos(np.radians(crease_deg))
    hasn = np.einsum("...i,...i->...", n, n) > 0.25
    for axis in (0, 1):
        a = (slice(None, -1), slice(None)) if axis == 0 else (slice(None), slice(None, -1))
        b = (slice(1, None), slice(None)) if axis == 0 else (slice(None), slice(1, None))
        da, db = d[a], d[b]
        both = valid[a] & valid[b]
        tol = jump_abs + jump_rel * np.minimum(da, db)
        big = np.abs(da - db) > tol
        pred_b = _plane_prediction(P[a], n[a], rays[b])  # a's plane seen along b's ray
        pred_a = _plane_prediction(P[b], n[b], rays[a])
        explained = (np.abs(pred_b - db) <= tol) | (np.abs(pred_a - da) <= tol)
        jump = both & big & ~explained
        cos = np.einsum("...i,...i->...", n[a], n[b])
        has_n = hasn[a] & hasn[b]
        crease = both & ~jump & has_n & (cos < cos_t)
        occ[a] |= jump
        occ[b] |= jump
        cre[a] |= crease
        cre[b] |= crease
    labels[cre] = CREASE
    labels[occ] = OCCLUSION
    labels[~valid] = NONE
    return labels
