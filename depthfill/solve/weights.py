"""Occlusion weights for the tangent term from boundary probabilities."""
from __future__ import annotations

import numpy as np

from ..errors import InputError


def occlusion_weight_from_probabilities(probabilities, *, power: float = 3.0) -> np.ndarray:
    """W = (1 - P_occlusion)^power from (H, W, 3) probabilities (none, occlusion, crease).

    Returns (H, W) float32 in [0, 1]; the paper uses power 3."""
    p = np.asarray(probabilities)
    if p.ndim != 3 or p.shape[2] != 3:
        raise InputError(f"boundary probabilities must be (H, W, 3), got {p.shape}")
    if isinstance(power, bool) or not isinstance(power, (int, float, np.floating, np.integer)) or not (
            np.isfinite(power) and power > 0):
        raise InputError(f"power must be a finite number > 0, got {power!r}")
    # the occlusion channel alone, in float64 (the other two channels are not read or converted)
    w = np.clip(1.0 - p[..., 1].astype(np.float64), 0.0, 1.0)
    if np.isnan(w).any():  # (clip keeps NaN)
        raise InputError(f"boundary probabilities hold {int(np.isnan(w).sum())} NaN occlusion values")
    if power == 3.0:
        return (w * w * w).astype(np.float32)
    return w.__pow__(power).astype(np.float32)


def rim_agreement(raw_depth, predicted_normals, raw_normals, *, rim_px: int = 3) -> tuple[np.ndarray, np.ndarray]:
    """How well the predicted normals agree with the raw depth's normals around each hole.

    Args:
        raw_depth: (H, W) float metres, 0 = missing.
        predicted_normals: (H, W, 3) float unit normals (the network's).
        raw_normals: (H, W, 3) float normals of the observed raw depth, 0 where undefined
            (depthfill.geometry.normals_from_depth).
        rim_px: observed pixels within this many pixels (chessboard distance) of a hole form its rim.

    Returns:
        (labels (H, W) int32: 0 on observed pixels, k = 1..n for the 8-connected holes; angles (n + 1,)
        float64: the median angle in degrees between predicted and raw normals on hole k's rim, NaN for a
        hole whose rim has no raw normal, angles[0] unused).
    """
    import cv2
    import scipy.ndimage as ndi

    raw = np.asarray(raw_depth)
    if raw.ndim != 2:
        raise InputError(f"raw_depth must be (H, W), got {raw.shape}")
    missing = (raw <= 0).astype(np.uint8)
    n, labels = cv2.connectedComponents(missing, connectivity=8)
    labels = labels.astype(np.int32)
    angles = np.full(n, np.nan)
    if n <= 1:
        return labels, angles
    k = 2 * rim_px + 1
    grown = ndi.grey_dilation(labels, size=(k, k))  # the (largest) hole label reaching each pixel
    pn = np.asarray(predicted_normals, np.float64)
    rn = np.asarray(raw_normals, np.float64)
    ok = (missing == 0) & (grown > 0) & (np.abs(rn).sum(-1) > 0)
    cos = np.clip(np.sum(pn[ok] * rn[ok], -1) / np.maximum(np.linalg.norm(pn[ok], axis=-1)
                                                           * np.linalg.norm(rn[ok], axis=-1), 1e-12), -1, 1)
    ang = np.degrees(np.arccos(cos))
    lab = grown[ok]
    if lab.size:
        idx = np.unique(lab)
        angles[idx] = ndi.median(ang, lab, idx)
    return labels, angles


