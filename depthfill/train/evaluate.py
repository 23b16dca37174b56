"""Evaluation of a normal/boundary network on frames: normal angles (all valid pixels and inside raw holes),
boundary precision/recall, the trivial per-pixel-mean-normal baseline, and the depth solve with and without
the predicted occlusion weights.

Command line (from the repository root)::

    python -m depthfill.train.evaluate CHECKPOINT --data runs/data/7scenes --split val [--train-split train]
        [--solve] [--holes] [--max-frames N] [--json OUT.json]
"""
from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np

from .._sampling import evenly_spaced
from ..errors import InputError
from ..model.predictor import predict_frame
from .metrics import BoundaryAccumulator, NormalAccumulator, depth_metrics


def _subset(frames, max_frames):
    return evenly_spaced(len(frames), max_frames).tolist()


def evaluate_predictor(predictor, frames, *, max_frames: int | None = None) -> dict:
    """Normal metrics ({all, holes}: mean, median, a11, a22, a30 in degrees / %) and boundary
    precision/recall of ``predictor`` over ``frames`` (dicts of depthfill.train.data), at the frames' size.
    'holes' = pixels with a target normal where the raw depth is missing. A network with a depth head also
    gets "depth": {all, holes} pooled depth metrics of its direct depth against the frames' depth."""
    normals, bounds = NormalAccumulator(), BoundaryAccumulator()
    depth_parts: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
    t = []
    for i in _subset(frames, max_frames):
        f = frames[i]
        t0 = time.perf_counter()
        out = predict_frame(predictor, f["color"], f["raw_depth"], f.get("intrinsics"))
        t.append(time.perf_counter() - t0)
        target = np.asarray(f["normals"], np.float32)
        if "normals" in out:
            normals.add(out["normals"], target, f["raw_depth"])
        if "boundary_probs" in out:
            bounds.add(out["boundary_probs"], f["boundaries"], f["depth"] > 0)
        if "depth" in out:
            gt = np.asarray(f["depth"], np.float32)
            m = gt > 0
            depth_parts.append((np.maximum(out["depth"], 0)[m], gt[m], (np.asarray(f["raw_depth"]) <= 0)[m]))
    res = {"normals": normals.result(), "boundaries": bounds.result(), "frames": len(t),
           "ms_per_frame": 1000 * float(np.median(t)) if t else float("nan")}
    if depth_parts:
        p, g, h = (np.concatenate(x) for x in zip(*depth_parts))
        res["depth"] = {"all": depth_metrics(p, g, np.ones_like(h)), "holes": depth_metrics(p, g, h)}
    return res


def mean_normal_image(frames, *, max_frames: int | None = None) -> np.ndarray:
    """The per-pixel mean of the valid target normals of ``frames`` (renormalised; the global mean where a
    pixel never has one): the trivial baseline a network must beat."""
    acc = None
    for i in _subset(frames, max_frames):
        n = np.asarray(frames[i]["normals"], np.float64)
        acc = n.copy() if acc is None else acc + n
    total = acc.reshape(-1, 3).sum(0)
    norm = np.linalg.norm(acc, axis=-1, keepdims=True)
    glob = total / max(np.linalg.norm(total), 1e-12)
    return np.where(norm > 1e-9, acc / np.maximum(norm, 1e-12), glob).astype(np.float32)


def evaluate_constant(normal_image: np.ndarray, frames, *, max_frames: int | None = None) -> dict:
    """Normal metrics of predicting ``normal_image`` (H, W, 3) for every frame."""
    acc = NormalAccumulator()
    for i in _subset(frames, max_frames):
        f = frames[i]
        acc.add(normal_image, np.asarray(f["normals"], np.float32), f["raw_depth"])
    return {"normals": acc.result()}


def evaluate_solve(predictor, frames, *, max_frames: int | None = None, power: float = 3.0) -> dict:
    """Complete each frame's raw depth with the predicted normals, once with the predicted occlusion weights
    W = (1 - P_occlusion)^power and once with W = 1, and score both against the completed depth D*
    (pooled over frames; subsets 'unobserved' (D* > 0, raw = 0) and 'all' (D* > 0)). The paper's energy solved
    alone (depthfill.solve_depth: no hole rules, no refill or bounds, which depthfill.complete adds): a check of
    the network's cues and of the boundary weighting, not the product's completion."""
    from ..solve import occlusion_weight_from_probabilities, solve_depth

    preds = {"boundary_weight": ([], [], []), "no_boundary_weight": ([], [], [])}
    for i in _subset(frames, max_frames):
        f = frames[i]
        raw, gt = np.asarray(f["raw_depth"], np.float32), np.asarray(f["depth"], np.float32)
        if not np.any(raw > 0):
            continue
        out = predict_frame(predictor, f["color"], raw, f.get("intrinsics"))
        W = occlusion_weight_from_probabilities(out["boundary_probs"], power=power)
        for key, w in (("boundary_weight", W), ("no_boundary_weight", None)):
            d, _ = solve_depth(raw, out["normals"], w, f["intrinsics"])
            p, g, u = preds[key]
            m = gt > 0
            p.append(d[m])
            g.append(gt[m])
            u.append((raw == 0)[m])
    res = {}
    for key, (p, g, u) in preds.items():
        if not p:
            continue
        p, g, u = np.concatenate(p), np.concatenate(g), np.concatenate(u)
        res[key] = {"unobserved": depth_metrics(p, g, u), "all": depth_metrics(p, g, np.ones_like(u))}
    return res


