"""Network input encodings and the network's working size (numpy in, numpy out; no training code)."""
from __future__ import annotations

import cv2
import numpy as np

from ..errors import InputError
from .config import COLOR_INPUTS, ModelConfig


def check_color(color, *, name: str = "color") -> np.ndarray:
    """Check an (H, W, 3) uint8 RGB image."""
    arr = np.asarray(color)
    if arr.ndim != 3 or arr.shape[2] != 3 or arr.dtype != np.uint8:
        raise InputError(f"{name} must be an (H, W, 3) uint8 RGB image, got shape {arr.shape} dtype {arr.dtype}")
    if arr.shape[0] < 1 or arr.shape[1] < 1:
        raise InputError(f"{name} is empty (shape {arr.shape})")
    return arr


def check_color_batch(colors, *, name: str = "colors") -> np.ndarray:
    """Check a (B, H, W, 3) uint8 RGB batch of one frame size, B >= 1; InputError naming the problem (a list of
    frames of different sizes included)."""
    try:
        arr = np.asarray(colors)
    except ValueError:  # numpy on a list of frames of different sizes
        raise InputError(f"{name}: a batch's frames must share one size (predict them one by one)") from None
    if arr.ndim != 4:
        raise InputError(f"{name} must be (B, H, W, 3), got shape {arr.shape}")
    if arr.shape[0] == 0:
        raise InputError(f"{name}: an empty batch (B = 0), nothing to predict")
    check_color(arr[0], name=f"{name}[0]")
    return arr


def raw_normal_input(depth, intrinsics, size_hw: tuple[int, int]) -> np.ndarray:
    """The normals of the raw depth as the "color+rawnormals" network sees them, at its size ``size_hw``.

    Args:
        depth: (H, W) float32 metres, 0 = missing.
        intrinsics: Intrinsics or (fx, fy, cx, cy) of the (H, W) depth, pixels.
        size_hw: (h, w) the network runs at (depth resized nearest, intrinsics scaled with it).

    Returns:
        (h, w, 3) float32 unit normals (OpenCV camera frame) of the 5x5-median-filtered depth; 0 at missing
        pixels, at depth jumps and within 1 px of either (the same rules as scene adaptation's targets).
    """
    from .raw_targets import raw_depth_targets

    return raw_depth_targets(depth, intrinsics, size_hw, hole_margin_px=1).normals


def encode_input(color, depth=None, *, inputs: str = "color", raw_normals=None) -> np.ndarray:
    """The network input for one image.

    Args:
        color: (H, W, 3) uint8 RGB (needed for inputs "color", "both" and "color+rawnormals").
        depth: (H, W) float metres, 0 = missing (needed for inputs "depth" and "both").
        inputs: "color" -> RGB in [0, 1] minus 0.5 (3 ch, no std scaling, as the original);
            "depth" -> (depth in metres, valid mask) (2 ch); "both" -> color then depth (5 ch);
            "color+rawnormals" -> color, the raw depth's normals and their mask (7 ch).
        raw_normals: (H, W, 3) float32, 0 = none (:func:`raw_normal_input`); needed for "color+rawnormals".

    Returns:
        (C, H, W) float32.
    """
    chans = []
    if inputs in COLOR_INPUTS:
        if color is None:
            raise InputError(f"color is required for a network with inputs={inputs!r}")
        c = check_color(color)
        chans.append(np.moveaxis(c.astype(np.float32) / 255.0 - 0.5, 2, 0))
    if inputs in ("depth", "both"):
        if depth is None:
            raise InputError(f"depth is required for a network with inputs={inputs!r}")
        d = np.asarray(depth, dtype=np.float32)
        if d.ndim != 2:
            raise InputError(f"depth must be (H, W) metres, got shape {d.shape}")
        if chans and d.shape != chans[0].shape[1:]:
            raise InputError(f"depth is {d.shape} but color is {chans[0].shape[1:]}")
        chans.append(np.stack([d, (d > 0).astype(np.float32)]))
    if inputs == "color+rawnormals":
        if raw_normals is None:
            raise InputError("raw_normals are required for a network with inputs='color+rawnormals'")
        n = np.asarray(raw_normals, dtype=np.float32)
        if n.shape != chans[0].shape[1:] + (3,):
            raise InputError(f"raw_normals must be (H, W, 3) = {chans[0].shape[1:] + (3,)}, got {n.shape}")
        chans.append(np.moveaxis(n, 2, 0))
        chans.append((np.abs(n).sum(-1) > 0).astype(np.float32)[None])
    if not chans:
        raise InputError(f"unknown inputs {inputs!r}")
    return np.ascontiguousarray(np.concatenate(chans, 0))


#: The network's input holds at most this many times native_width² pixels: a tall, narrow image (8 x 1000) run
#: at the native width would be 320 x 40000 (GBs of activations for 8,000 pixels); it runs narrower instead.
#: Every image up to 1:2 (portrait) keeps the native width.
MAX_AREA_FACTOR = 2.0


