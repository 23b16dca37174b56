"""Depth-to-color registration (`depthfill.register_depth`): OpenCV's registerDepth against the numpy warp.

Real 7-Scenes redkitchen frames (Kinect v1, unregistered) with the bundled `7scenes` rig at 640x480, the two
backends taking turns on each frame; per frame: the pixels one keeps and the other does not, the pixels whose
depths differ by more than 1 µm (and the largest difference), and the median time of each.

    .venv/bin/python benchmarks/bench_register.py [--data ../shared/data/7scenes-redkitchen] [--every 30]
        [--repeats 3] [--out out/bench_register]
"""
from __future__ import annotations

import argparse
import sys
import json
import time
from pathlib import Path

import numpy as np

from depthfill.geometry.register import load_rig, register_depth
from depthfill.io import read_depth
from depthfill.io.atomic import write_text
from depthfill.model.device import cpu_summary
from _args import positive_int, run_script

ROOT = Path(__file__).resolve().parents[1]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--data", default=str(ROOT.parent / "shared" / "data" / "7scenes-redkitchen"))
    ap.add_argument("--every", type=positive_int, default=30, help="every N-th depth frame (default 30: 20 frames)")
    ap.add_argument("--repeats", type=positive_int, default=3, help="timed runs of each backend per frame (default 3)")
    ap.add_argument("--out", default=str(ROOT / "out" / "bench_register"),
                    help="output folder (default out/bench_register)")
    a = ap.parse_args(argv)
    files = sorted(Path(a.data).glob("*.depth.png"))[::a.every]
    if not files:
        raise SystemExit(f"no *.depth.png in {a.data}")
    rig = load_rig("7scenes")
    times: dict = {"opencv": [], "numpy": []}
    frames = []
    for f in files:
        d = read_depth(f, scale=1000)
        out = {}
        for _ in range(a.repeats):
            for backend in times:
                t = time.perf_counter()
                out[backend] = register_depth(d, rig, backend=backend)
                times[backend].append(time.perf_counter() - t)
        o, n = out["opencv"], out["numpy"]
        both = (o > 0) & (n > 0)
        diff = np.abs(o[both] - n[both])
        frames.append({"frame": f.name, "kept_numpy": int((n > 0).sum()),
                       "mask_mismatch": int(np.count_nonzero((o > 0) != (n > 0))),
                       "depth_mismatch": int(np.count_nonzero(diff > 1e-6)),
                       "max_depth_diff_m": float(diff.max(initial=0.0))})
    med = {k: float(np.median(v)) * 1e3 for k, v in times.items()}
    summary = {"frames": len(frames), "median_ms": med, "speedup": med["numpy"] / med["opencv"],
               "mask_mismatch_max": max(r["mask_mismatch"] for r in frames),
               "depth_mismatch_max": max(r["depth_mismatch"] for r in frames),
               "max_depth_diff_m": max(r["max_depth_diff_m"] for r in frames),
               "kept_median": float(np.median([r["kept_numpy"] for r in frames])),
               "cpu": "{cpu} ({capability}, {cores} cores)".format(**cpu_summary())}
    out_dir = Path(a.out)
    out_dir.mkdir(parents=True, exist_ok=True)
    write_text(out_dir / "register.json", json.dumps({"summary": summary, "frames": frames}, indent=2))
    text = (f"{len(frames)} 7-Scenes frames (every {a.every}th), 640x480, the bundled rig: opencv "
            f"{med['opencv']:.1f} ms, numpy {med['numpy']:.1f} ms ({summary['speedup']:.1f}x); per frame at most "
            f"{summary['mask_mismatch_max']} of ~{summary['kept_median']:.0f} kept pixels differ and at most "
            f"{summary['depth_mismatch_max']} depths by > 1 µm (largest {summary['max_depth_diff_m'] * 1e3:.1f} mm). "
            f"CPU: {summary['cpu']}.\n")
    write_text(out_dir / "register.md", text)
    print(text, end="")
    return 0


if __name__ == "__main__":
    sys.exit(run_script(main))
