"""Pinhole camera geometry: rays, back-projection, and every change of intrinsics (resize, crop, flip).

Every function that changes the image grid returns the new image *and* the new intrinsics together, so
the two can never drift apart. Pixel centres sit at integer coordinates (OpenCV); resizing by s maps
image coordinate x to s (x + 0.5) - 0.5.
"""
from __future__ import annotations

import numpy as np

from .._checks import as_depth, check_pixel_pair
from ..errors import InputError
from ..types import Intrinsics, as_intrinsics


def pixel_rays(height: int, width: int, intrinsics) -> np.ndarray:
    """(H, W, 3) float64 rays ((u - cx) / fx, (v - cy) / fy, 1) in the OpenCV frame; point = depth * ray.
    Intrinsics stated for another size are fitted to (width, height) by :func:`fit_intrinsics` (rescaled, or an
    InputError for another aspect ratio)."""
    K = fit_intrinsics(intrinsics, int(width), int(height))
    u = (np.arange(width, dtype=np.float64) - K.cx) / K.fx
    v = (np.arange(height, dtype=np.float64) - K.cy) / K.fy
    rays = np.empty((height, width, 3))
    rays[..., 0] = u[None, :]
    rays[..., 1] = v[:, None]
    rays[..., 2] = 1.0
    return rays


def backproject(depth, intrinsics) -> np.ndarray:
    """Back-project (H, W) z-depth in metres to (H, W, 3) float32 OpenCV camera points (metres).
    Missing pixels (depth 0) give (0, 0, 0). Intrinsics of another stated size: :func:`fit_intrinsics`."""
    d = as_depth(depth)
    return (pixel_rays(*d.shape, intrinsics) * d[..., None]).astype(np.float32)


def project(points: np.ndarray, intrinsics) -> np.ndarray:
    """(N, 3) OpenCV camera points to (N, 2) pixel coordinates (u, v); points need z > 0."""
    K = as_intrinsics(intrinsics)
    p = np.asarray(points, dtype=np.float64)
    z = p[:, 2]
    return np.stack([K.fx * p[:, 0] / z + K.cx, K.fy * p[:, 1] / z + K.cy], axis=1)


def scale_intrinsics(intrinsics, width: int, height: int) -> Intrinsics:
    """Intrinsics of the same camera for an image resized to width x height (needs the source size)."""
    K = as_intrinsics(intrinsics)
    if not (K.width and K.height):
        raise InputError("scale_intrinsics needs intrinsics with width and height stated")
    sx, sy = width / K.width, height / K.height
    return Intrinsics(K.fx * sx, K.fy * sy, sx * (K.cx + 0.5) - 0.5, sy * (K.cy + 0.5) - 0.5, width, height)


#: Largest difference of aspect ratios (width / height) that :func:`fit_intrinsics` takes for a resized image.
ASPECT_TOLERANCE = 0.02


def same_aspect(size_a: tuple[int, int], size_b: tuple[int, int], *, tol: float = ASPECT_TOLERANCE) -> bool:
    """Whether two (width, height) sizes have one aspect ratio: their width / height ratios differ by at most
    ``tol`` (absolute).

    >>> same_aspect((640, 480), (320, 240)), same_aspect((640, 480), (640, 360))
    (True, False)
    """
    return abs(size_a[0] / size_a[1] - size_b[0] / size_b[1]) <= tol


def fit_intrinsics(intrinsics, width: int, height: int, *, aspect_tol: float = ASPECT_TOLERANCE,
                   what: str = "the image") -> Intrinsics:
    """The intrinsics for a ``width`` x ``height`` image: the one rule for intrinsics stated for another size.

    - No size stated (width = height = 0): the intrinsics are taken to be this image's, with the size stated.
    - The same size: unchanged.
    - Another size of the same aspect (the width / height ratios differ by at most ``aspect_tol``, an absolute
      difference: 0.02 takes 640x480 intrinsics for a 320x240 or 1296x968 image, not for 640x400): the image
      is taken to be a resized one and the intrinsics are rescaled (:func:`scale_intrinsics`).
    - Another aspect ratio (a crop, or another camera): InputError naming both sizes.

    ``complete()``, ``Completer``, the ``complete`` command, the folder layouts' defaults and the rig's color
    camera all go through it, so the Python API and the command line accept the same intrinsics.

    Args:
        intrinsics: anything :func:`depthfill.as_intrinsics` takes, pixels.
        width, height: the image size, pixels.
        aspect_tol: the largest difference of the width / height ratios taken as the same aspect.
        what: the image's name in the error message.

    Returns:
        Intrinsics with ``width`` and ``height`` stated.

    >>> K = Intrinsics(585.0, 585.0, 320.0, 240.0, 640, 480)
    >>> fit_intrinsics(K, 320, 240)
    Intrinsics(fx=292.5, fy=292.5, cx=159.75, cy=119.75, width=320, height=240)
    >>> fit_intrinsics(Intrinsics(585.0, 585.0, 320.0, 240.0), 640, 480) == K
    True
    >>> fit_intrinsics(K, 640, 400)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    depthfill.errors.InputError: the intrinsics are for 640x480 images but the image is 640x400 (another ...
    """
    K = as_intrinsics(intrinsics)
    w, h = int(width), int(height)
    if w <= 0 or h <= 0:
        raise InputError(f"fit_intrinsics: the image size must be positive, got {width}x{height}")
    if not (K.width and K.height):  # no size stated (or one side only, which must agree)
        if (K.width and K.width != w) or (K.height and K.height != h):
            raise InputError(f"the intrinsics state only part of their image size ({K.width}x{K.height}) and "
                             f"{what} is {w}x{h}: state both or neither")
        return K.with_size(w, h)
    if (K.width, K.height) == (w, h):
        return K
    if not same_aspect((K.width, K.height), (w, h), tol=aspect_tol):
        raise InputError(f"the intrinsics are for {K.width}x{K.height} images but {what} is {w}x{h} (another "
                         "aspect ratio): give intrinsics for this resolution (on the command line --intrinsics "
                         "FX,FY,CX,CY or --intrinsics-json)")
    return scale_intrinsics(K, w, h)


