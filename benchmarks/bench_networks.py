"""The bundled networks and runtimes side by side end to end: model="compact" (the default) and model="fast"
(width 8), each on torch and on ONNX Runtime (runtime="torch" / "onnx").

The same 20 distinct 7-Scenes frames (500-599, every 5th) resampled to each size, one Completer per network and
runtime (the default threads: measured per call), model warm; the configurations take turns frame by frame, 3
passes, idle and with a CPU hog on every core (bench_complete.py's); wall time around the call, medians, and the
network / solve stage medians.

    .venv/bin/python benchmarks/bench_networks.py [--sizes 320x256,640x480] [--configs compact:torch,fast:onnx]
        [--out out/bench_networks]
"""
from __future__ import annotations

import argparse
import sys
import json
import time
from pathlib import Path

import numpy as np

from bench_complete import Hog, frames_at, read_frame
from depthfill import Completer
from depthfill._threads import available_cores
from depthfill.io import camera_preset
from depthfill.io.atomic import write_text
from depthfill.model.device import cpu_summary
from _args import positive_int, run_script, sizes_arg

K = camera_preset("kinect-v1")  # the 7-Scenes frames, as bench_complete.py reads them
CONFIGS = "compact:torch,compact:onnx,fast:torch,fast:onnx"  # network:runtime


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", type=sizes_arg, default="320x256,640x480")
    ap.add_argument("--configs", default=CONFIGS, help=f"network:runtime pairs (default {CONFIGS})")
    ap.add_argument("--rounds", type=positive_int, default=3)
    ap.add_argument("--out", default=str(Path(__file__).resolve().parents[1] / "out" / "bench_networks"))
    args = ap.parse_args()
    MODELS = tuple(args.configs.split(","))
    raw = [read_frame(i) for i in range(500, 600, 5)]
    rows = []
    for w, h in args.sizes:
        size = f"{w}x{h}"
        frames, K2 = frames_at(raw, K, (w, h))
        comps = {m: Completer(K2, (w, h), model=m.split(":")[0], runtime=m.split(":")[1], device="cpu")
                 for m in MODELS}
        for cp in comps.values():
            cp(*frames[0])
        for cond in ("idle", "load"):
            walls = {m: [] for m in MODELS}
            stages = {m: [] for m in MODELS}
            hog = Hog(available_cores()) if cond == "load" else None
            if hog:
                hog.__enter__()
            try:
                for _ in range(args.rounds):
                    for c, d in frames:
                        for m, cp in comps.items():
                            t0 = time.perf_counter()
                            res = cp(c, d)
                            walls[m].append(time.perf_counter() - t0)
                            stages[m].append((res.timings["network"], res.timings["solve"]))
            finally:
                if hog:
                    hog.__exit__(None, None, None)
            for m in MODELS:
                net, solve = np.median(np.array(stages[m]), axis=0)
                rows.append({"size": size, "condition": cond, "model": m, "calls": len(walls[m]),
                             "median_ms": 1e3 * float(np.median(walls[m])), "network_ms": 1e3 * float(net),
                             "solve_ms": 1e3 * float(solve)})
                print(json.dumps(rows[-1]), flush=True)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    write_text(out / "networks.json", json.dumps({"meta": {"cpu": cpu_summary(), "rounds": args.rounds}, "rows": rows},
                                                 indent=2))
    by = {(r["size"], r["condition"], r["model"]): r for r in rows}
    lines = ["| size | network:runtime | idle | network / solve (idle) | under load (x idle) |", "|---|---|---|---|---|"]
    for size in (f"{w}x{h}" for w, h in args.sizes):
        for m in MODELS:
            i, ld = by[(size, "idle", m)], by[(size, "load", m)]
            lines.append(f"| {size} | {m} | {i['median_ms']:.0f} ms | {i['network_ms']:.0f} / {i['solve_ms']:.0f} ms | "
                         f"{ld['median_ms']:.0f} ms ({ld['median_ms'] / i['median_ms']:.1f}x) |")
    c = cpu_summary()
    lines += ["", f"CPU: {c['cpu']} ({c['capability']}; network in {c['precision']}), {c['cores']} cores; "
              f"the configurations take turns frame by frame ({args.rounds} passes over 20 frames)."]
    write_text(out / "networks.md", "\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    sys.exit(run_script(main))
