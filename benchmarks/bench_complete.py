"""End-to-end speed of depthfill.complete (network + weights + solve + checks), per frame, batch size 1.

Frames: real Kinect frames of 7-Scenes redkitchen (validation part, frames 500-599, every 10th) resampled to
each size with their intrinsics. The model is loaded and warmed up first (process start-up and the first
call are excluded). Medians over frames and repeats.

    .venv/bin/python benchmarks/bench_complete.py [--model PATH] [--sizes 320x256,640x480] [--repeats 2]
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from depthfill.geometry import resize_with_intrinsics
from depthfill.io import camera_preset, read_color
from depthfill.io.depth import read_raw_uint16
from depthfill.pipeline import complete, load_predictor
from depthfill.io.atomic import write_text

DATA = Path(__file__).resolve().parents[2] / "shared" / "data" / "7scenes-redkitchen"


def frames(n_step: int = 10):
    K = camera_preset("kinect-v1")
    for i in range(500, 600, n_step):
        color = read_color(DATA / f"frame-{i:06d}.color.jpg")
        raw = read_raw_uint16(DATA / f"frame-{i:06d}.depth.png")
        yield color, np.where(raw == 65535, 0, raw).astype(np.float32) / 1000.0, K


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--model", default=None)
    ap.add_argument("--sizes", default="320x256,640x480")
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--out", default=str(Path(__file__).resolve().parent / "results"))
    args = ap.parse_args()
    if not DATA.exists():
        raise SystemExit(f"needs {DATA}")
    predictor = load_predictor(args.model)
    rows = []
    for text in args.sizes.split(","):
        w, h = (int(v) for v in text.split("x"))
        stages: dict[str, list[float]] = {}
        holes = []
        for color, raw, K in frames():
            c, K2 = resize_with_intrinsics(color, K, (w, h), interpolation="area")
            d, _ = resize_with_intrinsics(raw, K, (w, h), interpolation="nearest")
            complete(c, d, K2, predictor=predictor)  # warm-up for this size
            for _ in range(args.repeats):
                res = complete(c, d, K2, predictor=predictor)
                for k, v in res.timings.items():
                    stages.setdefault(k, []).append(v)
            holes.append(float((d == 0).mean()))
        row = {"size": text, "frames": len(holes), "missing_mean": float(np.mean(holes)),
               "precision": predictor.precision, "batch": 1,
               "median_ms": {k: 1e3 * float(np.median(v)) for k, v in stages.items()}}
        rows.append(row)
        print(json.dumps(row))
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    write_text(out / "complete.json", json.dumps(rows, indent=2))
    lines = ["| size | frames | missing | network | solve | total (median) |", "|---|---|---|---|---|---|"]
    for r in rows:
        m = r["median_ms"]
        lines.append(f"| {r['size']} | {r['frames']} | {100 * r['missing_mean']:.0f}% | {m['network']:.0f} ms "
                     f"({r['precision']}, batch 1) | {m['solve']:.0f} ms | {m['total']:.0f} ms |")
    write_text(out / "complete.md", "\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