_INTERP = {"nearest": 0, "bilinear": 1, "area": 3}


def resize_with_intrinsics(image: np.ndarray, intrinsics, size: tuple[int, int], *,
                           interpolation: str = "bilinear") -> tuple[np.ndarray, Intrinsics]:
    """Resize an (H, W[, C]) image to ``size`` = (width, height) and rescale the intrinsics to match.

    Args:
        image: (H, W) or (H, W, C) array.
        intrinsics: for the input image (unsized: the image's; stated for another size: rescaled to it by
            :func:`fit_intrinsics`, or an InputError for another aspect ratio).
        size: (width, height) of the output in pixels (a pair of whole numbers).
        interpolation: "nearest" (use for depth with holes and for labels), "bilinear" or "area".

    Returns:
        (resized image, new Intrinsics with width/height set).
    """
    import cv2

    image = np.asarray(image)
    if image.ndim not in (2, 3):
        raise InputError(f"image must be (H, W) or (H, W, C), got shape {image.shape}")
    if interpolation not in _INTERP:
        raise InputError(f"interpolation must be one of {sorted(_INTERP)}, got {interpolation!r}")
    w, h = check_pixel_pair(size, "size (width, height)")
    K = fit_intrinsics(intrinsics, image.shape[1], image.shape[0])
    newK = scale_intrinsics(K, w, h)
    if (w, h) == (image.shape[1], image.shape[0]):
        return image.copy(), newK
    flag = {"nearest": cv2.INTER_NEAREST_EXACT, "bilinear": cv2.INTER_LINEAR, "area": cv2.INTER_AREA}[interpolation]
    src = image
    if image.dtype == bool or image.dtype == np.int64:
        src = image.astype(np.uint8 if image.dtype == bool else np.float64)
    if src.ndim == 3 and src.shape[2] > 4:
        out = np.stack([cv2.resize(src[..., c], (w, h), interpolation=flag) for c in range(src.shape[2])], -1)
    else:
        out = cv2.resize(src, (w, h), interpolation=flag)
        if src.ndim == 3 and out.ndim == 2:
            out = out[..., None]
    return out.astype(image.dtype), newK


def crop_with_intrinsics(image: np.ndarray, intrinsics, box: tuple[int, int, int, int]
                         ) -> tuple[np.ndarray, Intrinsics]:
    """Crop ``box`` = (left, top, width, height) pixels; the principal point shifts by (left, top). Intrinsics
    of another stated size are first fitted to the image (:func:`fit_intrinsics`)."""
    image = np.asarray(image)
    try:
        x0, y0, w, h = (int(b) for b in box)
    except (TypeError, ValueError):
        raise InputError(f"crop box must be (left, top, width, height) in pixels, got {box!r}") from None
    if x0 < 0 or y0 < 0 or w <= 0 or h <= 0 or x0 + w > image.shape[1] or y0 + h > image.shape[0]:
        raise InputError(f"crop box {box} does not fit an image of {image.shape[1]}x{image.shape[0]}")
    K = fit_intrinsics(intrinsics, image.shape[1], image.shape[0])
    return image[y0:y0 + h, x0:x0 + w].copy(), Intrinsics(K.fx, K.fy, K.cx - x0, K.cy - y0, w, h)


def flip_with_intrinsics(image: np.ndarray, intrinsics) -> tuple[np.ndarray, Intrinsics]:
    """Mirror left-right: column u -> W - 1 - u, so cx -> W - 1 - cx.

    Normals in a flipped image must have their x component negated (see depthfill.geometry.normals). Intrinsics
    of another stated size are first fitted to the image (:func:`fit_intrinsics`)."""
    image = np.asarray(image)
    W = image.shape[1]
    K = fit_intrinsics(intrinsics, W, image.shape[0])
    return image[:, ::-1].copy(), Intrinsics(K.fx, K.fy, W - 1 - K.cx, K.cy, W, image.shape[0])


