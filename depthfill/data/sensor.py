"""A depth-sensor model: raw depth (with holes, noise and quantisation) from exact rendered depth.

Failure modes (each can be switched off with its parameter): range limits (near / far, with a soft far
fall-off), grazing incidence, weak infrared return (dark surfaces, far, oblique: one signal-to-threshold
test), specular and transparent surfaces, the projector's (or second camera's) shadow beside occluding
edges, thin structures, dropout at depth edges, clustered random dropout; then depth noise growing with
distance (in the disparity domain, partly spatially correlated), disparity sub-pixel quantisation and
millimetre quantisation. Numpy + OpenCV only.

Side of the shadow: with the projector at ``+baseline`` metres along the camera's x axis (to the right
in the image), a point is shadowed when a nearer surface to its right covers it in the projector's view,
so the shadow band lies on the LEFT of foreground objects, ``fx * baseline * (1/z_fg - 1/z_bg)`` pixels
wide. 7-Scenes' Kinect frames show it there: the background pixels 1-4 px left of a foreground object are
missing 23% of the time, right of it 15% (measured on the rendered 7-Scenes set), so kinect-v1 has
``baseline > 0``.
"""
from __future__ import annotations

import dataclasses

import numpy as np

from .._checks import as_depth
from ..errors import InputError
from ..geometry import normals_from_depth, pixel_rays
from ..types import as_intrinsics


@dataclasses.dataclass(frozen=True)
class SensorModel:
    """Parameters of a simulated active depth sensor. Lengths in metres, angles in degrees, pixel sizes at
    the sensor's native resolution (``native_width``; scaled to the image being simulated).

    Attributes:
        name: preset name.
        min_depth, max_depth: nothing is measured nearer / farther.
        far_falloff: depth is lost with a probability rising linearly from 0 at ``max_depth - far_falloff``
            to 1 at ``max_depth`` (in spatially correlated patches).
        baseline: projector (or second camera) offset along the camera's +x axis; its sign sets the side of
            the shadow (see the module notes). 0 disables shadows.
        shadow_prob: probability that a pixel in the projector's shadow is lost, drawn in stretches of
            ``edge_segment_px`` (1: the exact geometric shadow).
        shadow_min_px: shadow runs (along the image row) narrower than this many native pixels are filled in:
            the block matcher's window bridges them (0: none are).
        grazing_deg, grazing_width_deg: dropout probability 1/2 at incidence ``grazing_deg`` (between the
            viewing ray and the normal), a logistic of width ``grazing_width_deg``; drawn in patches of
            ``grazing_patch_px`` native pixels (0: independently per pixel).
        signal_threshold: a pixel is lost when ``ir_albedo * cos(incidence) / (z / 1 m)^2`` falls below this
            (times a log-normal patch factor ``exp(signal_jitter * g)``): dark, far and oblique surfaces.
        signal_jitter: spread of that threshold (patches).
        specular_dropout: probability of losing a pixel of a fully glossy material (specular = 1), falling
            linearly to 0 at specular = 0.2.
        transparent_dropout: probability of losing a transparent pixel.
        thin_px: structures thinner than about 2 * thin_px + 1 native pixels (nearer than both sides) drop out
            with probability ``thin_prob``.
        edge_px, edge_prob: pixels within ``edge_px`` native pixels of a depth discontinuity drop out with
            probability ``edge_prob``.
        edge_segment_px: correlation length (native pixels) of the edge and shadow dropout: > 0 loses whole
            stretches of an edge band (thin holes elongated along occluding edges, as real structured-light
            sensors show); 0 decides every pixel independently (dotted outlines).
        edge_foreground_only: the edge dropout hits only the near side of a discontinuity (the far side has
            the shadow on one side and measures fine on the other in real Kinect frames).
        blob_fraction: fraction of pixels lost in random clustered patches; blob_px their size; blob_detail the
            weight of a second octave (blob_px / 3) that makes their outlines irregular (0: smooth, round);
            blob_aspect their elongation along the image rows (structured light matches along rows: half of
            the area of 7-Scenes' larger holes lies in components within 15 degrees of horizontal).
        speckle: fraction of isolated single-pixel dropouts.
        min_hole_px: holes (8-connected, all causes together) smaller than this area in native pixels are
            measured after all (0: keep every hole); applied before the noise.
        noise_a, noise_b, noise_z0: axial noise std ``noise_a + noise_b (z - noise_z0)^2`` (metres).
        noise_correlated: share of the noise that is spatially smooth (low-frequency wobble).
        focal_native: focal length at the native resolution (pixels), for disparity quantisation.
        disparity_step: disparity quantum in native pixels (Kinect v1: 1/8); 0 disables.
        depth_unit: final quantisation (metres); 0 disables.
        native_width: native image width in pixels.
    """

    name: str
    min_depth: float = 0.5
    max_depth: float = 6.0
    far_falloff: float = 2.0
    baseline: float = 0.075
    shadow_prob: float = 1.0
    shadow_min_px: float = 0.0
    grazing_deg: float = 80.0
    grazing_width_deg: float = 3.0
    grazing_patch_px: float = 0.0
    signal_threshold: float = 0.004
    signal_jitter: float = 0.5
    specular_dropout: float = 0.35
    transparent_dropout: float = 0.9
    thin_px: int = 2
    thin_prob: float = 0.7
    edge_px: int = 2
    edge_prob: float = 0.4
    edge_segment_px: float = 0.0
    edge_foreground_only: bool = False
    blob_fraction: float = 0.012
    blob_px: float = 24.0
    blob_detail: float = 0.0
    blob_aspect: float = 1.0
    speckle: float = 0.003
    min_hole_px: float = 0.0
    noise_a: float = 0.0012
    noise_b: float = 0.0019
    noise_z0: float = 0.4
    noise_correlated: float = 0.5
    focal_native: float = 580.0
    disparity_step: float = 0.125
    depth_unit: float = 0.001
    native_width: int = 640


