"""Validation metrics (pure numpy): normal angle statistics and boundary precision/recall.

All pixels of all frames are pooled (no per-image averaging), as the original evaluation."""
from __future__ import annotations

import numpy as np

THRESHOLDS_DEG = (11.25, 22.5, 30.0)
"""The normal-angle thresholds (degrees) of the paper's tables: normal_stats' a11, a22, a30."""


def angles_deg(pred: np.ndarray, target: np.ndarray) -> np.ndarray:
    """(..., 3) normal fields to per-pixel angles in degrees (NaN where either vector is zero): the one
    definition, depthfill.geometry.angular_error_deg."""
    from ..geometry import angular_error_deg

    return angular_error_deg(pred, target)


def normal_stats(angles: np.ndarray) -> dict:
    """Mean / median angle (degrees) and % of pixels under 11.25, 22.5, 30 degrees over finite angles."""
    a = np.asarray(angles, np.float64).ravel()
    a = a[np.isfinite(a)]
    if a.size == 0:
        return {"mean": float("nan"), "median": float("nan"), "a11": float("nan"), "a22": float("nan"),
                "a30": float("nan"), "n": 0}
    return {"mean": float(a.mean()), "median": float(np.median(a)),
            "a11": float(100 * (a < 11.25).mean()), "a22": float(100 * (a < 22.5).mean()),
            "a30": float(100 * (a < 30.0).mean()), "n": int(a.size)}


class NormalAccumulator:
    """Collects angles over frames for two pixel sets: all valid target pixels, and inside raw holes."""

    def __init__(self) -> None:
        self._all: list[np.ndarray] = []
        self._holes: list[np.ndarray] = []

    def add(self, pred: np.ndarray, target: np.ndarray, raw_depth: np.ndarray, valid: np.ndarray | None = None) -> None:
        """pred, target: (H, W, 3); raw_depth: (H, W) metres, 0 = hole; valid: (H, W) bool (default: every pixel).

        The pixels scored are the target's (a finite, non-zero normal) where ``valid``; a prediction there that is
        no direction (zero or NaN) counts as 180 degrees, wrong rather than left out, so a diverging network's
        medians cover the same pixels as any other's."""
        target = np.asarray(target)
        ang = angles_deg(pred, target)
        keep = np.isfinite(target).all(axis=-1) & (np.abs(target).sum(axis=-1) > 0)
        if valid is not None:
            keep &= np.asarray(valid, bool)
        ang = np.where(np.isfinite(ang), ang, 180.0)
        self._all.append(ang[keep].astype(np.float32))
        h = ang[keep & ~(np.asarray(raw_depth) > 0)]  # a hole: 0 or NaN (missing, as everywhere)
        self._holes.append(h.astype(np.float32))

    def result(self) -> dict:
        cat = lambda xs: np.concatenate(xs) if xs else np.zeros(0, np.float32)  # noqa: E731
        return {"all": normal_stats(cat(self._all)), "holes": normal_stats(cat(self._holes))}


class BoundaryAccumulator:
    """Pixel-exact precision / recall of the argmax class for occlusion (1) and crease (2)."""

    def __init__(self) -> None:
        self.tp = np.zeros(3, np.int64)
        self.npred = np.zeros(3, np.int64)
        self.ngt = np.zeros(3, np.int64)

    def add(self, probs_or_pred: np.ndarray, labels: np.ndarray, valid: np.ndarray) -> None:
        """probs_or_pred: (H, W, 3) probabilities or (H, W) predicted labels; labels (H, W); valid (H, W) bool."""
        p = np.asarray(probs_or_pred)
        pred = p.argmax(-1) if p.ndim == 3 else p
        labels = np.asarray(labels)
        v = np.asarray(valid, bool)
        for c in (1, 2):
            pc, gc = (pred == c) & v, (labels == c) & v
            self.tp[c] += int((pc & gc).sum())
            self.npred[c] += int(pc.sum())
            self.ngt[c] += int(gc.sum())

    def result(self) -> dict:
        out = {}
        for c, name in ((1, "occlusion"), (2, "crease")):
            out[name] = {"precision": float(self.tp[c] / self.npred[c]) if self.npred[c] else float("nan"),
                         "recall": float(self.tp[c] / self.ngt[c]) if self.ngt[c] else float("nan")}
        return out


def depth_metrics(pred: np.ndarray, gt: np.ndarray, mask: np.ndarray) -> dict:
    """The original's pooled depth metrics over mask: Rel = median |D-G|/G, rmedse = sqrt(median (D-G)^2),
    true RMSE and MAE, delta_1.25 (%). As depthfill.eval.metrics (the benchmark's): pixels without ground truth
    (G = 0 or NaN) are left out of ``mask``, negative predictions count as 0 (the original's uint16 files)."""
    g_all = np.asarray(gt, np.float64)
    pred = np.asarray(pred, np.float64)
    if pred.shape != g_all.shape or np.shape(mask) != g_all.shape:
        from ..errors import InputError

        raise InputError(f"depth_metrics: pred {pred.shape}, gt {g_all.shape} and mask {np.shape(mask)} must have "
                         "one shape (an (H, W, 1) prediction would broadcast)")
    mask = np.asarray(mask, bool) & (g_all > 0)
    d, g = np.maximum(pred[mask], 0.0), g_all[mask]
    if d.size == 0:
        return {"rel": float("nan"), "rmedse": float("nan"), "rmse": float("nan"), "mae": float("nan"),
                "d125": float("nan"), "n": 0}
    e = d - g
    ratio = np.maximum(d / g, g / np.maximum(d, 1e-300))  # a prediction of 0 fails every threshold
    return {"rel": float(np.median(np.abs(e) / g)), "rmedse": float(np.sqrt(np.median(e ** 2))),
            "rmse": float(np.sqrt(np.mean(e ** 2))), "mae": float(np.mean(np.abs(e))),
            "d125": float(100 * np.mean(ratio < 1.25)), "n": int(d.size)}