def shift_intrinsics(intrinsics, dx: float, dy: float) -> Intrinsics:
    """The camera whose image is this camera's image moved by (dx, dy) pixels (+x right, +y down): the
    principal point moves with it, cx + dx, cy + dy. For a render, the same as a small rotation of the camera."""
    K = as_intrinsics(intrinsics)
    return Intrinsics(K.fx, K.fy, K.cx + float(dx), K.cy + float(dy), K.width, K.height)


#: World up axes by name: TUM's motion-capture world has z up.
UP_AXES = {"x": (1.0, 0.0, 0.0), "y": (0.0, 1.0, 0.0), "-y": (0.0, -1.0, 0.0), "z": (0.0, 0.0, 1.0)}


def up_vector(up) -> np.ndarray:
    """The world's up direction as a unit (3,) float64 vector: a name of :data:`UP_AXES` or any 3-vector."""
    if isinstance(up, str):
        if up not in UP_AXES:
            raise InputError(f"unknown up axis {up!r} (one of {', '.join(UP_AXES)} or a 3-vector)")
        return np.asarray(UP_AXES[up], np.float64)
    u = np.asarray(up, np.float64).reshape(-1)
    n = float(np.linalg.norm(u)) if u.shape == (3,) else 0.0
    if not np.isfinite(n) or n == 0:
        raise InputError(f"an up direction must be a non-zero 3-vector, got {up!r}")
    return u / n


def camera_roll_deg(cam_to_world: np.ndarray, up_world) -> float:
    """The camera's roll about its optical axis, degrees in (-180, 180]: the angle of the world's up direction in
    the image plane from the image's up (-y, OpenCV camera frame), positive when up leans towards +x (image right).

    Args:
        cam_to_world: (4, 4) or (3, 3) camera-to-world pose (OpenCV camera frame: x right, y down, z forward).
        up_world: the world's up direction (:func:`up_vector`: "z" for TUM, or a 3-vector).

    Rotating the image by this angle counter-clockwise as displayed (``depthfill.data.augment.roll``) turns
    the frame upright. A camera looking straight up or down has no roll (0 returned)."""
    u = np.asarray(cam_to_world, np.float64)[:3, :3].T @ up_vector(up_world)
    if np.hypot(u[0], u[1]) < 1e-9:
        return 0.0
    return float(np.degrees(np.arctan2(u[0], -u[1])))


def warn_unlikely_inputs(raw: np.ndarray, K: Intrinsics) -> None:
    """An InputWarning for inputs that are used as given but are likely mistakes: a principal point outside the
    middle half of the image (real cameras have it within a few percent of the centre; at the corner (W - 0.5,
    H - 0.5) it is the intrinsics of an image twice the size), or a median observed depth beyond
    depthfill.io.depth.PLAUSIBLE_MEDIAN_M (10 m, more than RGB-D sensors measure: millimetres given as metres).
    ``raw``: (H, W) float metres, 0 = missing; ``K``: its intrinsics, pixels. The messages are the same for
    every frame of a sequence, so Python shows each once."""
    from ..errors import warn_input
    from ..io.depth import PLAUSIBLE_MEDIAN_M

    H, W = raw.shape
    # a centred camera of a 2x smaller image: its principal point at (W / 4, H / 4), on the edge of the range below
    half = abs(K.cx + 0.5 - 0.25 * W) <= 0.02 * W and abs(K.cy + 0.5 - 0.25 * H) <= 0.02 * H
    if half or not (0.25 * W <= K.cx + 0.5 <= 0.75 * W and 0.25 * H <= K.cy + 0.5 <= 0.75 * H):
        double = abs(K.cx + 0.5 - W) <= 0.02 * W and abs(K.cy + 0.5 - H) <= 0.02 * H
        state = ("; state the size they belong to (Intrinsics(..., width=, height=), an Open3D intrinsics JSON for "
                 "--intrinsics-json) and they are rescaled")
        warn_input(f"the principal point ({K.cx:g}, {K.cy:g}) is far from the centre of the {W}x{H} image"
                   + (": these look like the intrinsics of a 2x larger image" + state if double else
                      ": these look like the intrinsics of a 2x smaller image" + state if half else
                      ": check the intrinsics (a crop of a larger image is fine)"))
    sample = raw[::4, ::4]  # a median of 1/16 of the pixels: 0.2 ms at 640x480 instead of 4
    sample = sample[sample > 0]
    if sample.size == 0:
        sample = raw[raw > 0]
    if sample.size and float(np.median(sample)) > PLAUSIBLE_MEDIAN_M:
        warn_input(f"raw_depth's median observed depth is beyond {PLAUSIBLE_MEDIAN_M:g} m, more than an RGB-D "
                   "sensor measures: millimetres given as metres? (float depth is metres; give integer units "
                   "with depth_scale=, e.g. 1000 for uint16 millimetres)")