SENSOR_PRESETS: dict[str, SensorModel] = {
    # Kinect v1 / PrimeSense structured light (7-Scenes, NYU, TUM): Nguyen et al. 2012 axial noise,
    # 1/8-pixel disparity steps, 7.5 cm baseline, shadow on the left.
    # Calibrated on 7-Scenes (see docs/dataset.md): holes come as thin stretches along occluding edges (their near
    # side) and the shadow (not dotted outlines), soft grazing loss in patches, irregular patches elongated along
    # the rows, almost no tiny holes.
    "kinect-v1": SensorModel(name="kinect-v1", shadow_prob=0.35, shadow_min_px=2.0, grazing_deg=84.0,
                             grazing_width_deg=6.0, grazing_patch_px=16.0, signal_threshold=0.005, edge_px=3,
                             edge_prob=0.15, edge_segment_px=24.0, edge_foreground_only=True, blob_fraction=0.045,
                             blob_px=48.0, blob_detail=0.5, blob_aspect=6.0, speckle=0.0003, min_hole_px=16.0),
    # Occipital Structure (PrimeSense-like, shorter range).
    "structure": SensorModel(name="structure", min_depth=0.4, max_depth=3.8, far_falloff=1.0, baseline=0.065,
                             signal_threshold=0.014, focal_native=570.0, noise_a=0.0015, noise_b=0.0022),
    # RealSense D4xx active stereo: nearer range, longer reach, more noise, fewer dark-surface holes (passive
    # texture still matches), left-camera occlusion band (the second imager is to the right).
    "realsense-d4xx": SensorModel(name="realsense-d4xx", min_depth=0.28, max_depth=6.0, far_falloff=2.5,
                                  baseline=0.05, grazing_deg=75.0, signal_threshold=0.006, specular_dropout=0.5,
                                  thin_px=1, edge_px=2, edge_prob=0.5, blob_fraction=0.04, speckle=0.01,
                                  noise_a=0.001, noise_b=0.004, noise_z0=0.0, noise_correlated=0.4,
                                  focal_native=615.0, disparity_step=0.08, native_width=640),
}


