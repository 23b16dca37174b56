"""Augmentations of a sample dict that keep the intrinsics right (all changes go through depthfill.geometry):
the one set used by training (depthfill.train.data) and by :class:`depthfill.data.dataset.DepthCompletionDataset`.

A sample is a dict of (H, W[, C]) numpy arrays, by key: ``color`` (H, W, 3) uint8 RGB; vector fields
(:data:`VECTOR_KEYS`: ``normals``, ``raw_normals``, (H, W, 3) unit vectors in the OpenCV camera frame, 0 =
invalid), which flips and rolls turn; everything else (depth in metres with 0 = missing, labels, masks) is
resampled by nearest neighbour. The key names of either reader work (``depth_raw`` / ``raw_depth``, ``boundary``
/ ``boundaries``); values that are not arrays pass through. Every geometric function takes and returns
``(sample, intrinsics)``; ``intrinsics`` may be None (then None is returned: the training frames carry none).
"""
from __future__ import annotations

import numpy as np

from ..errors import InputError
from ..geometry import crop_with_intrinsics, flip_with_intrinsics, resize_with_intrinsics
from ..types import Intrinsics, as_intrinsics

#: (H, W, 3) vector fields in the camera frame: a flip negates their x, a roll turns their (x, y).
VECTOR_KEYS = ("normals", "raw_normals")


def _size(sample: dict) -> tuple[int, int]:
    h, w = sample["color"].shape[:2] if "color" in sample else sample["depth"].shape[:2]
    return w, h


def _camera(sample: dict, intrinsics) -> Intrinsics:
    """The sample's intrinsics, or a stand-in of its size where it has none (its result is then dropped)."""
    if intrinsics is not None:
        return as_intrinsics(intrinsics)
    w, h = _size(sample)
    return Intrinsics(1.0, 1.0, (w - 1) / 2.0, (h - 1) / 2.0, w, h)


def _arrays(sample: dict):
    return [(k, v) for k, v in sample.items() if isinstance(v, np.ndarray) and v.ndim >= 2]


def hflip(sample: dict, intrinsics) -> tuple[dict, Intrinsics | None]:
    """Mirror left-right: column u -> W - 1 - u, cx -> W - 1 - cx, and the x of every vector field negated."""
    K = _camera(sample, intrinsics)
    out, newK = dict(sample), K
    for k, v in _arrays(sample):
        out[k], newK = flip_with_intrinsics(v, K)
        if k in VECTOR_KEYS:
            n = out[k]
            n[..., 0] = -n[..., 0]
            n[n == 0] = 0  # no negative zeros: invalid stays all-zero
    return out, (newK if intrinsics is not None else None)


def crop(sample: dict, intrinsics, box: tuple[int, int, int, int]) -> tuple[dict, Intrinsics | None]:
    """Crop ``box`` = (left, top, width, height) pixels; the principal point moves by (-left, -top)."""
    K = _camera(sample, intrinsics)
    out, newK = dict(sample), K
    for k, v in _arrays(sample):
        out[k], newK = crop_with_intrinsics(v, K, box)
    return out, (newK if intrinsics is not None else None)


def random_crop(sample: dict, intrinsics, size: tuple[int, int], rng: np.random.Generator
                ) -> tuple[dict, Intrinsics | None]:
    """A random crop of ``size`` = (width, height) pixels (the left then the top edge drawn from ``rng``)."""
    W, H = _size(sample)
    w, h = int(size[0]), int(size[1])
    if w > W or h > H:
        raise InputError(f"crop {w}x{h} is larger than the {W}x{H} sample")
    x0 = int(rng.integers(0, W - w + 1))
    y0 = int(rng.integers(0, H - h + 1))
    return crop(sample, intrinsics, (x0, y0, w, h))


def resize(sample: dict, intrinsics, size: tuple[int, int]) -> tuple[dict, Intrinsics]:
    """Resize to ``size`` = (width, height): color by area (shrinking) or bilinear, all else nearest.

    Normals resampled by nearest stay unit vectors of the same frame (a resize does not rotate the camera)."""
    K = as_intrinsics(intrinsics).with_size(*_size(sample))
    if tuple(int(s) for s in size) == _size(sample):
        return dict(sample), K
    out = dict(sample)
    newK = K
    for k, v in _arrays(sample):
        if k == "color":
            interp = "area" if size[0] < v.shape[1] else "bilinear"
        else:
            interp = "nearest"
        out[k], newK = resize_with_intrinsics(v, K, size, interpolation=interp)
    return out, newK


