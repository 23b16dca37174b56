"""Entry checks for public functions: one line per argument, messages that name the argument."""
from __future__ import annotations

import numpy as np

from .errors import InputError


def as_depth(depth, *, name: str = "depth", allow_negative: bool = False) -> np.ndarray:
    """Check a (H, W) depth map in metres (0 = missing); return it as float64.

    NaN is not accepted as 'missing': it raises, because it usually marks a unit or decoding bug.
    """
    arr = np.asarray(depth)
    if arr.ndim != 2:
        raise InputError(f"{name} must be a (H, W) array in metres, got shape {arr.shape}")
    if not np.issubdtype(arr.dtype, np.floating):
        if np.issubdtype(arr.dtype, np.integer) or arr.dtype == bool:
            raise InputError(f"{name} must be float metres, got dtype {arr.dtype}: convert raw sensor units "
                             "with depthfill.io.read_depth(..., scale=) or divide by the depth scale")
        raise InputError(f"{name} has unsupported dtype {arr.dtype}")
    arr = arr.astype(np.float64, copy=False)
    if not np.all(np.isfinite(arr)):
        bad = int((~np.isfinite(arr)).sum())
        raise InputError(f"{name} has {bad} non-finite values (NaN/inf); mark missing depth with 0")
    if not allow_negative and np.any(arr < 0):
        raise InputError(f"{name} has {int((arr < 0).sum())} negative values; depth is metres >= 0, 0 = missing")
    return arr


def as_normals(normals, shape: tuple[int, int], *, name: str = "normals") -> np.ndarray:
    """Check (H, W, 3) normals matching ``shape``; return float64. Zero vectors mean 'no normal'."""
    arr = np.asarray(normals)
    if arr.ndim != 3 or arr.shape[2] != 3:
        raise InputError(f"{name} must be (H, W, 3), got shape {arr.shape}")
    if arr.shape[:2] != tuple(shape):
        raise InputError(f"{name} are {arr.shape[1]}x{arr.shape[0]} but depth is {shape[1]}x{shape[0]}: "
                         "shape mismatch between depth and normals")
    arr = arr.astype(np.float64, copy=False)
    if not np.all(np.isfinite(arr)):
        raise InputError(f"{name} have {int((~np.isfinite(arr)).any(axis=2).sum())} pixels with NaN/inf")
    return arr


def as_weight(weight, shape: tuple[int, int], *, name: str = "occlusion_weight") -> np.ndarray:
    """Check a (H, W) weight in [0, 1] matching ``shape``; return float64."""
    arr = np.asarray(weight)
    if arr.ndim != 2:
        raise InputError(f"{name} must be (H, W), got shape {arr.shape}")
    if arr.shape != tuple(shape):
        raise InputError(f"{name} is {arr.shape[1]}x{arr.shape[0]} but depth is {shape[1]}x{shape[0]}")
    arr = arr.astype(np.float64, copy=False)
    if not np.all(np.isfinite(arr)):
        raise InputError(f"{name} has NaN/inf values")
    if arr.min() < 0 or arr.max() > 1:
        raise InputError(f"{name} must lie in [0, 1], got range [{arr.min():g}, {arr.max():g}]")
    return arr