def sensor_preset(name: str) -> SensorModel:
    """The preset called ``name`` (kinect-v1, realsense-d4xx, structure)."""
    try:
        return SENSOR_PRESETS[name]
    except KeyError:
        raise InputError(f"unknown sensor {name!r}; known: {', '.join(sorted(SENSOR_PRESETS))}") from None


def smooth_field(shape: tuple[int, int], scale_px: float, rng: np.random.Generator, *,
                 aspect: float = 1.0) -> np.ndarray:
    """(H, W) float32 spatially smooth standard-normal field with correlation length ~``scale_px`` pixels
    (``scale_px * sqrt(aspect)`` along rows and ``scale_px / sqrt(aspect)`` along columns)."""
    import cv2

    H, W = shape
    sx = max(scale_px * np.sqrt(aspect), 1.0)
    sy = max(scale_px / np.sqrt(aspect), 1.0)
    h = max(2, int(np.ceil(H / sy)) + 1)
    w = max(2, int(np.ceil(W / sx)) + 1)
    g = rng.standard_normal((h, w)).astype(np.float32)
    f = cv2.resize(g, (W, H), interpolation=cv2.INTER_CUBIC)
    sd = float(f.std())
    return (f - f.mean()) / (sd if sd > 1e-6 else 1.0)


def _uniform_field(shape, scale_px, rng) -> np.ndarray:
    from scipy.special import ndtr

    return ndtr(smooth_field(shape, scale_px, rng)).astype(np.float32)


def projector_shadow(depth: np.ndarray, fx: float, baseline: float) -> np.ndarray:
    """(H, W) bool: pixels the projector at ``baseline`` metres along camera +x cannot see.

    Args:
        depth: (H, W) metres, 0 = none (ignored: treated as infinitely far, so it shadows nothing).
        fx: focal length of this image in pixels.
        baseline: signed projector offset along +x, metres (0: no shadow).

    Notes:
        In rectified coordinates a point at column u and depth z appears in the projector at
        ``u_p = u - fx * baseline / z``. For baseline > 0 a pixel is occluded from the projector when some
        pixel to its right on the same row has a smaller ``u_p`` (the visibility order is violated); the
        mirror image for baseline < 0.
    """
    d = np.asarray(depth, np.float64)
    if baseline == 0:
        return np.zeros(d.shape, bool)
    with np.errstate(divide="ignore"):
        up = np.where(d > 0, np.arange(d.shape[1])[None, :] - fx * baseline / np.where(d > 0, d, 1.0), np.inf)
    if baseline < 0:
        up = -up[:, ::-1]  # mirror: now the same test as baseline > 0
    # min over pixels strictly to the right
    rmin = np.minimum.accumulate(up[:, ::-1], axis=1)[:, ::-1]
    right = np.concatenate([rmin[:, 1:], np.full((d.shape[0], 1), np.inf)], axis=1)
    shadow = (up > right + 1e-9) & np.isfinite(up)
    if baseline < 0:
        shadow = shadow[:, ::-1]
    return shadow & (d > 0)


def _depth_edges(d: np.ndarray, rel: float = 0.05) -> np.ndarray:
    from ..geometry import depth_jump_mask

    return depth_jump_mask(d, rel_jump=rel, abs_jump=0.01)


def _thin(d: np.ndarray, labels: np.ndarray, k: int) -> np.ndarray:
    """Pixels whose object spans fewer than ~2k+1 pixels across, in front of both sides (rows or columns)."""
    H, W = d.shape
    out = np.zeros((H, W), bool)
    if k <= 0:
        return out
    pad_l = np.pad(labels, k, mode="edge")
    pad_d = np.pad(d, k, mode="edge")
    c = (slice(k, k + H), slice(k, k + W))
    for dy, dx in ((0, k), (k, 0)):
        s1 = (slice(k - dy, k - dy + H), slice(k - dx, k - dx + W))
        s2 = (slice(k + dy, k + dy + H), slice(k + dx, k + dx + W))
        l1, l2 = pad_l[s1], pad_l[s2]
        d1, d2 = pad_d[s1], pad_d[s2]
        lc = pad_l[c]
        out |= (l1 != lc) & (l2 != lc) & (d1 > d + 0.03) & (d2 > d + 0.03)
    return out & (d > 0)


