"""How a network's normals depend on the camera's roll, in a posed room: per frame, the roll of the camera about
its optical axis (from the dataset's camera-to-world poses and the world's up axis) and the median angle of the
predicted normals to the rendered ones; medians per roll bucket, and the same frames turned upright before the
network (the pose's roll undone with depthfill.data.augment.roll, the normals turned back): what a network
that knew the roll would get.

    .venv/bin/python benchmarks/roll_error.py --model depthfill/assets/models/compact.pt \\
        --data runs/data/tum-fr1-rpy --up z --every 6 --out out/roll/fr1.json

TUM's motion-capture world has z up; a 7-Scenes world has no stated up axis (its first camera's -y is used with
``--up first-camera``). Prints a markdown table; --out writes the per-frame numbers as JSON.
"""
from __future__ import annotations

import argparse
import sys
import json
from pathlib import Path

import numpy as np
import torch

from depthfill.data import augment as aug
from depthfill.geometry import camera_roll_deg, up_vector
from depthfill.geometry.camera import UP_AXES
from depthfill.io.atomic import write_text
from depthfill.model import Predictor
from depthfill.model.predictor import predict_frame
from depthfill.train.data import DatasetFrames
from depthfill.train.metrics import angles_deg
from _args import positive_int, run_script

BUCKETS = ((0, 15), (15, 30), (30, 60), (60, 181))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--model", required=True)
    ap.add_argument("--data", required=True, help="dataset folder whose manifest has poses (make-dataset fuse)")
    ap.add_argument("--split", default="train")
    ap.add_argument("--every", type=positive_int, default=1)
    ap.add_argument("--up", choices=(*UP_AXES, "first-camera"), default="z",
                    help="the world's up axis (default z: TUM)")
    ap.add_argument("--no-upright", action="store_true", help="skip the upright-first column (half the time)")
    ap.add_argument("--threads", type=positive_int, default=1)
    ap.add_argument("--out", default=None)
    args = ap.parse_args(argv)
    torch.set_num_threads(args.threads)
    manifest = json.loads((Path(args.data) / "manifest.json").read_text())
    poses = {s["name"]: np.asarray(s["pose"]) for s in manifest["samples"] if s.get("pose") is not None}
    if not poses:
        raise SystemExit(f"{args.data}: its manifest has no poses")
    if args.up == "first-camera":
        first = poses[sorted(poses)[0]]
        up = first[:3, :3] @ np.array([0.0, -1.0, 0.0])
    else:
        up = up_vector(args.up)
    frames = DatasetFrames(args.data, args.split)
    pred = Predictor.load(args.model)
    rows = []
    for i in range(0, len(frames), max(1, args.every)):
        f = frames[i]
        if f["name"] not in poses:
            continue
        roll = camera_roll_deg(poses[f["name"]], up)
        gt = np.asarray(f["normals"], np.float32)
        raw = np.asarray(f["raw_depth"], np.float32)
        ang = angles_deg(predict_frame(pred, f["color"], raw, f["intrinsics"])["normals"], gt)
        row = {"name": f["name"], "roll_deg": roll, "normals_median": float(np.nanmedian(ang))}
        if not args.no_upright:
            H, W = raw.shape
            ones = np.ones((H, W), np.float32)
            up_f, _ = aug.roll({"color": f["color"], "raw_depth": raw, "depth": ones, "normals": np.zeros_like(gt),
                               "boundaries": np.zeros((H, W), np.uint8)}, None, roll)
            n = predict_frame(pred, up_f["color"], up_f["raw_depth"], f["intrinsics"])["normals"]
            back, _ = aug.roll({**up_f, "normals": n}, None, -roll)
            a2 = np.where(back["depth"] > 0, angles_deg(back["normals"], gt), np.nan)
            row["upright_normals_median"] = float(np.nanmedian(a2))
        rows.append(row)
    roll = np.abs([r["roll_deg"] for r in rows])
    err = np.array([r["normals_median"] for r in rows])
    corr = float(np.corrcoef(roll, err)[0, 1]) if len(rows) > 2 else float("nan")
    print(f"\n{args.model} on {args.data} ({len(rows)} frames): correlation of |roll| and the normals' median error "
          f"{corr:.2f}\n")
    print("| abs(roll) | frames | normals, median over frames | upright first |\n|---|---|---|---|")
    summary = []
    for lo, hi in BUCKETS:
        sel = [r for r, a in zip(rows, roll) if lo <= a < hi]
        med = float(np.median([r["normals_median"] for r in sel])) if sel else float("nan")
        upr = (float(np.median([r["upright_normals_median"] for r in sel]))
               if sel and not args.no_upright else float("nan"))
        summary.append({"roll_from": lo, "roll_to": hi, "frames": len(sel), "normals": med, "upright": upr})
        print(f"| {lo}-{min(hi, 180)} deg | {len(sel)} | {med:.1f} deg | {upr:.1f} deg |")
    if args.out:
        Path(args.out).parent.mkdir(parents=True, exist_ok=True)
        write_text(Path(args.out), json.dumps({"model": args.model, "data": args.data, "up": args.up,
                                               "correlation": corr, "buckets": summary, "frames": rows}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(run_script(main))
