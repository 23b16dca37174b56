"""The forms users already have, converted at the edge of complete() / Completer (torch and Open3D are never
imported here: objects are recognised by their type's module and attributes).

- intrinsics: Intrinsics, (fx, fy, cx, cy), a 3x3 K (numpy or torch), a mapping,
  ``open3d.camera.PinholeCameraIntrinsic`` (its width and height are kept), or a camera preset's name
  (``depthfill.io.CAMERA_PRESETS``: "kinect-v1", "tum", "primesense", ...; the CLI's ``--camera``).
- color: (H, W, 3) uint8 RGB; a torch tensor (3, H, W) or (B, 3, H, W) float in [0, 1] (kornia's convention).
- depth: (H, W) float metres; an integer array (uint16 sensor units) with ``depth_scale`` units per metre
  (Open3D's meaning); a torch tensor (H, W), (1, H, W), (B, H, W) or (B, 1, H, W) float metres.
- ``open3d.geometry.RGBDImage`` in place of color (its color must be RGB: create it with
  ``convert_rgb_to_intensity=False``; its depth is metres as Open3D stores it, or sensor units with depth_scale).
"""
from __future__ import annotations

import math

import numpy as np

from ._checks import INVALID_DEPTH, as_array
from .errors import InputError
from .types import Intrinsics, as_intrinsics


#: How far outside [0, 1] a float color tensor may stray (rounding in the user's own processing; clipped).
COLOR_TOLERANCE = 1e-3


def is_tensor(x) -> bool:
    """True for a torch.Tensor (checked without importing torch)."""
    return type(x).__module__.startswith("torch") and hasattr(x, "detach") and hasattr(x, "dim")


def is_rgbd_image(x) -> bool:
    """True for an open3d.geometry.RGBDImage."""
    return type(x).__name__ == "RGBDImage" and hasattr(x, "color") and hasattr(x, "depth")


def _numpy(x) -> np.ndarray:
    return as_array(x)


def to_intrinsics(value, *, name: str = "intrinsics", presets=None) -> Intrinsics:
    """Any supported intrinsics form as Intrinsics (see the module docstring); a string is looked up in
    ``presets`` (name -> Intrinsics: the caller's camera presets, as this bottom layer reads no files)."""
    if isinstance(value, Intrinsics):
        return value
    if hasattr(value, "intrinsic_matrix") and hasattr(value, "width") and hasattr(value, "height"):
        K = np.asarray(value.intrinsic_matrix, dtype=np.float64)  # Open3D PinholeCameraIntrinsic
        return Intrinsics.from_matrix(K, int(value.width), int(value.height))
    if isinstance(value, str):
        presets = presets or {}
        if value in presets:
            return presets[value]
        raise InputError(f"{name}: {value!r} is not a camera preset ({', '.join(sorted(presets))}); "
                         "otherwise give Intrinsics, a 3x3 camera matrix or (fx, fy, cx, cy) numbers")
    if is_tensor(value):
        value = _numpy(value)
    return as_intrinsics(value, name=name)


def color_from_tensor(color) -> np.ndarray:
    """A (3, H, W) or (B, 3, H, W) float tensor in [0, 1] as (H, W, 3) or (B, H, W, 3) uint8 RGB."""
    arr = _numpy(color)
    if arr.ndim not in (3, 4) or arr.shape[-3] != 3:
        raise InputError("a color tensor must be (3, H, W) or (B, 3, H, W) RGB in [0, 1], got shape "
                         f"{tuple(arr.shape)}")
    if not np.issubdtype(arr.dtype, np.floating):
        if arr.dtype == np.uint8:
            return np.ascontiguousarray(np.moveaxis(arr, -3, -1))
        raise InputError(f"a color tensor must be float in [0, 1] (or uint8), got dtype {arr.dtype}")
    if arr.size:
        lo, hi = float(arr.min()), float(arr.max())  # NaN when any value is
        if not (math.isfinite(lo) and math.isfinite(hi)):
            raise InputError(f"a color tensor has {int((~np.isfinite(arr)).sum())} non-finite values (NaN/inf)")
        if lo < -COLOR_TOLERANCE or hi > 1 + COLOR_TOLERANCE:
            hint = ": 0-255 values? divide the tensor by 255" if 1 < hi <= 255 and lo >= 0 else ""
            raise InputError(f"a float color tensor must lie in [0, 1] (kornia's convention), got values in "
                             f"[{lo:g}, {hi:g}]{hint}")
    arr = np.clip(np.rint(np.moveaxis(arr.astype(np.float32), -3, -1) * 255.0), 0, 255)
    return np.ascontiguousarray(arr.astype(np.uint8))


