"""Surface normals from depth, and normal comparisons.

Normals are (H, W, 3) float32 unit vectors in the OpenCV camera frame, oriented toward the camera
(n . ray < 0), zero where undefined.
"""
from __future__ import annotations

import numpy as np

from .._checks import as_depth
from .camera import pixel_rays


def normals_from_depth(depth, intrinsics, *, max_depth_jump: float = 0.05) -> np.ndarray:
    """Normals of the surface seen in a depth map, by central differences of back-projected points.

    Args:
        depth: (H, W) metres, 0 = missing.
        intrinsics: Intrinsics or (fx, fy, cx, cy).
        max_depth_jump: relative depth change between neighbours (|dz| / z) above which a difference is
            not used (it crosses an occlusion). One-sided differences are used where the central one is
            missing or crosses a jump.

    Returns:
        (H, W, 3) float32 unit normals facing the camera; 0 where depth is missing or no tangent exists.
    """
    d = as_depth(depth)
    H, W = d.shape
    P = pixel_rays(H, W, intrinsics) * d[..., None]
    valid = d > 0

    def tangent(axis: int) -> np.ndarray:
        # forward and backward differences along ``axis``; prefer the central one.
        fwd = np.zeros_like(P)
        bwd = np.zeros_like(P)
        okf = np.zeros((H, W), bool)
        okb = np.zeros((H, W), bool)
        sl_a = [slice(None)] * 2
        sl_b = [slice(None)] * 2
        sl_a[axis] = slice(1, None)
        sl_b[axis] = slice(None, -1)
        sa, sb = tuple(sl_a), tuple(sl_b)
        diff = P[sa] - P[sb]
        ok = valid[sa] & valid[sb]
        dz = np.abs(d[sa] - d[sb])
        ok &= dz <= max_depth_jump * np.maximum(np.minimum(d[sa], d[sb]), 1e-9)
        fwd[sb] = diff
        okf[sb] = ok
        bwd[sa] = diff
        okb[sa] = ok
        t = np.where((okf & okb)[..., None], fwd + bwd, np.where(okf[..., None], fwd, bwd))
        return t, okf | okb

    tu, oku = tangent(1)
    tv, okv = tangent(0)
    n = np.cross(tu, tv)
    norm = np.linalg.norm(n, axis=-1, keepdims=True)
    ok = oku & okv & valid & (norm[..., 0] > 0)
    n = np.where(ok[..., None], n / np.maximum(norm, 1e-30), 0.0)
    # orient toward the camera: n . P < 0
    flip = np.sum(n * P, axis=-1) > 0
    n[flip] *= -1
    return n.astype(np.float32)


def depth_jump_mask(depth, *, rel_jump: float = 0.05, abs_jump: float = 0.0) -> np.ndarray:
    """(H, W) bool: pixels on either side of a depth discontinuity between 4-neighbours.

    A jump is |d(p) - d(q)| > rel_jump * min(d(p), d(q)) + abs_jump between two valid (> 0) neighbours.

    Args:
        depth: (H, W) float metres, 0 = missing.
        rel_jump: relative threshold; abs_jump: absolute threshold, metres, added to it.
    """
    d = np.asarray(depth)
    e = np.zeros(d.shape, bool)
    for sa, sb in ((np.s_[:-1, :], np.s_[1:, :]), (np.s_[:, :-1], np.s_[:, 1:])):
        da, db = d[sa], d[sb]
        j = (np.abs(da - db) > rel_jump * np.minimum(da, db) + abs_jump) & (da > 0) & (db > 0)
        e[sa] |= j
        e[sb] |= j
    return e


def angular_error_deg(pred: np.ndarray, target: np.ndarray) -> np.ndarray:
    """Per-pixel angle in degrees between (..., 3) normal fields (NaN where either is zero)."""
    a = np.asarray(pred, dtype=np.float64)
    b = np.asarray(target, dtype=np.float64)
    na = np.linalg.norm(a, axis=-1)
    nb = np.linalg.norm(b, axis=-1)
    cos = np.sum(a * b, axis=-1) / np.maximum(na * nb, 1e-30)
    ang = np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))
    return np.where((na > 0) & (nb > 0), ang, np.nan)
