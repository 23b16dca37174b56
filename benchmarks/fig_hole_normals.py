"""Where the normal error inside the raw holes is: median angle error by distance to the nearest ground-truth
boundary label, the share of hole pixels at each distance, and the error after shifting the predicted normals
sideways (a test of how well the rendered targets line up with the color image), for one or more networks.

    .venv/bin/python benchmarks/fig_hole_normals.py CKPT [CKPT ...] [--data runs/data/7scenes-reg-al] \
        [--split val] [--every 2] [--out out/hole_normals.png] [--json OUT.json]

Distances in pixels of the dataset's frames (the L2 distance transform of the boundary labels); angles in
degrees, pooled over the frames (every ``--every``-th one); the 4-px image border is left out of the shift
test so that no shifted pixel comes from outside the image.
"""
from __future__ import annotations

import argparse
import sys
import json
from pathlib import Path

import cv2
import numpy as np
from depthfill.io.atomic import write_text
from _args import positive_int, run_script

BINS = (0, 1, 2, 3, 4, 6, 8, 12, 16, np.inf)   # distance bins [a, b) in pixels; [0, 1) = on a boundary label
# or a 4-neighbour of one (OpenCV's 3x3 L2 mask puts those at 0.955)
SHIFTS = (-2.0, -1.0, 0.0, 1.0, 2.0, 3.0)      # x shifts of the prediction in pixels (+ = to the right)


def _shift_x(normals: np.ndarray, dx: float) -> np.ndarray:
    H, W = normals.shape[:2]
    M = np.float32([[1, 0, dx], [0, 1, 0]])
    out = cv2.warpAffine(normals, M, (W, H), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    return out / np.maximum(np.linalg.norm(out, axis=2, keepdims=True), 1e-6)


def analyse(checkpoint, frames, *, every: int = 2) -> dict:
    """Per distance bin: hole-pixel count and median error; per x shift: median error in holes / observed."""
    from depthfill.model import Predictor
    from depthfill.train.metrics import angles_deg

    pred = Predictor.load(checkpoint)
    by_bin: list[list[np.ndarray]] = [[] for _ in BINS[:-1]]
    shifted = {dx: ([], []) for dx in SHIFTS}
    for i in range(0, len(frames), every):
        f = frames[i]
        n = pred.predict(f["color"])["normals"]
        hole = np.asarray(f["raw_depth"]) <= 0
        dist = cv2.distanceTransform((np.asarray(f["boundaries"]) == 0).astype(np.uint8), cv2.DIST_L2, 3)
        ang = angles_deg(n, f["normals"])
        ok = np.isfinite(ang)
        for k, (a, b) in enumerate(zip(BINS[:-1], BINS[1:])):
            by_bin[k].append(ang[ok & hole & (dist >= a) & (dist < b)])
        inner = ok.copy()
        inner[:4] = inner[-4:] = False
        inner[:, :4] = inner[:, -4:] = False
        for dx in SHIFTS:
            a = angles_deg(_shift_x(n, dx), f["normals"])
            shifted[dx][0].append(a[inner & hole & np.isfinite(a)])
            shifted[dx][1].append(a[inner & ~hole & np.isfinite(a)])
    counts = [int(sum(len(x) for x in b)) for b in by_bin]
    total = max(sum(counts), 1)
    return {"checkpoint": str(checkpoint),
            "bins": [[float(a), float(b)] for a, b in zip(BINS[:-1], BINS[1:])],
            "hole_share": [c / total for c in counts],
            "median_by_bin": [float(np.median(np.concatenate(b))) if c else float("nan")
                              for b, c in zip(by_bin, counts)],
            "shift_px": list(SHIFTS),
            "shift_median_holes": [float(np.median(np.concatenate(shifted[dx][0]))) for dx in SHIFTS],
            "shift_median_observed": [float(np.median(np.concatenate(shifted[dx][1]))) for dx in SHIFTS]}


def plot(results: list[dict], labels: list[str], out: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 2, figsize=(11, 3.8))
    names = [f"[{a:g},{b:g})" if np.isfinite(b) else f"≥{a:g}" for a, b in results[0]["bins"]]
    x = np.arange(len(names))
    share = ax[0].twinx()
    share.bar(x, 100 * np.asarray(results[0]["hole_share"]), color="0.85", zorder=0)
    share.set_ylabel("% of hole pixels (bars)")
    ax[0].set_zorder(share.get_zorder() + 1)
    ax[0].patch.set_visible(False)
    for r, lab in zip(results, labels):
        ax[0].plot(x, r["median_by_bin"], "o-", label=lab)
    ax[0].set_xticks(x, names, rotation=30)
    ax[0].set_xlabel("distance to the nearest boundary label (px)")
    ax[0].set_ylabel("median normal error in raw holes (°)")
    ax[0].legend(fontsize=8)
    for r, lab in zip(results, labels):
        ax[1].plot(r["shift_px"], r["shift_median_holes"], "o-", label=f"{lab}: holes")
        ax[1].plot(r["shift_px"], r["shift_median_observed"], "s--", label=f"{lab}: observed")
    ax[1].axvline(0, color="0.6", lw=0.8)
    ax[1].set_xlabel("prediction shifted right by (px)")
    ax[1].set_ylabel("median normal error (°)")
    ax[1].legend(fontsize=7)
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("checkpoints", nargs="+", help="network checkpoints; label = LABEL=PATH or the file name")
    ap.add_argument("--data", default="runs/data/7scenes-reg-al", help="dataset folder (default runs/data/7scenes-reg-al)")
    ap.add_argument("--split", default="val", help="split (default val)")
    ap.add_argument("--every", type=positive_int, default=2, help="use every N-th frame (default 2)")
    ap.add_argument("--out", default="out/hole_normals.png", help="figure (default out/hole_normals.png; the "
                    "docs' is docs/img/hole_normals.png)")
    ap.add_argument("--json", default=None, help="also write the numbers here")
    a = ap.parse_args(argv)
    from depthfill.train.data import DatasetFrames

    frames = DatasetFrames(a.data, a.split)
    labels, paths = [], []
    for c in a.checkpoints:
        lab, _, path = c.rpartition("=")
        labels.append(lab or Path(path).stem)
        paths.append(path)
    results = [analyse(p, frames, every=a.every) for p in paths]
    for lab, r in zip(labels, results):
        print(lab, json.dumps({k: r[k] for k in ("hole_share", "median_by_bin", "shift_median_holes",
                                                 "shift_median_observed")}))
    plot(results, labels, Path(a.out))
    if a.json:
        write_text(a.json, json.dumps(dict(zip(labels, results)), indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(run_script(main))