def hole_breakdown(predictor, frames, *, edge_px: float = 1.0, boundary_px: float = 4.0, border_px: int = 8,
                   max_frames: int | None = None) -> dict:
    """Normal metrics inside raw holes, split by where the hole pixel lies: on a ground-truth boundary label
    (occlusion or crease) or within ``edge_px`` of one ("on_edge": there the target is one side of an edge
    or the other), within ``boundary_px`` ("near_boundary"), in the ``border_px`` image border, or elsewhere.
    Distances in pixels (the L2 distance transform); each pixel counts in the first set that holds it."""
    import cv2

    from .metrics import angles_deg, normal_stats

    parts: dict[str, list] = {"on_edge": [], "near_boundary": [], "image_border": [], "elsewhere": []}
    for i in _subset(frames, max_frames):
        f = frames[i]
        pred = predict_frame(predictor, f["color"], f["raw_depth"], f.get("intrinsics"))
        ang = angles_deg(pred["normals"], f["normals"])
        hole = (np.asarray(f["raw_depth"]) <= 0) & np.isfinite(ang)
        edge = (np.asarray(f["boundaries"]) > 0).astype(np.uint8)
        dist = cv2.distanceTransform(1 - edge, cv2.DIST_L2, 3)
        on, near = dist <= edge_px, (dist > edge_px) & (dist <= boundary_px)
        H, W = hole.shape
        yy, xx = np.mgrid[0:H, 0:W]
        border = np.minimum(np.minimum(xx, W - 1 - xx), np.minimum(yy, H - 1 - yy)) < border_px
        rest = hole & ~on & ~near
        parts["on_edge"].append(ang[hole & on])
        parts["near_boundary"].append(ang[hole & near])
        parts["image_border"].append(ang[rest & border])
        parts["elsewhere"].append(ang[rest & ~border])
    return {k: normal_stats(np.concatenate(v) if v else np.zeros(0)) for k, v in parts.items()}


def format_normals(res: dict) -> str:
    """One line per pixel set: mean / median / % under thresholds."""
    lines = []
    for k in ("all", "holes"):
        s = res[k]
        lines.append(f"{k:>5}: mean {s['mean']:.2f}  median {s['median']:.2f}  <11.25 {s['a11']:.1f}%  "
                     f"<22.5 {s['a22']:.1f}%  <30 {s['a30']:.1f}%  (n={s['n']})")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m depthfill.train.evaluate", description=__doc__.split("\n")[0])
    ap.add_argument("checkpoint", help="model checkpoint (default: the bundled one)", nargs="?")
    ap.add_argument("--data", required=True, help="dataset folder")
    ap.add_argument("--split", default="val", help="split to evaluate (default val)")
    ap.add_argument("--train-split", default="train", help="split for the mean-normal baseline (default train)")
    ap.add_argument("--max-frames", type=int, default=None, help="evaluate at most N frames (default all)")
    ap.add_argument("--solve", action="store_true", help="also run the depth solve with and without boundaries")
    ap.add_argument("--holes", action="store_true", help="also split the hole error by distance to boundaries")
    ap.add_argument("--precision", default="auto", help="auto, bf16 or fp32 (default auto)")
    ap.add_argument("--json", default=None, help="write all results to this JSON file")
    a = ap.parse_args(argv)
    if a.max_frames is not None and a.max_frames < 1:
        ap.error(f"--max-frames must be at least 1, got {a.max_frames}")
    try:
        return _main(a)
    except InputError as exc:  # one line, as the depthfill command prints it
        print(f"{ap.prog}: error: {exc}", file=sys.stderr)
        return 2


def _main(a) -> int:
    from ..model import Predictor
    from .data import DatasetFrames

    pred = Predictor.load(a.checkpoint, precision=a.precision)
    val = DatasetFrames(a.data, a.split)
    res = {"checkpoint": a.checkpoint, "data": a.data, "split": a.split, "precision": pred.precision,
           "model": evaluate_predictor(pred, val, max_frames=a.max_frames)}
    print(f"model ({len(val)} frames of {a.data}:{a.split}):\n" + format_normals(res["model"]["normals"]))
    from ..io.atomic import json_safe, write_text

    print("boundaries:", json.dumps(json_safe(res["model"]["boundaries"])))  # (JSON: no NaN)
    if a.train_split:
        train = DatasetFrames(a.data, a.train_split)
        res["mean_normal_baseline"] = evaluate_constant(mean_normal_image(train), val, max_frames=a.max_frames)
        print("per-pixel mean normal baseline:\n" + format_normals(res["mean_normal_baseline"]["normals"]))
    if a.solve:
        res["solve"] = evaluate_solve(pred, val, max_frames=a.max_frames)
        for k, v in res["solve"].items():
            u = v["unobserved"]
            print(f"solve {k}: unobserved Rel {u['rel']:.4f} RMedSE {u['rmedse']:.4f} RMSE {u['rmse']:.4f} "
                  f"MAE {u['mae']:.4f} d1.25 {u['d125']:.1f}%")
    if a.holes:
        res["holes_breakdown"] = hole_breakdown(pred, val, max_frames=a.max_frames)
        for k, v in res["holes_breakdown"].items():
            print(f"holes {k}: median {v['median']:.2f} mean {v['mean']:.2f} (n={v['n']})")
    if a.json:
        write_text(a.json, json.dumps(json_safe(res), indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
