"""Free targets from the observed raw depth: its normals and its occluding jumps, at the network's size (numpy
and OpenCV only). Scene adaptation trains on them; the "color+rawnormals" network reads the normals as input.

Arrays: depth (H, W) float32 metres, 0 = missing; normals (H, W, 3) float32 unit vectors, OpenCV camera frame
(x right, y down, z forward), 0 = no target.
"""
from __future__ import annotations

import dataclasses

import cv2
import numpy as np

from ..errors import InputError
from ..geometry import depth_jump_mask, normals_from_depth, resize_with_intrinsics
from ..types import as_intrinsics


@dataclasses.dataclass(frozen=True)
class RawTargets:
    """Self-supervision targets of one frame at the network's working size.

    Attributes:
        normals: (h, w, 3) float32 unit normals of the (median-filtered) raw depth; 0 where ``normal_mask`` is
            False.
        normal_mask: (h, w) bool: observed pixels at least ``hole_margin_px`` from a hole or a depth jump.
        edges: (h, w) bool: pixels on either side of a raw depth jump (occlusion candidates).
        edge_mask: (h, w) bool: pixels whose boundary label is trusted (edges, and observed pixels at least
            ``hole_margin_px`` from holes and jumps, labelled "none").
    """

    normals: np.ndarray
    normal_mask: np.ndarray
    edges: np.ndarray
    edge_mask: np.ndarray


def raw_depth_targets(raw_depth, intrinsics, size_hw: tuple[int, int], *, median_px: int = 5,
                      hole_margin_px: int = 3, rel_jump: float = 0.05) -> RawTargets:
    """Normal and edge targets from the observed raw depth, at the network's size ``size_hw`` = (h, w).

    Args:
        raw_depth: (H, W) float32 metres, 0 = missing.
        intrinsics: Intrinsics or (fx, fy, cx, cy) of the (H, W) depth.
        size_hw: (h, w) of the network's working resolution (depth resized nearest, intrinsics scaled).
        median_px: median filter (3 or 5) applied to the depth before differentiating (Kinect noise).
        hole_margin_px: pixels closer than this to a hole or a depth jump get no normal target (the filter and
            the differences mix surfaces there).
        rel_jump: a jump is a relative depth change above this between 4-neighbours.
    """
    if median_px not in (1, 3, 5):
        raise InputError(f"median_px must be 1, 3 or 5, got {median_px}")
    d = np.asarray(raw_depth, np.float32)
    K = as_intrinsics(intrinsics).with_size(d.shape[1], d.shape[0])
    h, w = size_hw
    d, K = resize_with_intrinsics(d, K, (w, h), interpolation="nearest")
    d = np.ascontiguousarray(d, dtype=np.float32)
    valid = d > 0
    smooth = cv2.medianBlur(d, median_px) if median_px > 1 else d
    smooth = np.where(valid, smooth, 0).astype(np.float32)
    normals = normals_from_depth(smooth, K, max_depth_jump=rel_jump)
    edges = depth_jump_mask(d, rel_jump=rel_jump)
    k = 2 * hole_margin_px + 1
    bad = cv2.dilate((~valid | edges).astype(np.uint8), np.ones((k, k), np.uint8)) > 0
    normal_mask = valid & ~bad & (np.abs(normals).sum(-1) > 0)
    normals = np.where(normal_mask[..., None], normals, 0).astype(np.float32)
    edge_mask = edges | (valid & ~bad)
    return RawTargets(normals=normals, normal_mask=normal_mask, edges=edges, edge_mask=edge_mask)
