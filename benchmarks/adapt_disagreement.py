"""How far a network's normals are from each frame's raw-depth normals (what ``adapt_threshold`` tests).

    .venv/bin/python benchmarks/adapt_disagreement.py --model depthfill/assets/models/compact.pt \\
        --data runs/data/7scenes-reg-al --split val --name "kitchen val, bundled"

Prints one markdown row: frames, the median and range of the per-frame median angle
(depthfill.model.adapt.raw_normal_disagreement) and how many frames ``adapt=True`` would adapt at the threshold.
"""
from __future__ import annotations

import argparse
import sys
import json
from pathlib import Path

import numpy as np
import torch

from depthfill.io.atomic import write_text
from depthfill.model import Predictor
from depthfill.model.adapt import raw_normal_disagreement
from depthfill.model.predictor import predict_frame
from depthfill.pipeline import ADAPT_THRESHOLD_DEG
from depthfill.train.data import DatasetFrames
from _args import run_script


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--model", required=True, help="checkpoint")
    ap.add_argument("--data", required=True, help="dataset folder (one room)")
    ap.add_argument("--split", default="train")
    ap.add_argument("--name", default=None, help="the row's label (default: model and data)")
    ap.add_argument("--threshold", type=float, default=ADAPT_THRESHOLD_DEG, help="degrees")
    ap.add_argument("--out", default=None, help="JSON of the per-frame angles (default: print only)")
    args = ap.parse_args(argv)
    torch.set_num_threads(1)
    frames = DatasetFrames(args.data, args.split)
    p = Predictor.load(args.model)
    angles = []
    for i in range(len(frames)):
        f = frames[i]
        raw, K = np.asarray(f["raw_depth"], np.float32), f["intrinsics"]
        angles.append(raw_normal_disagreement(predict_frame(p, f["color"], raw, K)["normals"], raw, K))
    a = np.array(angles)
    name = args.name or f"{Path(args.data).name}, {args.model}"
    print(f"| {name} | {len(a)} | {np.nanmedian(a):.1f}° | {np.nanmin(a):.1f}°-{np.nanmax(a):.1f}° | "
          f"{int((a > args.threshold).sum())} / {len(a)} |")
    if args.out:
        write_text(Path(args.out), json.dumps({"model": args.model, "data": args.data, "split": args.split,
                                               "threshold": args.threshold, "angles": angles}))
    return 0


if __name__ == "__main__":
    sys.exit(run_script(main))
