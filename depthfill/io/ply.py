"""Coloured point clouds as binary PLY."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import InputError


def write_ply(path, points: np.ndarray, colors: np.ndarray | None = None) -> None:
    """Write (N, 3) float points (metres) and optional (N, 3) uint8 RGB as a binary little-endian PLY."""
    points = np.asarray(points, dtype=np.float32)
    if points.ndim != 2 or points.shape[1] != 3:
        raise InputError(f"points must be (N, 3), got {points.shape}")
    fields = [("x", "<f4"), ("y", "<f4"), ("z", "<f4")]
    if colors is not None:
        colors = np.asarray(colors, dtype=np.uint8)
        if colors.shape != points.shape:
            raise InputError(f"colors must be (N, 3) like points, got {colors.shape}")
        fields += [("red", "u1"), ("green", "u1"), ("blue", "u1")]
    data = np.empty(points.shape[0], dtype=fields)
    data["x"], data["y"], data["z"] = points.T
    if colors is not None:
        data["red"], data["green"], data["blue"] = colors.T
    header = ["ply", "format binary_little_endian 1.0", f"element vertex {points.shape[0]}"]
    header += [f"property {'float' if t == '<f4' else 'uchar'} {n}" for n, t in fields]
    header += ["end_header"]
    from .atomic import atomic_open

    with atomic_open(path, "wb") as f:
        f.write(("\n".join(header) + "\n").encode("ascii"))
        f.write(data.tobytes())


def read_ply(path) -> tuple[np.ndarray, np.ndarray | None]:
    """Read what write_ply writes: (N, 3) float32 points and (N, 3) uint8 colours or None."""
    raw = Path(path).read_bytes()
    end = raw.index(b"end_header\n") + len(b"end_header\n")
    header = raw[:end].decode("ascii").splitlines()
    n = int(next(h for h in header if h.startswith("element vertex")).split()[-1])
    names = [h.split()[-1] for h in header if h.startswith("property")]
    fields = [(nm, "<f4" if nm in "xyz" else "u1") for nm in names]
    data = np.frombuffer(raw, dtype=fields, count=n, offset=end)
    pts = np.stack([data["x"], data["y"], data["z"]], 1)
    cols = np.stack([data["red"], data["green"], data["blue"]], 1) if "red" in names else None
    return pts, cols