def depth_to_metres(depth, depth_scale: float | None, *, name: str = "raw_depth") -> np.ndarray:
    """Depth as float32 metres: integer arrays are divided by ``depth_scale`` (units per metre, e.g. 1000
    for millimetres), and an unsigned array's largest value (65535 in uint16: the "no depth" of Kinect-era
    sensors and 7-Scenes, as the file readers take it) is missing (0); 8-bit arrays are refused (255 levels
    are not a depth map: a color or mask image given as depth). Float arrays are metres already
    (``depth_scale`` must then be None or 1). Tensors (H, W), (1, H, W), (B, H, W), (B, 1, H, W) become
    numpy (channel axis dropped). Values are not checked here (the solve's entry check does)."""
    tensor = is_tensor(depth)
    arr = _numpy(depth)
    if tensor and arr.ndim == 4:
        if arr.shape[1] != 1:
            raise InputError(f"a batched depth tensor must be (B, 1, H, W) or (B, H, W), got {tuple(arr.shape)}")
        arr = arr[:, 0]
    elif tensor and arr.ndim == 3 and arr.shape[0] == 1:
        arr = arr[0]
    if not (np.issubdtype(arr.dtype, np.integer) or np.issubdtype(arr.dtype, np.floating)):
        raise InputError(f"{name} must hold numbers (float metres, or integer units with depth_scale), got dtype "
                         f"{arr.dtype}")  # (before a batch's network runs on it)
    if np.issubdtype(arr.dtype, np.integer) and arr.dtype.itemsize == 1:
        raise InputError(f"{name} is 8-bit ({arr.dtype}): 255 levels are not a depth map (a color or mask image "
                         "given as depth?); give uint16 sensor units with depth_scale, or float metres")
    if depth_scale is not None:
        if isinstance(depth_scale, (bool, np.bool_)) or not isinstance(depth_scale, (int, float, np.number)) \
                or not (np.isfinite(depth_scale) and depth_scale > 0):
            raise InputError(f"depth_scale must be a positive number of units per metre, got {depth_scale!r}")
        if np.issubdtype(arr.dtype, np.integer):
            metres = arr.astype(np.float32) / np.float32(depth_scale)
            missing = arr == INVALID_DEPTH  # the sensors' "no depth", in any integer dtype, as in files
            if np.issubdtype(arr.dtype, np.unsignedinteger):
                missing |= arr == np.iinfo(arr.dtype).max
            metres[missing] = 0
            return metres
        if depth_scale != 1:
            raise InputError(f"{name} is float ({arr.dtype}), taken as metres; depth_scale={depth_scale} applies "
                             "only to integer sensor units (e.g. uint16 millimetres)")
    elif np.issubdtype(arr.dtype, np.integer):
        raise InputError(f"{name} has integer dtype {arr.dtype}: give depth_scale= (units per metre, e.g. 1000 "
                         "for millimetres, 5000 for TUM) or pass float metres")
    return arr


def split_rgbd(rgbd) -> tuple[np.ndarray, np.ndarray]:
    """(color (H, W, 3) uint8, depth array) of an open3d.geometry.RGBDImage."""
    color = np.asarray(rgbd.color)
    depth = np.asarray(rgbd.depth)
    if color.ndim == 3 and color.shape[2] == 4:
        color = color[..., :3]
    if color.ndim != 3 or color.shape[2] != 3:
        raise InputError(f"the RGBDImage's color is {color.shape} (intensity, not RGB): create it with "
                         "convert_rgb_to_intensity=False")
    if color.dtype != np.uint8:
        color = np.clip(np.rint(color.astype(np.float32) * (255.0 if color.max() <= 1.0 else 1.0)), 0, 255)
        color = color.astype(np.uint8)
    if depth.ndim == 3 and depth.shape[2] == 1:
        depth = depth[..., 0]
    return np.ascontiguousarray(color), np.ascontiguousarray(depth)