def hole_tangent_scale(raw_depth, predicted_normals, raw_normals, *, base: float = 1.0, rim_px: int = 3,
                       trust_deg: float | None = 20.0, distrust_deg: float = 45.0) -> np.ndarray:
    """A reliability factor for the tangent term: inside each hole ``base`` times a factor from the hole's
    rim agreement (:func:`rim_agreement`): 1 at or below ``trust_deg``, 0 at or above ``distrust_deg``,
    linear between (NaN agreement, no rim normals: 1). Observed pixels next to a hole (8-neighbours) get
    the hole's rim factor too (their tangent residuals reach into it); other observed pixels 1.
    ``trust_deg=None`` skips the rim rule (``base`` on missing pixels alone).

    Where the network's normals disagree with the raw depth around a hole, they are unlikely to be right
    inside it: the solve then leans on the smoothness term there (a factor 0 leaves the hole to the
    data and smoothness terms alone, as the Smooth baseline).

    Returns:
        (H, W) float32 in [0, base], to multiply the occlusion weight W with.
    """
    if not 0 <= base:
        raise InputError(f"hole tangent scale base must be >= 0, got {base}")
    raw = np.asarray(raw_depth)
    scale = np.ones(raw.shape, np.float32)
    missing = raw <= 0
    if trust_deg is None:
        scale[missing] = base
        return scale
    if not 0 <= trust_deg < distrust_deg:
        raise InputError(f"need 0 <= trust_deg < distrust_deg, got {trust_deg}, {distrust_deg}")
    labels, angles = rim_agreement(raw, predicted_normals, raw_normals, rim_px=rim_px)
    f = np.clip((distrust_deg - angles) / (distrust_deg - trust_deg), 0.0, 1.0)
    f = np.where(np.isnan(f), 1.0, f)
    f[0] = 1.0
    import scipy.ndimage as ndi

    near = np.where(missing, labels, ndi.grey_dilation(labels, size=(3, 3)))
    return (f[near] * np.where(missing, base, 1.0)).astype(np.float32)



def border_band_scale(raw_depth, band: float, *, min_observed: float = 0.5) -> np.ndarray:
    """A factor for the tangent term near the image's edge: 0 at the missing pixels of the border band, 1
    everywhere else.

    A hole that reaches the image's edge (the sensor's invalid border columns and rows, or any hole cut by the
    frame) has a rim on one side only: the tangent term extrapolates the normals from that rim with nothing on
    the far side to correct their errors, while the smoothness term continues the rim's depth flat (the
    Smooth baseline's Neumann border). Inside the band the missing pixels are therefore left to the data and
    smoothness terms; observed pixels keep their full tangent weight, so the first missing ring next to the
    rim still follows the rim's normals (measured better than switching those off too; docs/model.md).
    The rule is for dense sensor depth: a frame with fewer than ``min_observed`` of its pixels observed (sparse
    depth, the anchored depth-estimation mode) gets no band, since there the normals are all the solve has.

    Args:
        raw_depth: (H, W) float metres, 0 = missing.
        band: the band's width as a fraction of the image width W, in [0, 0.5): pixel (u, v) lies in the band
            when min(u, W - 1 - u, v, H - 1 - v) < band * W (0.05 at W = 320: 16 pixels on every side). A
            fraction, so the band covers the same part of the scene at any resolution; 0 = no band.
        min_observed: the share of observed pixels (raw > 0) in [0, 1] below which no band is applied
            (Kinect frames: 70-94% observed in the rooms measured).

    Returns:
        (H, W) float32 in {0, 1}, to multiply the occlusion weight W with.

    >>> raw = np.ones((6, 8), np.float32); raw[:, -3:] = 0  # the 3 right columns missing
    >>> border_band_scale(raw, 0.25)  # 2 pixels: of the missing columns, the 2 at the edge get 0
    array([[1., 1., 1., 1., 1., 0., 0., 0.],
           [1., 1., 1., 1., 1., 0., 0., 0.],
           [1., 1., 1., 1., 1., 1., 0., 0.],
           [1., 1., 1., 1., 1., 1., 0., 0.],
           [1., 1., 1., 1., 1., 0., 0., 0.],
           [1., 1., 1., 1., 1., 0., 0., 0.]], dtype=float32)
    """
    raw = np.asarray(raw_depth)
    if raw.ndim != 2:
        raise InputError(f"raw_depth must be (H, W), got {raw.shape}")
    if not (np.isfinite(band) and 0 <= band < 0.5):
        raise InputError(f"border band must be a fraction of the image width in [0, 0.5), got {band}")
    if not 0 <= min_observed <= 1:
        raise InputError(f"min_observed must be in [0, 1], got {min_observed}")
    H, W = raw.shape
    if band == 0 or np.mean(raw > 0) < min_observed:
        return np.ones((H, W), np.float32)
    v = np.arange(H)[:, None]
    u = np.arange(W)[None, :]
    edge = np.minimum(np.minimum(u, W - 1 - u), np.minimum(v, H - 1 - v))  # pixels to the nearest image edge
    return np.where((raw <= 0) & (edge < band * W), 0.0, 1.0).astype(np.float32)
