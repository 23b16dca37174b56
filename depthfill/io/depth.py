"""Depth image readers and writers; the only place that knows depth file formats.

In memory depth is always (H, W) float32 metres with 0 = missing. On disk:

- 16-bit PNG (and PGM/TIFF) store ``round(scale * metres)``; common scales are 1000 (mm: Kinect, 7-Scenes,
  SUN RGB-D, ScanNet), 4000 (the paper's files and depth2depth) and 5000 (TUM).
- EXR, PFM and NPY store float metres directly.
- ``encoding="sun-rgbd"``: SUN RGB-D's bit-rotated mm PNG, d = (v >> 3) | (v << 13).
- ``encoding="nyu-raw"``: NYU Depth v2 raw Kinect disparity (PGM, little-endian, 2047 = invalid),
  metres = 351.3 / (1092.5 - v).
"""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from ..errors import InputError

FLOAT_SUFFIXES = (".exr", ".pfm", ".npy")
INT_SUFFIXES = (".png", ".pgm", ".tif", ".tiff")
ENCODINGS = ("linear", "sun-rgbd", "nyu-raw")


def _suffix(path) -> str:
    return Path(path).suffix.lower()


def _check_readable(path) -> Path:
    path = Path(path)
    if not path.exists():
        raise InputError(f"{path}: no such file")
    if not path.is_file():
        raise InputError(f"{path}: not a file")
    return path


def read_pfm(path) -> np.ndarray:
    """Read a single-channel PFM as (H, W) float32, top row first."""
    path = _check_readable(path)
    with open(path, "rb") as f:
        header = f.readline().strip()
        if header not in (b"Pf", b"PF"):
            raise InputError(f"{path}: not a PFM file")
        channels = 3 if header == b"PF" else 1
        dims = f.readline().split()
        scale = float(f.readline().strip())
        w, h = int(dims[0]), int(dims[1])
        dtype = "<f4" if scale < 0 else ">f4"
        data = np.frombuffer(f.read(), dtype=dtype)
    if data.size != w * h * channels:
        raise InputError(f"{path}: truncated PFM ({data.size} values, expected {w * h * channels})")
    img = data.reshape(h, w, channels)[::-1]  # PFM stores the bottom row first
    return np.ascontiguousarray(img[..., 0] if channels == 1 else img, dtype=np.float32)


def write_pfm(path, image: np.ndarray) -> None:
    """Write (H, W) float32 as a little-endian single-channel PFM."""
    image = np.asarray(image, dtype="<f4")
    h, w = image.shape
    with open(path, "wb") as f:
        f.write(b"Pf\n%d %d\n-1.0\n" % (w, h))
        f.write(np.ascontiguousarray(image[::-1]).tobytes())


def _read_exr(path) -> np.ndarray:
    try:
        import OpenEXR
    except ImportError:  # pragma: no cover - depends on the optional extra
        raise InputError(f"{path}: reading EXR needs the 'openexr' package (pip install openexr)") from None
    try:
        with OpenEXR.File(str(path)) as f:
            channels = f.channels()
            for key in ("Z", "Y", "R", "depth", "D"):
                if key in channels:
                    return np.asarray(channels[key].pixels, dtype=np.float32)
            first = next(iter(channels.values())).pixels
    except Exception as exc:
        raise InputError(f"{path}: unreadable EXR ({exc})") from None
    first = np.asarray(first, dtype=np.float32)
    return first[..., 0] if first.ndim == 3 else first


def _write_exr(path, depth: np.ndarray) -> None:
    try:
        import OpenEXR
    except ImportError:  # pragma: no cover
        raise InputError("writing EXR needs the 'openexr' package (pip install openexr)") from None
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    with OpenEXR.File(header, {"Z": np.ascontiguousarray(depth, dtype=np.float32)}) as f:
        f.write(str(path))


def read_raw_uint16(path) -> np.ndarray:
    """Read a 16-bit (or 8-bit) single-channel image as stored, without any scaling."""
    path = _check_readable(path)
    from PIL import Image

    try:
        with Image.open(path) as im:
            im.load()
            arr = np.array(im)
    except Exception as exc:
        raise InputError(f"{path}: unreadable or truncated image ({exc})") from None
    if arr.ndim == 3:
        raise InputError(f"{path}: depth must be single-channel, got {arr.shape[2]} channels")
    return arr


def _read_nyu_pgm(path) -> np.ndarray:
    raw = _check_readable(path).read_bytes()
    parts = raw.split(maxsplit=4)
    if len(parts) < 5 or parts[0] != b"P5":
        raise InputError(f"{path}: not a binary PGM (P5)")
    w, h, maxval = int(parts[1]), int(parts[2]), int(parts[3])
    offset = len(raw) - w * h * (2 if maxval > 255 else 1)
    if offset < 0:
        raise InputError(f"{path}: truncated PGM")
    # NYU's raw dumps are little-endian although PGM says big-endian.
    return np.frombuffer(raw, dtype="<u2", offset=offset).reshape(h, w)


