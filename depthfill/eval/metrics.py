"""Depth, normal and boundary metrics (pure numpy; no torch).

Two protocols, kept apart by name:

- **The paper's protocol** (the authors' ``matlab/evalDepth.m``): the evaluated pixels of *all* frames are
  pooled, then ``rel = median(|D - G| / G)``, ``rmse_median = sqrt(median((D - G)^2))`` (a root-*median*
  squared error, which the paper's tables call "RMSE") and ``delta[t]`` = % of pixels with
  ``max(D / G, G / D) < t``. The thresholds are the literals of evalDepth.m, ``1.05, 1.10, 1.25, 1.5625,
  1.9531`` (1.9531 is 1.25^3 = 1.953125 rounded as the original wrote it). evalDepth.m returns fractions;
  we report percent, as the paper's tables do.
- **The later protocol** (Huang et al. 2019 and after): *means* over the pooled pixels, ``rmse`` (true
  root-mean-square error, metres), ``mae`` (metres) and ``rel_mean``. Numbers of the two protocols cannot be
  compared with each other.

Subsets (evalDepth.m's ``valid1/2/3``): ``all`` = G > 0, ``observed`` = G > 0 and D0 > 0, ``unobserved`` =
G > 0 and D0 = 0, where D is the prediction, G the ground truth and D0 the raw (input) depth. The paper's
tables report ``unobserved``.

Pooling: use :class:`DepthMetricsAccumulator` over a test set; :func:`depth_metrics` scores one frame (a
per-frame value is *not* averaged into the pooled one; medians do not average).

Predictions are stored by the original as uint16 PNGs, so its predictions are never negative; to match,
negative predicted depths are clipped to 0 here, and a prediction of 0 has ``ratio = inf`` (it fails every
delta threshold) and a relative error of 1.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from .._checks import as_depth
from ..errors import InputError

ORIGINAL_DELTA_THRESHOLDS: tuple[float, ...] = (1.05, 1.10, 1.25, 1.5625, 1.9531)
"""The delta thresholds exactly as written in evalDepth.m (1.25, 1.25^2, 1.25^3 rounded to 4 decimals)."""

DELTA_THRESHOLDS: tuple[float, ...] = (1.05, 1.10, 1.25, 1.25 ** 2, 1.25 ** 3)
"""The delta thresholds as the paper's text states them (1.25^3 = 1.953125 unrounded)."""

SUBSETS: tuple[str, ...] = ("all", "observed", "unobserved")

NORMAL_THRESHOLDS_DEG: tuple[float, ...] = (11.25, 22.5, 30.0)

BOUNDARY_CLASSES: dict[int, str] = {1: "occlusion", 2: "crease"}


# --------------------------------------------------------------------------------------------- depth
@dataclasses.dataclass(frozen=True)
class DepthMetrics:
    """Depth-completion metrics over a set of pixels (one frame, or pooled over many).

    Attributes:
        n_pixels: number of evaluated pixels.
        rel: median(|D - G| / G), unitless (paper protocol; "Rel" in its tables).
        rmse_median: sqrt(median((D - G)^2)), metres (paper protocol; its tables call it "RMSE", but it is a
            root-median, not a root-mean).
        delta: % of pixels (0-100) with max(D/G, G/D) < t, one per threshold (paper protocol).
        thresholds: the delta thresholds t.
        rmse: sqrt(mean((D - G)^2)), metres (later protocol: the true RMSE).
        mae: mean(|D - G|), metres (later protocol).
        rel_mean: mean(|D - G| / G), unitless (later protocol).

    All values are NaN when ``n_pixels`` is 0 (Matlab's median of an empty set is NaN too).
    """

    n_pixels: int
    rel: float
    rmse_median: float
    delta: tuple[float, ...]
    thresholds: tuple[float, ...]
    rmse: float
    mae: float
    rel_mean: float

    def to_dict(self) -> dict:
        """Flat dict (``delta_1.05`` ... keys), e.g. for a CSV row."""
        out = {"n_pixels": self.n_pixels, "rel": self.rel, "rmse_median": self.rmse_median}
        for t, d in zip(self.thresholds, self.delta):
            out[f"delta_{t:g}"] = d
        out.update(rmse=self.rmse, mae=self.mae, rel_mean=self.rel_mean)
        return out


