"""Augmentations of a sample dict that keep the intrinsics right (all changes go through depthfill.geometry).

A sample is the dict of :func:`depthfill.data.format.read_sample` (color (H, W, 3) uint8, depth_raw and depth
(H, W) metres, normals (H, W, 3) OpenCV frame, boundary (H, W) uint8, observed / unobserved (H, W) bool);
every function takes and returns ``(sample, intrinsics)``.
"""
from __future__ import annotations

import numpy as np

from ..errors import InputError
from ..geometry import crop_with_intrinsics, flip_with_intrinsics, resize_with_intrinsics
from ..types import Intrinsics, as_intrinsics

#: How each key is resampled: color bilinear/area, everything else nearest (depth with holes, labels, masks).
_NEAREST = ("depth_raw", "depth", "normals", "boundary", "observed", "unobserved")


def _size(sample: dict) -> tuple[int, int]:
    h, w = sample["depth"].shape
    return w, h


def hflip(sample: dict, intrinsics) -> tuple[dict, Intrinsics]:
    """Mirror left-right: column u -> W - 1 - u, cx -> W - 1 - cx, and the normals' x component is negated."""
    out = {}
    K = as_intrinsics(intrinsics)
    newK = K
    for k, v in sample.items():
        if isinstance(v, np.ndarray) and v.ndim >= 2:
            out[k], newK = flip_with_intrinsics(v, K)
        else:
            out[k] = v
    if "normals" in out:
        out["normals"] = out["normals"].copy()
        out["normals"][..., 0] *= -1
        out["normals"][out["normals"] == 0] = 0.0  # no negative zeros: invalid stays all-zero
    return out, newK


def crop(sample: dict, intrinsics, box: tuple[int, int, int, int]) -> tuple[dict, Intrinsics]:
    """Crop ``box`` = (left, top, width, height); the principal point moves by (-left, -top)."""
    out = {}
    K = as_intrinsics(intrinsics)
    newK = K
    for k, v in sample.items():
        if isinstance(v, np.ndarray) and v.ndim >= 2:
            out[k], newK = crop_with_intrinsics(v, K, box)
        else:
            out[k] = v
    return out, newK


def random_crop(sample: dict, intrinsics, size: tuple[int, int], rng: np.random.Generator) -> tuple[dict, Intrinsics]:
    """A random crop of ``size`` = (width, height) pixels."""
    W, H = _size(sample)
    w, h = int(size[0]), int(size[1])
    if w > W or h > H:
        raise InputError(f"crop {w}x{h} is larger than the {W}x{H} sample")
    x0 = int(rng.integers(0, W - w + 1))
    y0 = int(rng.integers(0, H - h + 1))
    return crop(sample, intrinsics, (x0, y0, w, h))


def resize(sample: dict, intrinsics, size: tuple[int, int]) -> tuple[dict, Intrinsics]:
    """Resize to ``size`` = (width, height): color by area (shrinking) or bilinear, all else nearest.

    Normals resampled by nearest stay unit vectors of the same frame (a resize does not rotate the camera)."""
    K = as_intrinsics(intrinsics).with_size(*_size(sample))
    if tuple(int(s) for s in size) == _size(sample):
        return dict(sample), K
    out = {}
    newK = K
    for k, v in sample.items():
        if isinstance(v, np.ndarray) and v.ndim >= 2:
            if k == "color":
                interp = "area" if size[0] < v.shape[1] else "bilinear"
            else:
                interp = "nearest"
            out[k], newK = resize_with_intrinsics(v, K, size, interpolation=interp)
        else:
            out[k] = v
    return out, newK


def color_jitter(color: np.ndarray, rng: np.random.Generator, *, brightness: float = 0.2, contrast: float = 0.2,
                 saturation: float = 0.2) -> np.ndarray:
    """(H, W, 3) uint8 RGB with random brightness / contrast / saturation factors in [1 - x, 1 + x]."""
    c = np.asarray(color, np.float32) / 255.0
    b = rng.uniform(1 - brightness, 1 + brightness)
    k = rng.uniform(1 - contrast, 1 + contrast)
    s = rng.uniform(1 - saturation, 1 + saturation)
    grey = c.mean(axis=2, keepdims=True)
    c = grey + (c - grey) * s
    c = (c - c.mean()) * k + c.mean()
    c = c * b
    return (np.clip(c, 0, 1) * 255 + 0.5).astype(np.uint8)
