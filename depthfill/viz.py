"""Pictures: colour-mapped depth with a colour bar, normals as RGB, side-by-side panels (numpy + OpenCV)."""
from __future__ import annotations

import numpy as np


#: The colour of pixels without depth in the depth pictures: a mid grey, which the turbo colour map never takes
#: (its near end is almost black: black holes beside near surfaces were hard to tell apart).
NO_DEPTH_RGB = (128, 128, 128)


def colorize_depth(depth: np.ndarray, *, vmin: float | None = None, vmax: float | None = None) -> np.ndarray:
    """(H, W) metres -> (H, W, 3) uint8 RGB (turbo colour map, vmin blue ... vmax red; default
    :func:`depth_range` of the depth: its 1st and 99th percentiles, at least :data:`MIN_SPAN_M` apart); missing
    pixels (0, NaN, inf) are grey (:data:`NO_DEPTH_RGB`)."""
    import cv2

    d = np.asarray(depth, dtype=np.float64)
    valid = np.isfinite(d) & (d > 0)
    if vmin is None or vmax is None:
        lo, hi = depth_range(d)
        vmin = lo if vmin is None else vmin
        vmax = hi if vmax is None else vmax
    t = np.clip((np.where(valid, d, vmin) - vmin) / max(vmax - vmin, 1e-9), 0, 1)
    rgb = cv2.applyColorMap((t * 255).astype(np.uint8), cv2.COLORMAP_TURBO)[..., ::-1].copy()
    rgb[~valid] = NO_DEPTH_RGB
    return rgb


#: The depth pictures' colour scale spans at least this (metres): a flat scene's millimetre ripples are not
#: stretched over the whole colour map.
MIN_SPAN_M = 0.05


def depth_range(*depths: np.ndarray) -> tuple[float, float]:
    """(vmin, vmax) metres of one colour scale for several depth maps: the 1st and 99th percentiles of their
    valid (finite, > 0) depths together, widened about its centre to at least :data:`MIN_SPAN_M`."""
    vals = np.concatenate([np.asarray(d, np.float64)[np.isfinite(d) & (np.asarray(d) > 0)] for d in depths])
    lo, hi = (float(v) for v in np.percentile(vals, [1, 99])) if vals.size else (0.0, 1.0)
    if hi - lo < MIN_SPAN_M:
        mid = 0.5 * (lo + hi)
        lo, hi = max(0.0, mid - MIN_SPAN_M / 2), mid + MIN_SPAN_M / 2
    return lo, hi


def colorize_normals(normals: np.ndarray) -> np.ndarray:
    """(H, W, 3) OpenCV-frame normals -> uint8 RGB with the usual (x, -y, -z) -> (R, G, B) mapping."""
    n = np.asarray(normals, dtype=np.float64) * np.array([1.0, -1.0, -1.0])
    rgb = ((n + 1) * 0.5 * 255).clip(0, 255).astype(np.uint8)
    rgb[~np.any(np.asarray(normals) != 0, axis=-1)] = 0
    return rgb


def colorize_error(err: np.ndarray, *, vmax: float) -> np.ndarray:
    """(H, W) absolute error (metres) -> uint8 RGB, 0 = black ... vmax = white-hot (NaN = grey)."""
    import cv2

    e = np.nan_to_num(np.asarray(err, dtype=np.float64), nan=-1)
    t = np.clip(e / max(vmax, 1e-12), 0, 1)
    rgb = cv2.applyColorMap((t * 255).astype(np.uint8), cv2.COLORMAP_INFERNO)[..., ::-1].copy()
    rgb[e < 0] = 96
    return rgb


def colorize_confidence(confidence: np.ndarray, underconstrained: np.ndarray | None = None) -> np.ndarray:
    """(H, W, 3) uint8: confidence in [0, 1] as grey (white = observed), underconstrained pixels red."""
    g = np.clip(np.rint(np.asarray(confidence, np.float32) * 255), 0, 255).astype(np.uint8)
    out = np.repeat(g[..., None], 3, axis=2)
    if underconstrained is not None:
        out[np.asarray(underconstrained, bool)] = (255, 0, 0)
    return out


