"""Picture of scene adaptation on a frame of a room the bundled network never saw (the bundled TUM sample):
color | normals of the raw depth (what adaptation trains on) | predicted normals as shipped | after 20 steps.

    .venv/bin/python benchmarks/fig_adapt.py [--steps 20] [--out docs/img/adapt-tum.png]
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import cv2
import numpy as np

from depthfill.io import camera_preset, read_color, read_depth
from depthfill.io.atomic import write_bytes
from depthfill.model.adapt import adapt_predictor, raw_depth_targets
from depthfill.model.encoding import native_size
from depthfill.pipeline import ADAPT_BOUNDARY_WEIGHT, load_predictor
from depthfill.viz import colorize_normals
from _args import positive_int, run_script

SAMPLE = Path(__file__).resolve().parents[1] / "depthfill" / "assets" / "samples" / "tum"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--steps", type=positive_int, default=20)
    ap.add_argument("--out", default="out/adapt-tum.png")
    args = ap.parse_args(argv)
    color = read_color(SAMPLE / "color.png")
    raw = read_depth(SAMPLE / "depth.png", scale=5000)
    K = camera_preset("tum")
    net = load_predictor()
    before = net.predict(color)["normals"]
    adapt_predictor(net, color, raw, K, steps=1, boundary_weight=ADAPT_BOUNDARY_WEIGHT)  # warm-up: the time shown
    # is a running process's (the first call in a process pays the autograd and kernel set-up)
    t = time.perf_counter()
    adapted, info = adapt_predictor(net, color, raw, K, steps=args.steps, boundary_weight=ADAPT_BOUNDARY_WEIGHT)
    seconds = time.perf_counter() - t
    after = adapted.predict(color)["normals"]
    targets = raw_depth_targets(raw, K, native_size(*raw.shape, net.config))  # at the network's size, masked
    tiles = [color, colorize_normals(targets.normals),
             colorize_normals(before), colorize_normals(after)]
    titles = ["color (a room the network never saw)", "raw-depth normals (the adaptation's target)",
              "predicted normals, as shipped", f"after {args.steps} adaptation steps ({seconds:.1f} s)"]
    h = 240
    row = []
    for tile, title in zip(tiles, titles):
        tile = cv2.resize(np.ascontiguousarray(tile[..., :3]), (h * tile.shape[1] // tile.shape[0], h),
                          interpolation=cv2.INTER_AREA)
        bar = np.full((22, tile.shape[1], 3), 255, np.uint8)
        cv2.putText(bar, title, (4, 16), cv2.FONT_HERSHEY_SIMPLEX, 0.42, (0, 0, 0), 1, cv2.LINE_AA)
        row.append(np.vstack([bar, tile]))
    img = np.hstack(row)
    ok, png = cv2.imencode(".png", cv2.cvtColor(img, cv2.COLOR_RGB2BGR))
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    write_bytes(Path(args.out), png.tobytes())
    print(f"{args.out}: loss {info.losses[0]:.3f} -> {info.losses[-1]:.3f} rad over {args.steps} steps, {seconds:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(run_script(main))
