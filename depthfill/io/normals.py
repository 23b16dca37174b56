"""Normals, boundary labels and occlusion weights in the original release's file formats.

In memory: normals are (H, W, 3) float32 unit vectors in the OpenCV camera frame (see
depthfill.frames), zero vectors = no normal; boundary labels are (H, W) uint8 in
{0 none, 1 occlusion, 2 crease}; boundary probabilities are (H, W, 3) float32 summing to 1; the occlusion
weight is (H, W) float32 in [0, 1].
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .._checks import input_file
from ..errors import InputError
from ..frames import d2d_channels_to_opencv, from_opencv, opencv_to_d2d_channels, to_opencv
from .atomic import temporary_output
from .depth import PNG_COMPRESSION, read_raw_uint16, write_uint16_png

BOUNDARY_NONE, BOUNDARY_OCCLUSION, BOUNDARY_CREASE = 0, 1, 2


def read_normals_h5(path, *, dataset: str = "result") -> np.ndarray:
    """Read the release's normal HDF5 (dataset ``result``, (3, H, W), network channel order) as
    (H, W, 3) float32 OpenCV-frame normals."""
    import h5py

    path = input_file(path, "an HDF5 file")
    try:
        with h5py.File(path, "r") as f:
            if dataset not in f:
                raise InputError(f"{path}: no dataset {dataset!r} (has {list(f.keys())})")
            data = np.asarray(f[dataset], dtype=np.float64)
    except InputError:
        raise
    except Exception as exc:
        raise InputError(f"{path}: unreadable HDF5 ({exc})") from None
    if data.ndim == 4 and data.shape[0] == 1:
        data = data[0]
    if data.ndim != 3 or data.shape[0] != 3:
        raise InputError(f"{path}: normals must be (3, H, W), got shape {data.shape}")
    return d2d_channels_to_opencv(data).astype(np.float32)


def write_normals_h5(path, normals: np.ndarray, *, dataset: str = "result") -> None:
    """Write (H, W, 3) OpenCV-frame normals in the release's HDF5 layout (float32 (3, H, W))."""
    import h5py

    normals = np.asarray(normals)
    if normals.ndim != 3 or normals.shape[2] != 3:
        raise InputError(f"normals must be (H, W, 3), got {normals.shape}")
    with temporary_output(path) as tmp:
        with h5py.File(tmp, "w") as f:
            f.create_dataset(dataset, data=opencv_to_d2d_channels(normals).astype(np.float32))


def encode_normals_png(normals: np.ndarray, *, frame: str = "opengl") -> np.ndarray:
    """(H, W, 3) OpenCV normals to (H, W, 3) uint16, [-1, 1] -> [0, 65535]; zero vectors -> all 0 (invalid).

    ``frame`` is the frame written to disk: "opengl" is the paper's dataset convention."""
    n = from_opencv(np.asarray(normals, dtype=np.float64), frame)
    valid = np.any(n != 0, axis=-1)
    q = np.clip(np.rint((n + 1.0) * 0.5 * 65535.0), 1, 65535).astype(np.uint16)
    q[~valid] = 0
    return q


def decode_normals_png(q: np.ndarray, *, frame: str = "opengl") -> np.ndarray:
    """Inverse of encode_normals_png: (H, W, 3) uint16 to OpenCV unit normals, invalid = 0."""
    q = np.asarray(q)
    valid = np.any(q != 0, axis=-1)
    n = q.astype(np.float64) / 65535.0 * 2.0 - 1.0
    norm = np.linalg.norm(n, axis=-1, keepdims=True)
    n = np.where(norm > 1e-6, n / np.maximum(norm, 1e-12), 0.0)
    n[~valid] = 0
    return to_opencv(n, frame).astype(np.float32)


def write_normals_png(path, normals: np.ndarray, *, frame: str = "opengl") -> None:
    """One 3-channel 16-bit PNG (channel order x, y, z)."""
    write_uint16_png(path, encode_normals_png(normals, frame=frame))


def read_normals_png(path, *, frame: str = "opengl") -> np.ndarray:
    """Read a 3-channel 16-bit normal PNG (x, y, z) as OpenCV normals (H, W, 3) float32."""
    import cv2

    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: no such file")
    q = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if q is None or q.ndim != 3 or q.dtype != np.uint16:
        raise InputError(f"{path}: expected a 3-channel 16-bit normal PNG")
    return decode_normals_png(q[..., ::-1], frame=frame)


def read_normals_png3(path_x, path_y, path_z, *, frame: str = "opengl") -> np.ndarray:
    """Read the release's three single-channel 16-bit normal PNGs."""
    q = np.stack([read_raw_uint16(p) for p in (path_x, path_y, path_z)], axis=-1)
    return decode_normals_png(q, frame=frame)


def read_boundary_labels(path) -> np.ndarray:
    """Boundary label PNG: (H, W) uint8 in {0, 1, 2}."""
    labels = read_raw_uint16(path)
    if labels.max() > 2:
        raise InputError(f"{path}: boundary labels must be 0/1/2, found {int(labels.max())}")
    return labels.astype(np.uint8)


def write_boundary_labels(path, labels: np.ndarray) -> None:
    from PIL import Image

    labels = np.asarray(labels)
    if labels.ndim != 2 or labels.max(initial=0) > 2:
        raise InputError("boundary labels must be (H, W) in {0, 1, 2}")
    with temporary_output(path) as tmp:
        Image.fromarray(labels.astype(np.uint8)).save(tmp, format="PNG", compress_level=PNG_COMPRESSION)


def read_boundary_probabilities(path) -> np.ndarray:
    """The network's 8-bit RGB probability PNG (none, occlusion, crease) as (H, W, 3) float32 summing to 1."""
    from .color import read_color

    p = read_color(path).astype(np.float32) / 255.0
    s = p.sum(axis=-1, keepdims=True)
    return np.where(s > 0, p / np.maximum(s, 1e-12), np.array([1, 0, 0], np.float32))


def read_occlusion_weight(path) -> np.ndarray:
    """Occlusion-weight PNG (uint16, 1000 * W) as (H, W) float32 in [0, 1]; an 8-bit file is an InputError
    (it cannot hold 1000 * W: usually a 0-255 visualisation)."""
    raw = read_raw_uint16(path)
    if raw.dtype.itemsize == 1:
        raise InputError(f"{path}: 8-bit weight image; the occlusion weight is a 16-bit PNG of 1000 x W "
                         "(an 8-bit file is usually a visualisation)")
    if not np.issubdtype(raw.dtype, np.integer):
        raise InputError(f"{path}: occlusion weight must be an integer (1000 x W) image, got {raw.dtype}")
    raw = raw.astype(np.float32)
    return np.clip(raw / 1000.0, 0.0, 1.0)


def write_occlusion_weight(path, weight: np.ndarray) -> None:
    """Write (H, W) weight in [0, 1] as uint16 PNG of round(1000 * W) (the release's encoding)."""
    w = np.asarray(weight, dtype=np.float64)
    write_uint16_png(path, np.clip(np.rint(w * 1000.0), 0, 1000).astype(np.uint16))