def _check_thresholds(thresholds) -> tuple[float, ...]:
    ts = tuple(float(t) for t in thresholds)
    if not ts or any(not math.isfinite(t) or t <= 1 for t in ts):
        raise InputError(f"delta thresholds must be finite numbers > 1, got {thresholds!r}")
    return ts


def _check_pair(pred, gt, raw):
    """Entry checks shared by depth_metrics and the accumulator; returns float64 arrays (raw may be None)."""
    D = as_depth(pred, name="pred", allow_negative=True)
    G = as_depth(gt, name="gt")
    if D.shape != G.shape:
        raise InputError(f"pred is {D.shape[1]}x{D.shape[0]} but gt is {G.shape[1]}x{G.shape[0]}: "
                         "shape mismatch")
    R = None
    if raw is not None:
        R = as_depth(raw, name="raw")
        if R.shape != G.shape:
            raise InputError(f"raw is {R.shape[1]}x{R.shape[0]} but gt is {G.shape[1]}x{G.shape[0]}: "
                             "shape mismatch")
    return np.maximum(D, 0.0), G, R


def subset_mask(gt, raw=None, *, subset: str = "all") -> np.ndarray:
    """Pixels evaluated in ``subset`` (evalDepth.m's valid1 / valid2 / valid3).

    Args:
        gt: (H, W) float metres, 0 = no ground truth.
        raw: (H, W) float metres, the input depth D0 (0 = missing); needed for "observed"/"unobserved".
        subset: "all" (G > 0), "observed" (G > 0 & D0 > 0) or "unobserved" (G > 0 & D0 = 0).

    Returns:
        (H, W) bool.
    """
    if subset not in SUBSETS:
        raise InputError(f"subset must be one of {SUBSETS}, got {subset!r}")
    G = as_depth(gt, name="gt")
    valid = G > 0
    if subset == "all":
        return valid
    if raw is None:
        raise InputError(f"subset {subset!r} needs the raw (input) depth: pass raw=")
    R = as_depth(raw, name="raw")
    if R.shape != G.shape:
        raise InputError(f"raw is {R.shape[1]}x{R.shape[0]} but gt is {G.shape[1]}x{G.shape[0]}: shape mismatch")
    return valid & (R > 0) if subset == "observed" else valid & (R == 0)


def _ratio(D: np.ndarray, G: np.ndarray) -> np.ndarray:
    """max(D/G, G/D) for G > 0, D >= 0; inf where D = 0."""
    with np.errstate(divide="ignore"):
        return np.maximum(D / G, np.where(D > 0, G / np.where(D > 0, D, 1.0), np.inf))


def _metrics_from_pixels(abs_err: np.ndarray, gt: np.ndarray, delta_counts: np.ndarray,
                         thresholds: tuple[float, ...]) -> DepthMetrics:
    n = int(abs_err.size)
    if n == 0:
        nan = float("nan")
        return DepthMetrics(0, nan, nan, tuple(nan for _ in thresholds), thresholds, nan, nan, nan)
    rel = abs_err / gt
    sq = abs_err * abs_err
    return DepthMetrics(
        n_pixels=n,
        rel=float(np.median(rel)),
        rmse_median=float(np.sqrt(np.median(sq))),
        delta=tuple(float(100.0 * c / n) for c in delta_counts),
        thresholds=thresholds,
        rmse=float(np.sqrt(np.mean(sq))),
        mae=float(np.mean(abs_err)),
        rel_mean=float(np.mean(rel)),
    )


def depth_metrics(pred, gt, raw=None, *, subset: str = "all",
                  thresholds=ORIGINAL_DELTA_THRESHOLDS) -> DepthMetrics:
    """Metrics of one frame on one pixel subset (both protocols).

    Args:
        pred: (H, W) float metres, the completed depth D (negative values are clipped to 0; NaN raises).
        gt: (H, W) float metres, ground truth G, 0 = none.
        raw: (H, W) float metres, the input depth D0, 0 = missing (needed for "observed"/"unobserved").
        subset: "all", "observed" or "unobserved" (see the module docstring). The default is "all", also when
            ``raw`` is given; the paper's tables (and ``DepthMetricsAccumulator.result()``'s default) are
            "unobserved": pass it.
        thresholds: delta thresholds (default: evalDepth.m's literals).

    Returns:
        DepthMetrics of this frame. To score a set as the paper does, pool with DepthMetricsAccumulator.
    """
    thresholds = _check_thresholds(thresholds)
    D, G, R = _check_pair(pred, gt, raw)
    m = subset_mask(G, R, subset=subset)
    d, g = D[m], G[m]
    counts = (_ratio(d, g)[:, None] < np.asarray(thresholds)[None, :]).sum(axis=0)
    return _metrics_from_pixels(np.abs(d - g), g, counts, thresholds)