def _row_run_lengths(mask: np.ndarray) -> np.ndarray:
    """(H, W) int: for each True pixel the length of its run of True pixels along the row; 0 elsewhere."""
    H, W = mask.shape
    m = np.zeros((H, W + 1), bool)
    m[:, :W] = mask
    flat = m.reshape(-1)
    starts = flat & ~np.concatenate([[False], flat[:-1]])
    run = np.cumsum(starts) * flat
    lengths = np.bincount(run)
    lengths[0] = 0
    return lengths[run].reshape(H, W + 1)[:, :W]


def simulate_raw_depth(depth, intrinsics, *, sensor: SensorModel | str = "kinect-v1", rng: np.random.Generator,
                       normals=None, ir_albedo=None, specular=None, transparent=None, object_ids=None,
                       return_reasons: bool = False):
    """Simulate what a depth sensor measures of a scene whose exact depth is ``depth``.

    Args:
        depth: (H, W) float metres, exact z-depth, 0 = no surface.
        intrinsics: of the image (its fx scales the pixel sizes from the sensor's native resolution).
        sensor: a SensorModel or a preset name.
        rng: numpy Generator (all randomness; same seed, same output).
        normals: (H, W, 3) camera-frame unit normals (OpenCV); default: estimated from ``depth``.
        ir_albedo: (H, W) infrared reflectance in [0, 1]; default 0.6 everywhere.
        specular: (H, W) specular reflectance in [0, 1]; default 0.
        transparent: (H, W) bool; default none.
        object_ids: (H, W) int labels for the thin-structure test; default: that test is skipped.
        return_reasons: also return a dict of (H, W) bool masks, one per failure mode (a pixel may be in
            several).

    Returns:
        raw: (H, W) float32 metres, 0 = missing; and the reasons dict when asked.

    Notes:
        The stages draw from ``rng`` in a fixed order (surface failures, then edge failures, then random
        dropout, then noise), so a seed gives the same raw depth.
    """
    S = sensor_preset(sensor) if isinstance(sensor, str) else sensor
    d = as_depth(depth).astype(np.float32, copy=False)
    K = as_intrinsics(intrinsics)
    px = d.shape[1] / float(S.native_width)  # image pixels per native pixel
    blob = max(S.blob_px * px, 2.0)
    cos_inc, alb, spec, trans = _surface(d, K, normals, ir_albedo, specular, transparent)
    reasons = _surface_failures(S, d, cos_inc, alb, spec, trans, px=px, blob=blob, rng=rng)
    reasons.update(_edge_failures(S, d, K, object_ids, px=px, rng=rng))
    reasons["random"] = _random_dropout(S, d, blob=blob, rng=rng)
    lost = _lost(reasons, S, px=px)
    raw = _measured(S, d, lost, blob=blob, rng=rng)
    if return_reasons:
        return raw, reasons
    return raw


def _coin(rng: np.random.Generator, shape: tuple[int, ...], p) -> np.ndarray:
    """Independent per-pixel draws: True with probability ``p`` (a number or an array of ``shape``)."""
    return rng.random(shape, dtype=np.float32) < p