def roll(sample: dict, intrinsics, angle_deg: float) -> tuple[dict, Intrinsics | None]:
    """The sample as a camera rolled about its optical axis would see it: every image rotated by ``angle_deg``
    (counter-clockwise as displayed) about the image centre, and the vector fields' (x, y) rotated alike (z and
    depth unchanged: a roll moves no point along the axis). The intrinsics are returned unchanged.

    Exact for a principal point at the centre and fx = fy; off-centre by c pixels, the rotation also pans the
    view by about c / f radians (< 2 degrees for Kinect-like cameras). Color takes the mirrored image outside
    the source (no black corners a network would learn); every other array is 0 there (no depth, no normal, no
    label, masks False: no target). :func:`depthfill.geometry.camera_roll_deg` gives the angle that turns a
    posed frame upright.

    Args:
        sample: arrays (H, W[, C]) as in the module's docstring (bool masks allowed).
        intrinsics: Intrinsics or None.
        angle_deg: the rotation, degrees.
    """
    import cv2

    W, H = _size(sample)
    M = cv2.getRotationMatrix2D(((W - 1) / 2.0, (H - 1) / 2.0), float(angle_deg), 1.0)
    A = M[:, :2].astype(np.float32)  # maps source pixel offsets to destination ones, and so the (x, y) of vectors

    def warp(a, flags, border):
        return cv2.warpAffine(np.ascontiguousarray(a), M, (W, H), flags=flags, borderMode=border, borderValue=0)

    out = dict(sample)
    for k, v in _arrays(sample):
        if k == "color":
            out[k] = warp(v, cv2.INTER_LINEAR, cv2.BORDER_REFLECT_101)
        elif k in VECTOR_KEYS:
            n = warp(np.asarray(v, np.float32), cv2.INTER_NEAREST, cv2.BORDER_CONSTANT)
            n[..., :2] = n[..., :2] @ A.T
            out[k] = n.astype(v.dtype)
        elif v.dtype == bool:
            out[k] = warp(v.astype(np.uint8), cv2.INTER_NEAREST, cv2.BORDER_CONSTANT).astype(bool)
        else:
            out[k] = warp(v, cv2.INTER_NEAREST, cv2.BORDER_CONSTANT)
    return out, (as_intrinsics(intrinsics) if intrinsics is not None else None)


def color_jitter(color: np.ndarray, rng: np.random.Generator, *, brightness: float = 0.2, contrast: float = 0.2,
                 saturation: float = 0.2) -> np.ndarray:
    """(H, W, 3) uint8 RGB scaled by a brightness factor, then its contrast about the mean and its saturation
    about the grey, each factor drawn in that order uniform in [1 - x, 1 + x]."""
    c = np.asarray(color, np.float32) / 255.0
    c = c * rng.uniform(1 - brightness, 1 + brightness)
    mean = c.mean()
    c = (c - mean) * rng.uniform(1 - contrast, 1 + contrast) + mean
    grey = c.mean(-1, keepdims=True)
    c = (c - grey) * rng.uniform(1 - saturation, 1 + saturation) + grey
    return (np.clip(c, 0, 1) * 255 + 0.5).astype(np.uint8)


def photometric(color: np.ndarray, rng: np.random.Generator, *, strength: float = 0.3) -> np.ndarray:
    """Another camera's rendering of the same scene: per-channel gains (white balance) in [1 - s, 1 + s], a gamma
    in [1 / (1 + s), 1 + s], and each with probability 0.3 a Gaussian blur (sigma 0.3-1.5 px), sensor noise (sigma up
    to s / 10 of the range) and JPEG re-encoding (quality 30-90).

    Args:
        color: (H, W, 3) uint8 RGB.
        rng: the random generator (the result is a function of it).
        strength: s in (0, 1).

    Returns:
        (H, W, 3) uint8 RGB.
    """
    import cv2

    s = float(strength)
    c = color.astype(np.float32) / 255.0
    c = c * rng.uniform(1 - s, 1 + s, size=3).astype(np.float32)
    c = np.clip(c, 0, 1) ** np.float32(rng.uniform(1 / (1 + s), 1 + s))
    if rng.random() < 0.3:
        c = cv2.GaussianBlur(c, (0, 0), sigmaX=float(rng.uniform(0.3, 1.5)))
    if rng.random() < 0.3:
        c = c + rng.normal(0.0, rng.uniform(0.0, s / 10), size=c.shape).astype(np.float32)
    out = (np.clip(c, 0, 1) * 255 + 0.5).astype(np.uint8)
    if rng.random() < 0.3:
        ok, buf = cv2.imencode(".jpg", np.ascontiguousarray(out[..., ::-1]),
                               [cv2.IMWRITE_JPEG_QUALITY, int(rng.integers(30, 91))])
        if ok:
            out = np.ascontiguousarray(cv2.imdecode(buf, cv2.IMREAD_COLOR)[..., ::-1])
    return out