def read_depth(path, *, scale: float | None = None, encoding: str = "linear",
               invalid_value: int | None = None) -> np.ndarray:
    """Read a depth image as (H, W) float32 metres, 0 = missing.

    Args:
        path: .png/.pgm/.tif (integer, needs ``scale``), .exr/.pfm/.npy (float metres).
        scale: stored units per metre for integer files (1000 = mm, 4000 = the paper, 5000 = TUM).
            Required for integer formats with the linear encoding: a guessed scale silently corrupts depth.
        encoding: "linear" (value / scale), "sun-rgbd" (bit-rotated mm) or "nyu-raw" (Kinect disparity).
        invalid_value: a stored integer value that also means 'missing' (Kinect / 7-Scenes write 65535).

    Returns:
        (H, W) float32 depth in metres; missing, NaN, inf and negative values become 0.
    """
    if encoding not in ENCODINGS:
        raise InputError(f"encoding must be one of {ENCODINGS}, got {encoding!r}")
    path = _check_readable(path)
    suffix = _suffix(path)
    if encoding == "nyu-raw":
        raw = _read_nyu_pgm(path).astype(np.float64)
        valid = (raw < 2047) & (raw < 1092.5)
        depth = np.where(valid, 351.3 / np.maximum(1092.5 - raw, 1e-6), 0.0)
        return depth.astype(np.float32)
    if suffix in FLOAT_SUFFIXES:
        if suffix == ".npy":
            try:
                depth = np.load(path, allow_pickle=False)
            except Exception as exc:
                raise InputError(f"{path}: unreadable NPY ({exc})") from None
        elif suffix == ".pfm":
            depth = read_pfm(path)
        else:
            depth = _read_exr(path)
        depth = np.asarray(depth, dtype=np.float32)
        if depth.ndim != 2:
            raise InputError(f"{path}: depth must be (H, W), got shape {depth.shape}")
        if scale is not None and scale != 1:
            depth = depth / np.float32(scale)
        bad = ~np.isfinite(depth) | (depth < 0)
        return np.where(bad, 0, depth).astype(np.float32)
    if suffix not in INT_SUFFIXES:
        raise InputError(f"{path}: unknown depth format {suffix!r} (use .png, .pgm, .tif, .exr, .pfm or .npy)")
    raw = read_raw_uint16(path)
    if raw.dtype == np.uint8:
        raise InputError(f"{path}: 8-bit image; depth needs 16 bits (an 8-bit file is usually a visualisation)")
    if encoding == "sun-rgbd":
        v = raw.astype(np.uint16)
        raw = ((v >> 3) | (v << 13)).astype(np.uint16)
        scale = 1000.0 if scale is None else scale
    if scale is None:
        raise InputError(f"{path}: integer depth needs an explicit scale (units per metre: 1000 for mm, "
                         "4000 for the paper's files, 5000 for TUM)")
    if scale <= 0:
        raise InputError(f"depth scale must be positive, got {scale}")
    if invalid_value is not None:
        raw = np.where(raw == invalid_value, 0, raw)
    return (raw.astype(np.float64) / float(scale)).astype(np.float32)


def write_depth(path, depth: np.ndarray, *, scale: float = 1000.0) -> None:
    """Write (H, W) metres (0 = missing). PNG/TIFF store round(scale * m) clipped to [0, 65535];
    EXR/PFM/NPY store float32 metres. Writes to a temporary file first: no partial output on failure."""
    path = Path(path)
    depth = np.asarray(depth)
    if depth.ndim != 2:
        raise InputError(f"depth must be (H, W), got shape {depth.shape}")
    suffix = _suffix(path)
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}{suffix}")
    try:
        if suffix in (".png", ".tif", ".tiff", ".pgm"):
            from PIL import Image

            q = np.clip(np.rint(np.nan_to_num(depth.astype(np.float64)) * scale), 0, 65535).astype(np.uint16)
            Image.fromarray(q).save(tmp)
        elif suffix == ".npy":
            with open(tmp, "wb") as f:
                np.save(f, depth.astype(np.float32))
        elif suffix == ".pfm":
            write_pfm(tmp, depth.astype(np.float32))
        elif suffix == ".exr":
            _write_exr(tmp, depth)
        else:
            raise InputError(f"{path}: unknown depth format {suffix!r}")
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def write_uint16_png(path, image: np.ndarray) -> None:
    """Write a (H, W) or (H, W, 3) uint16 array as a 16-bit PNG, atomically."""
    import cv2

    path = Path(path)
    image = np.asarray(image)
    if image.dtype != np.uint16:
        raise InputError(f"expected uint16, got {image.dtype}")
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}.png")
    try:
        if image.ndim == 3:
            image = image[..., ::-1]  # cv2 writes BGR order
        if not cv2.imwrite(str(tmp), np.ascontiguousarray(image)):
            raise InputError(f"{path}: could not write PNG")
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
