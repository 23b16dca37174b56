"""Photo textures for the synthetic rooms: square patches cut from real color frames, mapped onto surfaces.

Procedural stripes and checkers look nothing like a real room; a network trained on them learns little that
holds in one. Patches cut from the color frames of real rooms (only rooms that will not be scored: the caller
chooses the folders) give the synthetic surfaces real materials: wood, fabric, paper, screens, clutter.

Arrays: patches (P, S, S, 3) float32 linear albedo in [0, 1] (sRGB decoded with gamma 2.2); points (N, 3) world
metres; normals (N, 3) world unit vectors.
"""
from __future__ import annotations

import functools
from pathlib import Path

import cv2
import numpy as np

from ..errors import InputError

#: image suffixes read from a texture folder
_SUFFIXES = (".jpg", ".jpeg", ".png")


def texture_images(folders) -> list[Path]:
    """The color images of ``folders`` (a path or a list of paths; a folder's ``color/`` subfolder is used when
    it has one, as in depthfill's dataset layout), sorted by path."""
    if isinstance(folders, (str, Path)):
        folders = [folders]
    paths: list[Path] = []
    for f in folders:
        f = Path(f)
        if (f / "color").is_dir():
            f = f / "color"
        if not f.is_dir():
            raise InputError(f"photo texture folder {f} does not exist")
        found = sorted(p for p in f.iterdir() if p.suffix.lower() in _SUFFIXES and "depth" not in p.name)
        if not found:
            raise InputError(f"photo texture folder {f} has no .jpg/.png color images")
        paths += found
    return paths


def cut_patches(images, *, n: int, size: int = 64, rng: np.random.Generator, min_side: int = 32) -> np.ndarray:
    """``n`` square patches from ``images`` ((H, W, 3) uint8 RGB each): a random image, a random square of side
    in [``min_side``, min(H, W) / 2] pixels at a random place, resized to ``size``; returned as linear albedo
    (P, size, size, 3) float32, each patch scaled so that its mean is in [0.1, 0.6] (real albedos; a dark or
    over-exposed frame does not make a black or white surface)."""
    if n < 1 or size < 4:
        raise InputError(f"need n >= 1 patches of size >= 4, got n={n}, size={size}")
    images = list(images)
    if not images:
        raise InputError("no images to cut photo textures from")
    out = np.empty((n, size, size, 3), np.float32)
    for k in range(n):
        img = images[int(rng.integers(len(images)))]
        H, W = img.shape[:2]
        hi = min(max(min_side, min(H, W) // 2), H, W)  # a frame smaller than min_side gives what it has
        s = int(rng.integers(min(min_side, hi), hi + 1))
        y, x = int(rng.integers(0, H - s + 1)), int(rng.integers(0, W - s + 1))
        patch = cv2.resize(img[y:y + s, x:x + s], (size, size), interpolation=cv2.INTER_AREA)
        lin = (patch.astype(np.float32) / 255.0) ** 2.2
        mean = float(lin.mean())
        target = float(np.clip(mean, 0.1, 0.6))
        out[k] = np.clip(lin * (target / max(mean, 1e-4)), 0.0, 1.0)
    return out


@functools.lru_cache(maxsize=2)
def load_patches(folders: tuple[str, ...], *, n: int = 256, size: int = 64, seed: int = 0,
                 max_images: int = 64) -> np.ndarray:
    """:func:`cut_patches` from at most ``max_images`` images of :func:`texture_images` (spread evenly over the
    sorted list), reproducible from ``seed``; cached per process (workers load it once)."""
    paths = texture_images(list(folders))
    step = max(1, len(paths) // max_images)
    from ..io import read_color

    images = [read_color(p) for p in paths[::step][:max_images]]
    return cut_patches(images, n=n, size=size, rng=np.random.default_rng([int(seed), 0x70686F]))


def assign_photos(n_objects: int, n_patches: int, *, fraction: float, rng: np.random.Generator,
                  exclude=None) -> tuple[np.ndarray, np.ndarray]:
    """Per object: the photo patch it wears (-1 = keep its procedural texture) and the patch's size on the
    surface in metres. Each object (not in ``exclude``, a bool (n_objects,) mask) wears a random patch with
    probability ``fraction``; sizes are uniform in [0.3, 1.5] m."""
    if not 0.0 <= fraction <= 1.0:
        raise InputError(f"photo fraction must be in [0, 1], got {fraction}")
    use = rng.random(n_objects) < fraction
    if exclude is not None:
        use &= ~np.asarray(exclude, bool)
    idx = np.where(use, rng.integers(0, max(n_patches, 1), n_objects), -1).astype(np.int64)
    return idx, rng.uniform(0.3, 1.5, n_objects).astype(np.float32)


def photo_albedo(points: np.ndarray, normals: np.ndarray, patch: np.ndarray, scale: np.ndarray,
                 patches: np.ndarray) -> np.ndarray:
    """(N, 3) float32 albedo of world points on surfaces wearing photo patches, by tri-planar projection: the
    two world coordinates across the normal's dominant axis, divided by ``scale`` (N,) metres per patch, tile the
    patch ``patch`` (N,) int (nearest texel; a patch is mirrored on every other tile so that tiles meet without
    seams)."""
    P = np.asarray(points, np.float32)
    n = np.abs(np.asarray(normals, np.float32))
    axis = np.argmax(n, axis=1)
    u = np.where(axis == 0, P[:, 1], P[:, 0])
    v = np.where(axis == 2, P[:, 1], P[:, 2])
    S = patches.shape[1]
    inv = 1.0 / np.maximum(scale, 1e-3)

    def texel(c):
        t = c * inv
        cell = np.floor(t)
        f = t - cell
        f = np.where(cell.astype(np.int64) % 2 == 1, 1.0 - f, f)  # mirrored repeat
        return np.clip((f * S).astype(np.int64), 0, S - 1)

    return patches[patch, texel(v), texel(u)]
