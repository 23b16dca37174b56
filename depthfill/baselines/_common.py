"""Entry checks shared by the baselines: one contract for all of them."""
from __future__ import annotations

import numpy as np

from .._checks import as_depth, float_color_error
from ..errors import InputError


def check_inputs(color, raw_depth, *, needs_color: bool) -> tuple[np.ndarray | None, np.ndarray]:
    """Check (color, raw_depth) of a baseline; return (uint8 RGB or None, float64 depth).

    color: (H, W, 3) uint8 RGB matching the depth (may be None when the method does not use it).
    raw_depth: (H, W) float metres, 0 = missing; at least one observed pixel.
    """
    d = as_depth(raw_depth, name="raw_depth")
    if d.shape[0] < 2 or d.shape[1] < 2:  # (one pixel has no neighbour to weigh: 0/0 in the colorization fill)
        raise InputError(f"raw_depth must be at least 2x2 pixels, got {d.shape[1]}x{d.shape[0]}")
    if not np.any(d > 0):
        raise InputError("raw_depth has no observed pixel (all zeros): there is nothing to fill from")
    if color is None:
        if needs_color:
            raise InputError("color is required by this baseline: pass the (H, W, 3) uint8 RGB image")
        return None, d
    c = np.asarray(color)
    if c.ndim != 3 or c.shape[2] != 3:
        raise InputError(f"color must be (H, W, 3) uint8 RGB, got shape {c.shape}")
    if c.dtype != np.uint8:
        raise float_color_error(c.dtype)
    if c.shape[:2] != d.shape:
        raise InputError(f"color is {c.shape[1]}x{c.shape[0]} but raw_depth is {d.shape[1]}x{d.shape[0]}: "
                         "shape mismatch; resize with depthfill.geometry.resize_with_intrinsics")
    return c, d


def gray01(color: np.ndarray) -> np.ndarray:
    """(H, W) float64 luminance in [0, 1] with Matlab rgb2gray's weights (ITU-R BT.601)."""
    c = color.astype(np.float64) / 255.0
    return c @ np.array([0.298936021293775, 0.587043074451121, 0.114020904255103])


def positive(name: str, value, *, allow_zero: bool = False) -> float:
    v = float(value)
    if not np.isfinite(v) or v < 0 or (v == 0 and not allow_zero):
        raise InputError(f"{name} must be {'>= 0' if allow_zero else '> 0'}, got {value!r}")
    return v
