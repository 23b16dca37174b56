"""Intrinsics from command-line flags, Open3D PinholeCameraIntrinsic JSON, 3x3 text matrices and presets."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from .._checks import input_file
from ..errors import InputError
from ..types import Intrinsics

#: Factory intrinsics of common sensors at their native depth resolution (OpenCV convention).
CAMERA_PRESETS: dict[str, Intrinsics] = {
    "kinect-v1": Intrinsics(585.0, 585.0, 320.0, 240.0, 640, 480),  # 7-Scenes
    "tum": Intrinsics(525.0, 525.0, 319.5, 239.5, 640, 480),  # TUM fr3 registered / PrimeSense default
    "primesense": Intrinsics(525.0, 525.0, 319.5, 239.5, 640, 480),
    "nyu-color": Intrinsics(518.85790, 519.46961, 325.58245, 253.73617, 640, 480),
    "nyu-depth": Intrinsics(582.62448, 582.69103, 313.04476, 238.44390, 640, 480),
    "realsense-paper": Intrinsics(308.331, 308.331, 165.7475, 119.8889, 320, 240),
    "realsense-d435": Intrinsics(615.0, 615.0, 320.0, 240.0, 640, 480),
    "scannet": Intrinsics(577.870605, 577.870605, 319.5, 239.5, 640, 480),
    "matterport": Intrinsics(1076.0, 1076.0, 640.0, 512.0, 1280, 1024),
}


def parse_intrinsics(text: str, *, width: int = 0, height: int = 0) -> Intrinsics:
    """Parse "fx,fy,cx,cy" (commas or spaces)."""
    parts = text.replace(",", " ").split()
    if len(parts) != 4:
        raise InputError(f"intrinsics must be 'fx,fy,cx,cy', got {text!r}")
    try:
        fx, fy, cx, cy = (float(p) for p in parts)
    except ValueError:
        raise InputError(f"intrinsics must be four numbers 'fx,fy,cx,cy', got {text!r}") from None
    return Intrinsics(fx, fy, cx, cy, width, height)


def read_intrinsics_json(path) -> Intrinsics:
    """Open3D PinholeCameraIntrinsic JSON: {"width", "height", "intrinsic_matrix": 9 values, column-major}.

    InputError for a missing file, a directory, invalid JSON, or JSON of another shape (a list, no
    "intrinsic_matrix", not 9 numbers, non-integer or negative width/height)."""
    path = input_file(path, "an intrinsics JSON file")
    what = ('not an Open3D intrinsics JSON (expected {"width": W, "height": H, "intrinsic_matrix": '
            '[9 numbers, column-major]})')
    try:
        data = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise InputError(f"{path}: {what}: {exc}") from None
    if not isinstance(data, dict) or "intrinsic_matrix" not in data:
        raise InputError(f"{path}: {what}: got a JSON {type(data).__name__}"
                         + (f" with keys {sorted(data)[:6]}" if isinstance(data, dict) else ""))
    try:
        K = np.asarray(data["intrinsic_matrix"], dtype=np.float64)
        if K.size != 9:
            raise ValueError(f"intrinsic_matrix has {K.size} values")
        K = K.reshape(3, 3).T
        w, h = data.get("width", 0), data.get("height", 0)
        if isinstance(w, bool) or isinstance(h, bool) or int(w) != w or int(h) != h:
            raise ValueError(f"width/height must be integers, got {w!r}, {h!r}")
    except (TypeError, ValueError, OverflowError) as exc:
        raise InputError(f"{path}: {what}: {exc}") from None
    try:
        return Intrinsics.from_matrix(K, int(w), int(h))
    except InputError as exc:
        raise InputError(f"{path}: {exc}") from None


def write_intrinsics_json(path, intrinsics: Intrinsics) -> None:
    """Write Open3D PinholeCameraIntrinsic JSON (column-major matrix), atomically."""
    from .atomic import write_text

    data = {"width": intrinsics.width, "height": intrinsics.height,
            "intrinsic_matrix": intrinsics.K.T.reshape(-1).tolist()}
    write_text(path, json.dumps(data, indent=2))


def read_intrinsics_txt(path, *, width: int = 0, height: int = 0) -> Intrinsics:
    """A 3x3 matrix in a whitespace-separated text file (7-Scenes camera-intrinsics.txt style; ScanNet's 4x4; SUN
    RGB-D's intrinsics.txt, three rows or its nine numbers on one line)."""
    if Path(path).is_dir():
        raise InputError(f"{path}: is a directory, not a matrix text file")
    try:
        K = np.loadtxt(path, ndmin=2)
    except OSError:
        raise InputError(f"{path}: no such file") from None
    except (ValueError, UnicodeDecodeError) as exc:
        raise InputError(f"{path}: not a 3x3 matrix ({exc})") from None
    if K.shape == (4, 4):  # ScanNet writes 4x4 matrices
        K = K[:3, :3]
    elif K.size == 9:  # three rows, or nine numbers on one line
        K = K.reshape(3, 3)
    else:
        raise InputError(f"{path}: expected a 3x3 camera matrix (9 numbers), got {K.size}")
    try:
        return Intrinsics.from_matrix(K, width, height)
    except InputError as exc:
        raise InputError(f"{path}: {exc}") from None


def camera_preset(name: str) -> Intrinsics:
    try:
        return CAMERA_PRESETS[name]
    except KeyError:
        raise InputError(f"unknown camera {name!r}; known: {', '.join(sorted(CAMERA_PRESETS))}") from None