class DepthMetricsAccumulator:
    """Pools per-pixel errors over frames, as evalDepth.m does, and keeps per-frame values.

    Usage::

        acc = DepthMetricsAccumulator()
        for name, pred, gt, raw in frames:
            acc.add(pred, gt, raw, name=name)      # returns this frame's {subset: DepthMetrics}
        acc.result("unobserved")                   # pooled DepthMetrics (the paper's table row)
        acc.per_frame                              # [(name, {subset: DepthMetrics}), ...]

    Args:
        thresholds: delta thresholds (default: evalDepth.m's literals).
        dtype: storage type of the pooled per-pixel errors. float64 (default) reproduces Matlab's doubles;
            it costs 17 bytes per evaluated pixel (about 1.3 MB per 320x240 frame). float32 halves that at
            ~1e-7 relative error on the medians.

    Notes:
        For each frame the accumulator stores |D - G| and G of every pixel with G > 0, and whether D0 > 0;
        medians are taken over the concatenation at ``result``. Delta counts and sums are exact in any dtype
        (they are computed per frame in float64).
    """

    def __init__(self, *, thresholds=ORIGINAL_DELTA_THRESHOLDS, dtype=np.float64):
        self.thresholds = _check_thresholds(thresholds)
        self.dtype = np.dtype(dtype)
        if self.dtype not in (np.dtype(np.float32), np.dtype(np.float64)):
            raise InputError(f"dtype must be float32 or float64, got {self.dtype}")
        self._abs: list[np.ndarray] = []
        self._gt: list[np.ndarray] = []
        self._obs: list[np.ndarray | None] = []
        self._counts = {s: np.zeros(len(self.thresholds), np.int64) for s in SUBSETS}
        self.per_frame: list[tuple[str, dict[str, DepthMetrics]]] = []

    def __len__(self) -> int:
        return len(self.per_frame)

    def add(self, pred, gt, raw=None, *, name: str | None = None) -> dict[str, DepthMetrics]:
        """Add one frame (same contract as :func:`depth_metrics`); return its per-subset metrics.

        Without ``raw`` only the "all" subset is scored for this frame, and pooled "observed"/"unobserved"
        results raise.
        """
        D, G, R = _check_pair(pred, gt, raw)
        valid = G > 0
        d, g = D[valid], G[valid]
        ratio_ok = _ratio(d, g)[:, None] < np.asarray(self.thresholds)[None, :]
        err = np.abs(d - g)
        obs = None if R is None else R[valid] > 0
        frame = {}
        for s in SUBSETS:
            if s == "all":
                sel = slice(None)
            elif obs is None:
                continue
            else:
                sel = obs if s == "observed" else ~obs
            counts = ratio_ok[sel].sum(axis=0)
            self._counts[s] += counts
            frame[s] = _metrics_from_pixels(err[sel], g[sel], counts, self.thresholds)
        self._abs.append(err.astype(self.dtype))
        self._gt.append(g.astype(self.dtype))
        self._obs.append(obs)
        self.per_frame.append((name if name is not None else str(len(self.per_frame)), frame))
        return frame

    def result(self, subset: str = "unobserved") -> DepthMetrics:
        """Pooled metrics over every pixel of ``subset`` in every added frame."""
        if subset not in SUBSETS:
            raise InputError(f"subset must be one of {SUBSETS}, got {subset!r}")
        if subset != "all" and any(o is None for o in self._obs):
            raise InputError(f"subset {subset!r}: some frames were added without raw depth")
        if not self._abs:
            return _metrics_from_pixels(np.zeros(0), np.zeros(0), self._counts[subset], self.thresholds)
        err = np.concatenate(self._abs).astype(np.float64)
        g = np.concatenate(self._gt).astype(np.float64)
        if subset != "all":
            obs = np.concatenate(self._obs)
            sel = obs if subset == "observed" else ~obs
            err, g = err[sel], g[sel]
        return _metrics_from_pixels(err, g, self._counts[subset], self.thresholds)

    def summary(self) -> dict[str, DepthMetrics]:
        """Pooled metrics for every subset that can be scored ({subset: DepthMetrics})."""
        subsets = SUBSETS if all(o is not None for o in self._obs) else ("all",)
        return {s: self.result(s) for s in subsets}


