"""The on-disk dataset format written by ``depthfill make-dataset`` and read by :mod:`depthfill.data.dataset`.

Layout of a dataset folder::

    manifest.json              format, generator version, intrinsics, splits, seeds, per-sample records
    color/NAME.jpg|png         (H, W, 3) 8-bit RGB
    raw/NAME.png               raw (sensor) depth, uint16, 4000 per metre, 0 = missing
    depth/NAME.png             completed depth D* (rendered), uint16, 4000 per metre, 0 = no surface
    normals/NAME.png           16-bit 3-channel PNG, [0, 65535] -> [-1, 1], paper's OpenGL camera frame
                               (x right, y up, z toward the camera), all zero = invalid
    boundary/NAME.png          uint8 0 none / 1 occlusion / 2 crease
    mask/NAME.png              uint8 bit 0 = raw depth present, bit 1 = D* present; so 3 = observed,
                               2 = unobserved (D* only: the pixels the network must fill), 1 = raw only

In memory a sample is a dict of numpy arrays with units in the keys' documentation (:func:`read_sample`).
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..io.atomic import temporary_output, write_text
from ..io import (read_boundary_labels, read_color, read_depth, read_normals_png, write_boundary_labels,
                  write_color, write_depth, write_normals_png)
from ..io.depth import read_raw_uint16
from ..types import Intrinsics, as_intrinsics

FORMAT_NAME = "depthfill-dataset"
FORMAT_VERSION = 1
#: Bumped whenever the generators change what they write for a given seed.
GENERATOR_VERSION = "3.3"
DEPTH_SCALE = 4000.0
MAX_DEPTH_M = 65534 / DEPTH_SCALE
"""The largest depth the dataset's uint16 PNGs hold (16.38 m); write_sample writes farther ones as missing."""
KINDS = ("color", "raw", "depth", "normals", "boundary", "mask")
MASK_RAW, MASK_DSTAR = 1, 2


def sample_paths(root, name: str, *, color_ext: str = "jpg") -> dict[str, Path]:
    """Paths of the files of sample ``name`` under dataset folder ``root``."""
    root = Path(root)
    return {k: root / k / f"{name}.{color_ext if k == 'color' else 'png'}" for k in KINDS}


def make_mask(raw: np.ndarray, depth: np.ndarray) -> np.ndarray:
    """(H, W) uint8 mask code from raw depth and D* (both metres, 0 = missing): bit 0 raw, bit 1 D*."""
    return ((np.asarray(raw) > 0).astype(np.uint8) * MASK_RAW) | ((np.asarray(depth) > 0).astype(np.uint8) * MASK_DSTAR)