def colour_bar(height: int, vmin: float, vmax: float, *, width: int = 60, unit: str = "m") -> np.ndarray:
    """A vertical turbo colour bar with tick labels, (height, width, 3) uint8."""
    import cv2

    t = np.linspace(1, 0, height)[:, None]
    bar = cv2.applyColorMap((np.repeat(t, 14, 1) * 255).astype(np.uint8), cv2.COLORMAP_TURBO)[..., ::-1]
    out = np.full((height, width, 3), 255, np.uint8)
    out[:, :14] = bar
    span = abs(vmax - vmin)
    digits = 2 if span >= 0.2 else 3 if span >= 0.02 else 4  # the three labels always differ
    for frac in (0.0, 0.5, 1.0):
        y = int(round((1 - frac) * (height - 1)))
        y_text = min(max(y + 4, 10), height - 3)
        cv2.putText(out, f"{vmin + frac * (vmax - vmin):.{digits}f}{unit}", (16, y_text),
                    cv2.FONT_HERSHEY_SIMPLEX, 0.33, (0, 0, 0), 1, cv2.LINE_AA)
    return out


#: Tiles lower than this (pixels) are magnified by a whole factor in :func:`panel`.
MIN_TILE_PX = 160


def panel(images: list[np.ndarray], titles: list[str], *, bar=None, bar_after: int | None = None) -> np.ndarray:
    """Side-by-side (H, W, 3) uint8 images with a title strip above each; an optional colour bar right after
    image ``bar_after`` (0-based; default the last), i.e. beside the tiles whose colours it explains. ``bar``: a
    (vmin, vmax) pair in metres (the depth colour bar, drawn at the panel's height) or a ready (h, w, 3) image."""
    import cv2

    H = max(im.shape[0] for im in images)
    # tiny frames are shown magnified (whole pixels, nearest) so that their titles stay legible; large ones get
    # titles in proportion
    zoom = -(-MIN_TILE_PX // H) if H < MIN_TILE_PX else 1
    H *= zoom
    text_scale = max(1.0, H / 480)
    font, thick = cv2.FONT_HERSHEY_SIMPLEX, 1 if text_scale < 2 else 2
    ims = []
    for im in images:
        if im.ndim == 2:
            im = np.repeat(im[..., None], 3, 2)
        if im.shape[0] != H:
            im = cv2.resize(im, (int(im.shape[1] * H / im.shape[0]), H), interpolation=cv2.INTER_NEAREST)
        ims.append(im)
    top = 0.45 * text_scale

    def fits(text: str, width: int) -> float:  # the font scale (<= top) at which ``text`` fits ``width`` px
        return min(top, top * (width - 8) / max(1, cv2.getTextSize(text, font, top, thick)[0][0]))

    # a title too wide for its tile at a legible size goes on two lines (split before its "(...)"), never cut
    lines = []
    for im, title in zip(ims, titles):
        head, sep, tail = title.partition(" (")
        two = fits(title, im.shape[1]) < 0.32 * text_scale and sep
        lines.append([head, "(" + tail] if two else [title])
    line_h = int(round(14 * text_scale))
    strip_h = int(round((22 if all(len(t) == 1 for t in lines) else 36) * text_scale))
    after = len(ims) - 1 if bar_after is None else int(bar_after)
    if not 0 <= after < len(ims):
        raise ValueError(f"bar_after must index one of the {len(ims)} images, got {bar_after}")
    tiles = []
    for i, (im, text) in enumerate(zip(ims, lines)):
        strip = np.full((strip_h, im.shape[1], 3), 255, np.uint8)
        for k, line in enumerate(text):
            cv2.putText(strip, line, (4, int(round(15 * text_scale)) + line_h * k), font, fits(line, im.shape[1]),
                        (0, 0, 0), thick, cv2.LINE_AA)
        tiles.append(np.concatenate([strip, im], 0))
        tiles.append(np.full((H + strip_h, 4, 3), 255, np.uint8))
        if bar is not None and i == after:
            if isinstance(bar, tuple):
                b = colour_bar(H, float(bar[0]), float(bar[1]))
            else:
                b = cv2.resize(bar, (bar.shape[1], H), interpolation=cv2.INTER_NEAREST)
            tiles.append(np.concatenate([np.full((strip_h, b.shape[1], 3), 255, np.uint8), b], 0))
            tiles.append(np.full((H + strip_h, 8, 3), 255, np.uint8))
    return np.concatenate(tiles, 1)