# --------------------------------------------------------------------------------------------- normals
@dataclasses.dataclass(frozen=True)
class NormalMetrics:
    """Surface-normal metrics over a set of pixels.

    Attributes:
        n_pixels: evaluated pixels (inside the mask, both normals non-zero).
        mean_deg, median_deg: mean and median angle between predicted and true normals, degrees.
        within: % of pixels (0-100) with angle < t for each t of ``thresholds_deg``.
        thresholds_deg: (11.25, 22.5, 30) by default.
    """

    n_pixels: int
    mean_deg: float
    median_deg: float
    within: tuple[float, ...]
    thresholds_deg: tuple[float, ...]

    def to_dict(self) -> dict:
        out = {"n_pixels": self.n_pixels, "mean_deg": self.mean_deg, "median_deg": self.median_deg}
        for t, w in zip(self.thresholds_deg, self.within):
            out[f"within_{t:g}"] = w
        return out


def _normal_angles(pred, gt, mask) -> np.ndarray:
    from ..geometry import angular_error_deg

    a = np.asarray(pred)
    b = np.asarray(gt)
    for name, x in (("pred", a), ("gt", b)):
        if x.ndim != 3 or x.shape[2] != 3:
            raise InputError(f"{name} normals must be (H, W, 3), got shape {x.shape}")
        if not np.all(np.isfinite(x)):
            raise InputError(f"{name} normals have NaN/inf values; mark missing normals with 0 vectors")
    if a.shape != b.shape:
        raise InputError(f"pred normals are {a.shape} but gt normals are {b.shape}: shape mismatch")
    ang = angular_error_deg(a, b)
    # the pixels scored are the ground truth's (a non-zero normal); a predicted normal there without direction
    # (a zero vector) is 180 degrees off, wrong rather than left out (as depthfill.train.metrics counts it)
    ok = np.abs(b).sum(axis=-1) > 0
    ang = np.where(np.isfinite(ang), ang, 180.0)
    if mask is not None:
        m = np.asarray(mask)
        if m.shape != a.shape[:2]:
            raise InputError(f"mask must be (H, W) = {a.shape[:2]}, got shape {m.shape}")
        ok &= m.astype(bool)
    return ang[ok]


def _normal_from_angles(ang: np.ndarray, thresholds: tuple[float, ...]) -> NormalMetrics:
    n = int(ang.size)
    if n == 0:
        nan = float("nan")
        return NormalMetrics(0, nan, nan, tuple(nan for _ in thresholds), thresholds)
    return NormalMetrics(n, float(np.mean(ang)), float(np.median(ang)),
                         tuple(float(100.0 * np.count_nonzero(ang < t) / n) for t in thresholds), thresholds)


def normal_metrics(pred, gt, mask=None, *, thresholds_deg=NORMAL_THRESHOLDS_DEG) -> NormalMetrics:
    """Angle-error metrics of one normal map.

    Args:
        pred, gt: (H, W, 3) normals, same frame (any length; a zero gt vector = no normal, not evaluated; a
            zero predicted one counts as 180 degrees).
        mask: optional (H, W) bool, the pixels to evaluate (e.g. ``raw_depth == 0``: inside raw holes).
        thresholds_deg: angle thresholds in degrees for the "% within" values.

    Returns:
        NormalMetrics (degrees and percent).
    """
    ts = tuple(float(t) for t in thresholds_deg)
    return _normal_from_angles(_normal_angles(pred, gt, mask), ts)


class NormalMetricsAccumulator:
    """Pools per-pixel angle errors over frames (like the depth metrics); keeps per-frame values.

    ``add(pred, gt, mask=None, *, name=None)`` returns the frame's NormalMetrics; ``result()`` the pooled one.
    """

    def __init__(self, *, thresholds_deg=NORMAL_THRESHOLDS_DEG):
        self.thresholds_deg = tuple(float(t) for t in thresholds_deg)
        self._angles: list[np.ndarray] = []
        self.per_frame: list[tuple[str, NormalMetrics]] = []

    def __len__(self) -> int:
        return len(self.per_frame)

    def add(self, pred, gt, mask=None, *, name: str | None = None) -> NormalMetrics:
        ang = _normal_angles(pred, gt, mask)
        self._angles.append(ang)
        frame = _normal_from_angles(ang, self.thresholds_deg)
        self.per_frame.append((name if name is not None else str(len(self.per_frame)), frame))
        return frame

    def result(self) -> NormalMetrics:
        ang = np.concatenate(self._angles) if self._angles else np.zeros(0)
        return _normal_from_angles(ang, self.thresholds_deg)