def write_sample(root, name: str, *, color: np.ndarray, raw: np.ndarray, depth: np.ndarray, normals: np.ndarray,
                 boundary: np.ndarray, color_ext: str = "jpg", jpeg_quality: int = 95,
                 png_compression: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Write one sample; return (raw, depth) as written (metres; those beyond MAX_DEPTH_M as 0).

    Args:
        root: dataset folder (sub-folders are created).
        name: file stem, unique in the dataset.
        color: (H, W, 3) uint8 RGB.
        raw: (H, W) float metres, 0 = missing (sensor depth).
        depth: (H, W) float metres, 0 = missing (completed depth D*). Depths beyond ``MAX_DEPTH_M`` (16.38 m,
            the 16-bit files' range at DEPTH_SCALE) are written as missing (D*'s with its normal).
        normals: (H, W, 3) float unit normals, OpenCV camera frame, 0 = invalid.
        boundary: (H, W) uint8 labels 0/1/2.
        color_ext: "jpg" (quality ``jpeg_quality``) or "png".
        png_compression: None: the PNGs are written by depthfill.io's writers (Pillow's zlib level 6 for color,
            depth and boundaries). 0-9: OpenCV with that zlib level (run-length strategy for the noisy color,
            raw depth, labels and mask; the default filtered strategy for the smooth D*). The pixels are the
            same either way (PNG is lossless); level 1 writes ~5x faster and ~10% bigger files than level 6.
    """
    H, W = np.asarray(depth).shape
    for key, arr in (("color", color), ("raw", raw), ("normals", normals), ("boundary", boundary)):
        if np.asarray(arr).shape[:2] != (H, W):
            raise InputError(f"sample {name}: {key} is {np.asarray(arr).shape[:2]} but depth is {(H, W)}")
    # beyond the 16-bit files' range a depth is written as missing (with its normal), not clipped to a wrong one
    far = np.rint(np.asarray(depth, np.float64) * DEPTH_SCALE) >= 65535  # (65535 reads back as missing)
    if far.any():
        depth = np.where(far, 0.0, depth)
        normals = np.where(far[..., None], 0.0, normals)
    far_raw = np.rint(np.asarray(raw, np.float64) * DEPTH_SCALE) >= 65535
    if far_raw.any():
        raw = np.where(far_raw, 0.0, raw)
    if png_compression is not None and not 0 <= int(png_compression) <= 9:
        raise InputError(f"png_compression must be 0-9 or None, got {png_compression}")
    paths = sample_paths(root, name, color_ext=color_ext)
    for p in paths.values():
        p.parent.mkdir(parents=True, exist_ok=True)
    if color_ext == "jpg":
        import cv2

        with temporary_output(paths["color"]) as tmp:
            ok = cv2.imwrite(str(tmp), np.ascontiguousarray(np.asarray(color)[..., ::-1]),
                             [cv2.IMWRITE_JPEG_QUALITY, int(jpeg_quality)])
            if not ok:
                raise InputError(f"{paths['color']}: could not write JPEG")
    elif png_compression is None:
        write_color(paths["color"], np.asarray(color))
    else:
        rgb = np.asarray(color)
        if rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.dtype != np.uint8:
            raise InputError(f"color must be (H, W, 3) uint8, got {rgb.shape} {rgb.dtype}")
        _write_png(paths["color"], rgb[..., ::-1], level=png_compression, rle=True)
    if png_compression is None:
        write_depth(paths["raw"], np.asarray(raw, np.float32), scale=DEPTH_SCALE, clip=True)
        write_depth(paths["depth"], np.asarray(depth, np.float32), scale=DEPTH_SCALE, clip=True)
    else:
        _write_png(paths["raw"], _depth_uint16(raw), level=png_compression, rle=True)
        _write_png(paths["depth"], _depth_uint16(depth), level=png_compression, rle=False)
    write_normals_png(paths["normals"], np.asarray(normals, np.float32), frame="opengl")
    if png_compression is None:
        write_boundary_labels(paths["boundary"], np.asarray(boundary, np.uint8))
    else:
        labels = np.asarray(boundary)
        if labels.ndim != 2 or labels.max(initial=0) > 2:
            raise InputError("boundary labels must be (H, W) in {0, 1, 2}")
        _write_png(paths["boundary"], labels.astype(np.uint8), level=png_compression, rle=True)
    _write_png(paths["mask"], make_mask(raw, depth), level=png_compression, rle=True)
    return np.asarray(raw), np.asarray(depth)


def _depth_uint16(depth) -> np.ndarray:
    """Metres -> uint16 at DEPTH_SCALE, rounded and clipped exactly as depthfill.io.write_depth does."""
    d = np.asarray(depth)
    if d.ndim != 2:
        raise InputError(f"depth must be (H, W), got shape {d.shape}")
    return np.clip(np.rint(np.nan_to_num(d.astype(np.float64)) * DEPTH_SCALE), 0, 65535).astype(np.uint16)


def _write_png(path: Path, image: np.ndarray, *, level: int | None = None, rle: bool = False) -> None:
    """Write a uint8/uint16 (H, W) or (H, W, 3) array (already in OpenCV's BGR order) as PNG, atomically.
    ``level`` None: OpenCV's default settings."""
    import cv2

    params = []
    if level is not None:
        params = [cv2.IMWRITE_PNG_COMPRESSION, int(level)]
        if rle:
            params += [cv2.IMWRITE_PNG_STRATEGY, cv2.IMWRITE_PNG_STRATEGY_RLE]
    with temporary_output(path) as tmp:
        if not cv2.imwrite(str(tmp), np.ascontiguousarray(image), params):
            raise InputError(f"{path}: could not write PNG")


def read_sample(root, name: str, *, color_ext: str = "jpg") -> dict[str, np.ndarray]:
    """Read one sample as numpy arrays.

    Returns a dict with
        color: (H, W, 3) uint8 RGB;
        depth_raw: (H, W) float32 metres, 0 = missing;
        depth: (H, W) float32 metres, completed depth D*, 0 = none;
        normals: (H, W, 3) float32 unit normals, OpenCV camera frame, 0 = invalid;
        boundary: (H, W) uint8 0/1/2;
        observed: (H, W) bool, raw and D* both present;
        unobserved: (H, W) bool, D* present, raw missing.
    """
    paths = sample_paths(root, name, color_ext=color_ext)
    missing = [str(p) for p in paths.values() if not p.is_file()]
    if missing:
        raise InputError(f"sample {name}: missing files {', '.join(missing)}")
    mask = read_raw_uint16(paths["mask"]).astype(np.uint8)
    return {
        "color": read_color(paths["color"]),
        "depth_raw": read_depth(paths["raw"], scale=DEPTH_SCALE),
        "depth": read_depth(paths["depth"], scale=DEPTH_SCALE),
        "normals": read_normals_png(paths["normals"], frame="opengl"),
        "boundary": read_boundary_labels(paths["boundary"]),
        "observed": mask == (MASK_RAW | MASK_DSTAR),
        "unobserved": mask == MASK_DSTAR,
    }


def intrinsics_to_dict(K: Intrinsics) -> dict:
    return {"fx": K.fx, "fy": K.fy, "cx": K.cx, "cy": K.cy, "width": K.width, "height": K.height}


def write_manifest(root, *, kind: str, intrinsics: Intrinsics, samples: list[dict], seeds: dict | None = None,
                   color_ext: str = "jpg", source: dict | None = None, stats: dict | None = None,
                   extra: dict | None = None) -> Path:
    """Write ``manifest.json``.

    Args:
        kind: "fuse" (rendered reconstruction) or "synth" (procedural scenes).
        intrinsics: of every sample (with width and height), OpenCV convention.
        samples: one dict per sample with at least "name" and "split" ("train" / "val" / "test"); other keys
            (pose, scene, seed) are stored as given.
        seeds: the random seeds used.
        source, stats, extra: free-form records (source sequence, measured numbers, options).
    """
    from .._version import __version__

    K = as_intrinsics(intrinsics)
    names = [s["name"] for s in samples]
    if len(set(names)) != len(names):
        raise InputError("manifest: sample names are not unique")
    splits: dict[str, list[str]] = {}
    for s in samples:
        splits.setdefault(s["split"], []).append(s["name"])
    manifest = {
        "format": FORMAT_NAME, "format_version": FORMAT_VERSION, "kind": kind,
        "generator": f"depthfill {__version__} make-dataset {kind}", "generator_version": GENERATOR_VERSION,
        "depth_scale": DEPTH_SCALE, "normals_frame": "opengl",
        "normals_encoding": "uint16 [0,65535] -> [-1,1], 0 = invalid",
        "boundary_labels": {"0": "none", "1": "occlusion", "2": "crease"},
        "mask_bits": {"1": "raw depth present", "2": "completed depth present"},
        "color_ext": color_ext, "intrinsics": intrinsics_to_dict(K), "seeds": seeds or {},
        "splits": {k: len(v) for k, v in splits.items()}, "source": source or {}, "stats": stats or {},
        "options": extra or {}, "samples": samples,
    }
    path = Path(root) / "manifest.json"
    write_text(path, json.dumps(manifest, indent=1, sort_keys=False))
    return path


def read_manifest(root) -> dict:
    """Read and check ``manifest.json`` of a dataset folder."""
    path = Path(root) / "manifest.json"
    if not Path(root).exists():
        raise InputError(f"{root}: no such dataset folder")
    if not path.is_file():
        raise InputError(f"{root}: no manifest.json (not a depthfill dataset folder: build one from a posed "
                         "RGB-D sequence with 'depthfill make-dataset fuse SEQUENCE_DIR OUT_DIR', docs/dataset.md)")
    try:
        m = json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise InputError(f"{path}: invalid JSON ({exc})") from None
    if m.get("format") != FORMAT_NAME:
        raise InputError(f"{path}: format is {m.get('format')!r}, expected {FORMAT_NAME!r}")
    if int(m.get("format_version", 0)) > FORMAT_VERSION:
        raise InputError(f"{path}: format_version {m['format_version']} is newer than this reader ({FORMAT_VERSION})")
    return m
