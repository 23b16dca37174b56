"""Frames per second of `depthfill complete --input` on --engine ray against --engine local (a script, not a test).

    PYTHONPATH=. .venv/bin/python benchmarks/bench_engines.py [--frames 16] [--reps 3] [--workers 2]
                                                             [--size 640x480] [--json out.json]

A folder of N copies of the bundled TUM frame (640x480, the bundled network, 7% missing) is completed by each
engine with the same --workers, end to end as a user runs it (a fresh `python -m depthfill` process: imports,
Ray start-up, one network load per worker, every frame written). The two engines alternate, the order swapped
each repetition, so a machine whose load changes affects both alike; the ratio of the medians is reported.
A run on 2 frames gives each engine's fixed cost (start-up), so the marginal cost per frame (steady state)
is (wall(N) - wall(2)) / (N - 2).

The machines are shared: say how busy it was (the load average is recorded) and compare ratios, not times.
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from _args import positive_int, run_script

REPO = Path(__file__).resolve().parents[1]
SAMPLE = REPO / "depthfill" / "assets" / "samples" / "tum"


def make_folder(root: Path, n: int) -> Path:
    root.mkdir(parents=True)
    for i in range(n):
        shutil.copy(SAMPLE / "color.png", root / f"f{i:03d}_color.png")
        shutil.copy(SAMPLE / "depth.png", root / f"f{i:03d}_depth.png")
    return root


def run(engine: str, src: Path, out: Path, workers: int, size: str) -> float:
    cmd = [sys.executable, "-m", "depthfill", "complete", "--input", str(src), "--out", str(out),
           "--intrinsics", "525,525,319.5,239.5", "--depth-scale", "5000", "--workers", str(workers),
           "--engine", engine, "--output-size", size]
    env = dict(os.environ, OMP_NUM_THREADS="1", PYTHONPATH=str(REPO))
    t0 = time.perf_counter()
    r = subprocess.run(cmd, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if r.returncode != 0:
        raise SystemExit(f"{engine} failed:\n{r.stderr[-3000:]}")
    shutil.rmtree(out)
    return wall


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--frames", type=positive_int, default=16)
    ap.add_argument("--reps", type=positive_int, default=3)
    ap.add_argument("--workers", type=positive_int, default=2)
    ap.add_argument("--size", default="640x480", help="--output-size of the completion (default 640x480)")
    ap.add_argument("--json", default=None)
    a = ap.parse_args()
    if a.frames < 3:  # the fixed cost is the 2-frame run's excess over the per-frame cost of the long one
        ap.error("--frames must be at least 3 (a 2-frame run gives the fixed cost)")
    import numpy as np

    tmp = Path(tempfile.mkdtemp(prefix="bench_engines_"))
    try:
        big, small = make_folder(tmp / "big", a.frames), make_folder(tmp / "small", 2)
        walls: dict[tuple[str, int], list[float]] = {}
        load = [os.getloadavg()[0]]
        for rep in range(a.reps):
            order = ("local", "ray") if rep % 2 == 0 else ("ray", "local")
            for engine in order:
                for src, n in ((big, a.frames), (small, 2)):
                    w = run(engine, src, tmp / "out", a.workers, a.size)
                    walls.setdefault((engine, n), []).append(w)
                    print(f"rep {rep} {engine:5s} {n:3d} frames: {w:6.1f} s ({n / w:.2f} frames/s)", flush=True)
            load.append(os.getloadavg()[0])
        med = {k: float(np.median(v)) for k, v in walls.items()}
        res = {"frames": a.frames, "workers": a.workers, "size": a.size, "reps": a.reps,
               "load_average_1min": load, "walls_s": {f"{e}_{n}": v for (e, n), v in walls.items()}}
        for e in ("local", "ray"):
            res[f"{e}_fps_end_to_end"] = a.frames / med[(e, a.frames)]
            res[f"{e}_fixed_s"] = med[(e, 2)] - 2 * (med[(e, a.frames)] - med[(e, 2)]) / (a.frames - 2)
            res[f"{e}_marginal_s_per_frame"] = (med[(e, a.frames)] - med[(e, 2)]) / (a.frames - 2)
        res["ray_over_local_fps_end_to_end"] = res["ray_fps_end_to_end"] / res["local_fps_end_to_end"]
        res["ray_over_local_fps_steady"] = res["local_marginal_s_per_frame"] / res["ray_marginal_s_per_frame"]
        print(json.dumps(res, indent=1))
        if a.json:
            Path(a.json).write_text(json.dumps(res, indent=1) + "\n")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(run_script(main))