def _surface(d: np.ndarray, K, normals, ir_albedo, specular, transparent):
    """The checked surface properties: (cosine of the incidence angle, IR albedo, specular, transparent), (H, W)
    each."""
    H, W = d.shape
    if normals is None:
        normals = normals_from_depth(d, K)
    n = np.asarray(normals, np.float32)
    if n.shape != (H, W, 3):
        raise InputError(f"normals must be ({H}, {W}, 3), got {n.shape}")
    rays = pixel_rays(H, W, K).astype(np.float32)
    rays /= np.sqrt(np.einsum("...i,...i->...", rays, rays))[..., None]
    cos_inc = np.clip(-np.einsum("...i,...i->...", n, rays), 0.0, 1.0)
    cos_inc = np.where(np.any(n != 0, axis=-1), cos_inc, np.float32(1.0))
    alb = np.full((H, W), 0.6, np.float32) if ir_albedo is None else np.asarray(ir_albedo, np.float32)
    spec = np.zeros((H, W), np.float32) if specular is None else np.asarray(specular, np.float32)
    trans = np.zeros((H, W), bool) if transparent is None else np.asarray(transparent, bool)
    for nm, arr in (("ir_albedo", alb), ("specular", spec), ("transparent", trans)):
        if arr.shape != (H, W):
            raise InputError(f"{nm} must be ({H}, {W}), got {arr.shape}")
    return cos_inc, alb, spec, trans


def _surface_failures(S: SensorModel, d, cos_inc, alb, spec, trans, *, px: float, blob: float,
                      rng: np.random.Generator) -> dict[str, np.ndarray]:
    """Where a surface returns no usable pattern: range, grazing incidence, weak return, gloss, glass."""
    shape = d.shape
    valid = d > 0
    reasons: dict[str, np.ndarray] = {}
    reasons["range"] = valid & ((d < S.min_depth) | (d > S.max_depth))
    if S.far_falloff > 0:
        p_far = np.clip((d - (S.max_depth - S.far_falloff)) / S.far_falloff, 0, 1)
        reasons["range"] |= valid & (_uniform_field(shape, blob, rng) < p_far)
    # logistic in the incidence angle (degrees)
    inc = np.degrees(np.arccos(cos_inc))
    z = np.clip((inc - np.float32(S.grazing_deg)) / np.float32(max(S.grazing_width_deg, 1e-3)), -60, 60)
    p_graze = 1.0 / (1.0 + np.exp(-z))
    if S.grazing_patch_px > 0:  # in small patches (grazing surfaces lose depth in streaks, not in dots)
        reasons["grazing"] = valid & (_uniform_field(shape, S.grazing_patch_px * px, rng) < p_graze)
    else:
        reasons["grazing"] = valid & _coin(rng, shape, p_graze)
    signal = alb * cos_inc / np.maximum(d, np.float32(1e-3)) ** 2
    thr = np.float32(S.signal_threshold) * np.exp(np.float32(S.signal_jitter) * smooth_field(shape, blob, rng))
    reasons["dark"] = valid & (signal < thr)
    # only clearly glossy materials (specular > 0.2) lose the pattern
    p_spec = S.specular_dropout * np.clip((spec - 0.2) / 0.8, 0, 1)
    reasons["specular"] = valid & (_uniform_field(shape, blob * 0.5, rng) < p_spec)
    reasons["transparent"] = valid & trans & _coin(rng, shape, S.transparent_dropout)
    return reasons


def _edge_failures(S: SensorModel, d, K, object_ids, *, px: float, rng: np.random.Generator) -> dict[str, np.ndarray]:
    """Losses at occluding edges: the projector's shadow, thin structures, the band along depth edges. The
    shadow and the edge band fail in the same stretches (one smooth field)."""
    shape = d.shape
    valid = d > 0
    reasons: dict[str, np.ndarray] = {}
    seg = _uniform_field(shape, S.edge_segment_px * px, rng) if S.edge_segment_px > 0 else None
    shadow = projector_shadow(d, K.fx, S.baseline)
    if S.shadow_min_px > 0 and shadow.any():
        shadow &= _row_run_lengths(shadow) >= S.shadow_min_px * px
    if S.shadow_prob < 1:
        shadow &= (seg if seg is not None else rng.random(shape, dtype=np.float32)) < S.shadow_prob
    reasons["shadow"] = shadow
    if object_ids is not None and S.thin_px > 0:
        k = max(1, int(round(S.thin_px * px)))
        reasons["thin"] = _thin(d, np.asarray(object_ids), k) & _coin(rng, shape, S.thin_prob)
    else:
        reasons["thin"] = np.zeros(shape, bool)
    if S.edge_px > 0 and S.edge_prob > 0:
        import cv2

        e = _depth_edges(d).astype(np.uint8)
        r = max(1, int(round(S.edge_px * px)))
        win = np.ones((2 * r + 1, 2 * r + 1), np.uint8)
        e = cv2.dilate(e, win[1:-1, 1:-1]) > 0 if r > 1 else e > 0
        if S.edge_foreground_only:
            # keep the near side: pixels about as near as the nearest surface within r pixels
            far_as = np.where(valid, d, np.float32(1e6))  # missing depth never counts as the near side
            e &= d <= cv2.erode(far_as, win) * np.float32(1.05) + np.float32(0.01)
        # stretches of the band (the same smooth field as the shadow's: a stretch that fails, fails for both)
        drop = seg < S.edge_prob if seg is not None else _coin(rng, shape, S.edge_prob)
        reasons["edge"] = valid & e & drop
    else:
        reasons["edge"] = np.zeros(shape, bool)
    return reasons