# --------------------------------------------------------------------------------------------- boundaries
@dataclasses.dataclass(frozen=True)
class BoundaryScores:
    """Precision / recall of one boundary class.

    Attributes:
        label: class label (1 = occlusion, 2 = crease).
        n_pred, n_gt: pixels predicted / labelled as this class (inside the valid mask).
        matched_pred: predicted pixels within ``tolerance_px`` of a true one (precision's numerator).
        matched_gt: true pixels within ``tolerance_px`` of a predicted one (recall's numerator).
        precision, recall, f1: in [0, 1]; NaN when the denominator is 0.
    """

    label: int
    n_pred: int
    n_gt: int
    matched_pred: int
    matched_gt: int

    @property
    def precision(self) -> float:
        return self.matched_pred / self.n_pred if self.n_pred else float("nan")

    @property
    def recall(self) -> float:
        return self.matched_gt / self.n_gt if self.n_gt else float("nan")

    @property
    def f1(self) -> float:
        p, r = self.precision, self.recall
        if not (p + r > 0):  # also NaN
            return float("nan")
        return 2 * p * r / (p + r)

    def __add__(self, other: "BoundaryScores") -> "BoundaryScores":
        if other.label != self.label:
            raise InputError(f"cannot pool boundary scores of labels {self.label} and {other.label}")
        return BoundaryScores(self.label, self.n_pred + other.n_pred, self.n_gt + other.n_gt,
                              self.matched_pred + other.matched_pred, self.matched_gt + other.matched_gt)

    def to_dict(self) -> dict:
        return {"label": self.label, "n_pred": self.n_pred, "n_gt": self.n_gt, "precision": self.precision,
                "recall": self.recall, "f1": self.f1}


def _dilate(mask: np.ndarray, radius: int) -> np.ndarray:
    if radius == 0:
        return mask
    import scipy.ndimage as ndi

    r = np.arange(-radius, radius + 1)
    disk = (r[:, None] ** 2 + r[None, :] ** 2) <= radius * radius
    return ndi.binary_dilation(mask, structure=disk)


def boundary_precision_recall(pred_labels, gt_labels, valid=None, *, labels=(1, 2),
                              tolerance_px: int = 0) -> dict[int, BoundaryScores]:
    """Per-class precision and recall of boundary label maps.

    Args:
        pred_labels, gt_labels: (H, W) integer labels, 0 none / 1 occlusion / 2 crease (the dataset's PNG).
        valid: optional (H, W) bool, pixels to evaluate (e.g. where the ground truth is defined).
        labels: classes to score.
        tolerance_px: a predicted pixel counts as correct when a true pixel of the class lies within this
            Euclidean distance (pixels), and vice versa for recall; 0 = exact pixel match.

    Returns:
        {label: BoundaryScores}; pool frames by adding the scores (``a[1] + b[1]``).
    """
    P = np.asarray(pred_labels)
    T = np.asarray(gt_labels)
    for name, x in (("pred_labels", P), ("gt_labels", T)):
        if x.ndim != 2 or not (np.issubdtype(x.dtype, np.integer) or x.dtype == bool):
            raise InputError(f"{name} must be an (H, W) integer label map, got shape {x.shape}, dtype {x.dtype}")
    if P.shape != T.shape:
        raise InputError(f"pred_labels are {P.shape} but gt_labels are {T.shape}: shape mismatch")
    if int(tolerance_px) != tolerance_px or tolerance_px < 0:
        raise InputError(f"tolerance_px must be a non-negative integer, got {tolerance_px!r}")
    V = np.ones(P.shape, bool) if valid is None else np.asarray(valid).astype(bool)
    if V.shape != P.shape:
        raise InputError(f"valid must be {P.shape}, got {V.shape}")
    out = {}
    for lab in labels:
        p = (P == lab) & V
        t = (T == lab) & V
        out[int(lab)] = BoundaryScores(
            label=int(lab), n_pred=int(p.sum()), n_gt=int(t.sum()),
            matched_pred=int((p & _dilate(t, int(tolerance_px))).sum()),
            matched_gt=int((t & _dilate(p, int(tolerance_px))).sum()))
    return out
