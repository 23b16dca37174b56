"""The samples bundled with the package (depthfill/assets/samples), and readers for them."""
from __future__ import annotations

from pathlib import Path

import numpy as np

SAMPLES = Path(__file__).resolve().parent / "assets" / "samples"


def load_d2d_reference(folder=None) -> dict:
    """The depth2depth reference frame (ClearGrasp's sample): its inputs and the original binary's output.

    Args:
        folder: a folder with input-depth.png, expected-output-depth.png, normals.h5 and occlusion-weight.png
            (default: the bundled copy; ../shared/data/depth2depth-reference has the same files).

    Returns:
        dict with raw, expected ((H, W) float32 metres), normals ((H, W, 3) OpenCV frame), weight ((H, W) in
        [0, 1]) and intrinsics (the original's -fx 185 -fy 185 -cx 128 -cy 72; depth2depth counts cy from the
        bottom row, so OpenCV cy = H - 1 - 72).
    """
    from .io import read_depth, read_normals_h5, read_occlusion_weight
    from .types import Intrinsics

    src = Path(folder) if folder is not None else SAMPLES / "d2d-reference"
    raw = read_depth(src / "input-depth.png", scale=4000)
    H, W = raw.shape
    return {"raw": raw, "expected": read_depth(src / "expected-output-depth.png", scale=4000),
            "normals": read_normals_h5(src / "normals.h5"),
            "weight": read_occlusion_weight(src / "occlusion-weight.png"),
            "intrinsics": Intrinsics(185.0, 185.0, 128.0, H - 1 - 72.0, W, H)}


def quantize_like_depth2depth(depth: np.ndarray, scale: float = 4000.0) -> np.ndarray:
    """What the original writes: floor(scale * depth) clamped to [0, 65535], back in metres (float64)."""
    return np.floor(np.clip(np.asarray(depth, dtype=np.float64) * scale, 0, 65535)) / scale
