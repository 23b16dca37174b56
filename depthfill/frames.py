"""Camera-frame conventions: the one place that converts normals between frames.

depthfill works in the OpenCV camera frame: x right, y down, z forward (into the scene). Normals of visible
surfaces therefore have n_z < 0 (they face the camera).

Other frames met in the original release (../shared/design/PAPER.md):

- "opengl": x right, y up, z toward the camera (the paper's dataset normal PNGs): (x, -y, -z) of OpenCV.
- "depth2depth": the solver's internal frame, also x right, y up, z toward the camera, image rows read
  bottom-up. Its normal HDF5 input holds channels (c0, c1, c2) with n_d2d = (c0, c2, -c1), so in OpenCV
  n = (c0, -c2, c1).
"""
from __future__ import annotations

import numpy as np

FRAMES = ("opencv", "opengl", "depth2depth")


def opencv_to_opengl(n: np.ndarray) -> np.ndarray:
    """(..., 3) OpenCV-frame vectors to the OpenGL camera frame (x, -y, -z). Self-inverse."""
    n = np.asarray(n)
    return np.stack([n[..., 0], -n[..., 1], -n[..., 2]], axis=-1)


opengl_to_opencv = opencv_to_opengl


def d2d_channels_to_opencv(c: np.ndarray) -> np.ndarray:
    """depth2depth HDF5 channels, (3, H, W), to (H, W, 3) OpenCV-frame normals."""
    c = np.asarray(c)
    return np.stack([c[0], -c[2], c[1]], axis=-1)


def opencv_to_d2d_channels(n: np.ndarray) -> np.ndarray:
    """(H, W, 3) OpenCV-frame normals to depth2depth HDF5 channels (3, H, W). Inverse of the above."""
    n = np.asarray(n)
    return np.stack([n[..., 0], n[..., 2], -n[..., 1]], axis=0)


def to_opencv(n: np.ndarray, frame: str) -> np.ndarray:
    """(H, W, 3) normals in ``frame`` ("opencv" or "opengl") to OpenCV."""
    if frame == "opencv":
        return np.asarray(n)
    if frame == "opengl":
        return opengl_to_opencv(n)
    raise ValueError(f"frame must be one of ('opencv', 'opengl'), got {frame!r}")


def from_opencv(n: np.ndarray, frame: str) -> np.ndarray:
    """(H, W, 3) OpenCV normals to ``frame`` ("opencv" or "opengl")."""
    return to_opencv(n, frame)  # both conversions are self-inverse