def _random_dropout(S: SensorModel, d, *, blob: float, rng: np.random.Generator) -> np.ndarray:
    """Irregular patches (a field of two octaves, blob_px and blob_px / 3, below its blob_fraction quantile) and
    speckle."""
    shape = d.shape
    if S.blob_fraction > 0:
        f = (smooth_field(shape, blob, rng, aspect=S.blob_aspect)
             + np.float32(S.blob_detail) * smooth_field(shape, blob / 3, rng, aspect=S.blob_aspect))
        patches = f < np.quantile(f, S.blob_fraction)
    else:
        patches = np.zeros(shape, bool)
    return (d > 0) & (patches | _coin(rng, shape, S.speckle))


def _lost(reasons: dict[str, np.ndarray], S: SensorModel, *, px: float) -> np.ndarray:
    """The pixels lost to any reason, less holes under ``min_hole_px``, which are also taken out of ``reasons``
    (in place)."""
    lost = np.zeros(reasons["range"].shape, bool)
    for m in reasons.values():
        lost |= m
    if S.min_hole_px > 0 and lost.any():
        # the matcher's window and the firmware's filtering leave almost no tiny holes: measure those again
        import cv2

        nlab, lab, st, _ = cv2.connectedComponentsWithStats(lost.astype(np.uint8), connectivity=8)
        small = st[:, cv2.CC_STAT_AREA] < S.min_hole_px * px * px
        small[0] = False
        refill = small[lab]
        lost &= ~refill
        for m in reasons.values():
            m &= ~refill
    return lost


def _measured(S: SensorModel, d, lost, *, blob: float, rng: np.random.Generator) -> np.ndarray:
    """The depth the sensor reports where it is not ``lost``: noise in the disparity domain (partly spatially
    correlated), sub-pixel disparity steps, the depth unit; (H, W) float32 metres, 0 = missing."""
    shape = d.shape
    # z -> f b / z -> + noise -> quantise -> back (float64: 1/8-px steps at 6 m are 4 cm, but rounding z / 1 mm
    # needs more than float32's 7 digits near the step edges)
    sigma = S.noise_a + S.noise_b * (d - np.float32(S.noise_z0)) ** 2
    g = (np.float32(np.sqrt(S.noise_correlated)) * smooth_field(shape, blob, rng)
         + np.float32(np.sqrt(1 - S.noise_correlated)) * rng.standard_normal(shape, dtype=np.float32))
    z = d.astype(np.float64) + sigma * g
    fb = S.focal_native * abs(S.baseline) if S.baseline else S.focal_native * 0.075
    if S.disparity_step > 0:
        disp = fb / np.maximum(z, 1e-3)
        disp = np.round(disp / S.disparity_step) * S.disparity_step
        z = fb / np.maximum(disp, 1e-6)
    if S.depth_unit > 0:
        z = np.round(z / S.depth_unit) * S.depth_unit
    return np.where((d > 0) & ~lost & (z > 0), z, 0.0).astype(np.float32)