def native_size(height: int, width: int, config: ModelConfig, *, net_width: int | None = None) -> tuple[int, int]:
    """(height, width) the network runs at for an input image of height x width: width =
    config.native_width (or ``net_width``, a multiple of 2**levels: scene adaptation's steps), height scaled to
    keep the aspect ratio and rounded to a multiple of 2**levels; for images taller than 2:1 the width shrinks
    (in multiples of 2**levels) so that the area stays within :data:`MAX_AREA_FACTOR` x width².

    >>> cfg = ModelConfig(native_width=320)
    >>> native_size(240, 320, cfg), native_size(640, 320, cfg), native_size(1000, 8, cfg)
    ((240, 320), (640, 320), (4000, 32))
    """
    m = config.multiple
    w = config.native_width if net_width is None else int(net_width)
    if w < m or w % m:
        raise InputError(f"the network's width must be a positive multiple of {m}, got {w}")
    h = max(m, int(round(height * w / width / m)) * m)
    limit = MAX_AREA_FACTOR * w * w
    if h * w > limit:
        w = max(m, int(w * (limit / (h * w)) ** 0.5) // m * m)
        h = max(m, int(round(height * w / width / m)) * m)
    return h, w


def resize_color(color: np.ndarray, size_hw: tuple[int, int]) -> np.ndarray:
    """Bilinear resize of an (H, W, 3) uint8 image to size_hw = (height, width)."""
    if color.shape[:2] == tuple(size_hw):
        return color
    return cv2.resize(color, (size_hw[1], size_hw[0]), interpolation=cv2.INTER_LINEAR)


def resize_depth(depth: np.ndarray, size_hw: tuple[int, int]) -> np.ndarray:
    """Nearest-neighbour resize of an (H, W) depth map (holes stay holes): the pixel-centre rule
    (INTER_NEAREST_EXACT) of depthfill.geometry.resize_with_intrinsics, which made the training data, so a
    network sees its depth where it saw it in training (OpenCV's INTER_NEAREST is half a pixel off)."""
    if depth.shape[:2] == tuple(size_hw):
        return depth
    return cv2.resize(depth, (size_hw[1], size_hw[0]), interpolation=cv2.INTER_NEAREST_EXACT)


def decode_outputs(out: dict, hw: tuple[int, int], HW: tuple[int, int]) -> dict[str, np.ndarray]:
    """One frame's raw network outputs as the predictors return them, at the input size.

    Args:
        out: {head: (C, h, w) float array} ("normals", "boundaries" = logits, or "boundary_probs" = their
            softmax over C already taken, "depth", "derivatives").
        hw: (h, w) the network ran at; HW: (H, W) of the input frame (bilinear resize when they differ).

    Returns:
        {"normals": (H, W, 3) float32 unit vectors, "boundary_probs": (H, W, 3) float32 softmax summing to 1,
        "depth": (H, W) float32, "derivatives": (H, W, 8) float32 per input pixel step}, for the heads present.
    """
    (h, w), (H, W) = hw, HW
    resized = (h, w) != (H, W)
    result: dict[str, np.ndarray] = {}
    for name, y in out.items():
        y = np.asarray(y, dtype=np.float32)
        if name == "boundaries":  # softmax over the 3 planes, plane by plane (a reduction over axis 0 of a
            # channels-last array is strided, 3-4x slower)
            m = np.maximum(np.maximum(y[0], y[1]), y[2])
            y = np.exp(y - m)
            y /= y[0] + y[1] + y[2]
            name = "boundary_probs"
        arr = np.ascontiguousarray(y.transpose(1, 2, 0), dtype=np.float32)
        if resized:
            arr = cv2.resize(arr, (W, H), interpolation=cv2.INTER_LINEAR)
            if arr.ndim == 2:
                arr = arr[..., None]
        # the network's normals are unit and its softmax sums to 1: only interpolation needs renormalising
        if name == "normals":
            if resized:
                arr /= np.maximum(np.sqrt(np.einsum("ijk,ijk->ij", arr, arr)), 1e-6)[..., None]
            result["normals"] = arr
        elif name == "boundary_probs":
            if resized:
                arr /= np.maximum(arr[..., 0] + arr[..., 1] + arr[..., 2], 1e-6)[..., None]
            result["boundary_probs"] = arr
        elif name == "depth":
            result["depth"] = arr[..., 0]
        else:  # derivatives: metres per network pixel step -> per input pixel step
            result["derivatives"] = arr * np.float32(w / W)
    return result


def predict_frame(predictor, color, depth, intrinsics) -> dict[str, np.ndarray]:
    """``predictor.predict(color, depth)``, with ``intrinsics=`` added where the network needs them (inputs
    "color+rawnormals"), so that duck-typed predictors with ``predict(color, depth)`` keep working."""
    if getattr(getattr(predictor, "config", None), "uses_raw_normals", False):
        return predictor.predict(color, depth, intrinsics=intrinsics)
    return predictor.predict(color, depth)