def hue_rotate(color: np.ndarray, angle_deg: float) -> np.ndarray:
    """(H, W, 3) uint8 RGB with every colour turned by ``angle_deg`` about the grey axis (R = G = B) of RGB space:
    the hues rotated, each pixel's mean of R, G, B and its distance from grey kept (before clipping to [0, 255]).
    120 degrees maps pure red to green, green to blue, blue to red; grey pixels do not change."""
    t = np.radians(float(angle_deg))
    k = np.full(3, 1 / np.sqrt(3.0))
    cross = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    R = np.cos(t) * np.eye(3) + np.sin(t) * cross + (1 - np.cos(t)) * np.outer(k, k)
    c = color.astype(np.float32) @ R.T.astype(np.float32)
    return (np.clip(c, 0, 255) + 0.5).astype(np.uint8)


def check_strengths(*, hflip: float = 0.0, color_jitter: float = 0.0, photometric: float = 0.0,
                    roll: float = 0.0, hue: float = 0.0) -> None:
    """An InputError naming the first augmentation strength out of its range."""
    if not 0 <= float(hflip) <= 1:
        raise InputError(f"hflip must be a probability in [0, 1], got {hflip!r}")
    if not 0 <= float(color_jitter) < 1:
        raise InputError(f"color_jitter must be in [0, 1), got {color_jitter!r}")
    if not 0 <= float(photometric) < 1:
        raise InputError(f"photometric must be in [0, 1), got {photometric!r}")
    if not 0 <= float(roll) <= 180:
        raise InputError(f"roll must be in [0, 180] degrees, got {roll!r}")
    if not 0 <= float(hue) <= 1:
        raise InputError(f"hue must be a probability in [0, 1], got {hue!r}")


def augment(sample: dict, intrinsics, rng: np.random.Generator, *, roll_deg: float = 0.0,
            crop_size: tuple[int, int] | None = None, hflip_p: float = 0.5, jitter: float = 0.0,
            photometric_strength: float = 0.0, hue_p: float = 0.0) -> tuple[dict, Intrinsics | None]:
    """The augmentation of a training sample, in this order, each drawn from ``rng`` only where it is on (so a
    config without it draws the others as before):

    1. ``roll_deg`` = R > 0: with probability 0.5 a :func:`roll` by an angle uniform in [-R, R] degrees;
    2. ``crop_size`` = (width, height): a :func:`random_crop`;
    3. ``hflip_p`` > 0: a left-right :func:`hflip` with that probability;
    4. ``jitter`` > 0: :func:`color_jitter` with brightness, contrast and saturation all ``jitter``;
    5. ``hue_p`` > 0: with that probability a :func:`hue_rotate` by an angle uniform in [-180, 180] degrees (colours
       the rooms trained on never had);
    6. ``photometric_strength`` > 0: :func:`photometric` (another camera's look).

    Only the color changes in 4 to 6. Returns ``(sample, intrinsics)`` (None where ``intrinsics`` is None).
    """
    out, K = dict(sample), intrinsics
    if roll_deg > 0 and rng.random() < 0.5:
        out, K = roll(out, K, rng.uniform(-roll_deg, roll_deg))
    if crop_size is not None:
        out, K = random_crop(out, K, crop_size, rng)
    if hflip_p > 0 and rng.random() < hflip_p:
        out, K = hflip(out, K)
    if jitter > 0:
        out["color"] = color_jitter(out["color"], rng, brightness=jitter, contrast=jitter, saturation=jitter)
    if hue_p > 0 and rng.random() < hue_p:
        out["color"] = hue_rotate(out["color"], rng.uniform(-180.0, 180.0))
    if photometric_strength > 0:
        out["color"] = photometric(out["color"], rng, strength=photometric_strength)
    return out, K
