"""End-to-end speed of a completion as a user waits for it: wall time around the call, distinct real frames.

Frames: 7-Scenes redkitchen frames 500-599, every 5th (20 distinct frames; each is completed ``--rounds`` times
per condition, default 3, the thread settings taking turns on every frame), resampled to each size with their
intrinsics. A depthfill.Completer per size, loaded and warmed
up on a frame outside the set (process start-up and the first call are excluded), batch 1.

Conditions, run side by side in one process:
- "idle": nothing started by the benchmark (other users of the machine are not controlled: say so).
- "load": a CPU hog on every core (one process per core multiplying 256x256 float64 matrices in a loop with
  one BLAS thread), started and stopped by this script.
each with the default threads ("auto": measured per call, every core when the machine was idle since the
previous frame, else 1), with 1 thread and with threads = cores (what torch takes by default), so the ratio
load/idle shows what the thread rule buys.

Also: the frames as one sequence through ``Completer.stream(workers=cores)`` (frames completed in one process
per core, results in order: the per-frame cost of a sequence, worker start-up excluded), the solve of each frame's system by scipy.sparse.linalg.spsolve (every 4th frame), the ratio to the
paper's 1.8 s per 320x256 frame (GPU + CPU), and the single-frame CLI's wall time (a fresh
``python -m depthfill complete`` at 640x480, start-up included).

    .venv/bin/python benchmarks/bench_complete.py [--sizes 320x256,640x480] [--out out/bench_complete]
"""
from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from depthfill import Completer
from depthfill._threads import available_cores
from depthfill.geometry import resize_with_intrinsics
from depthfill.io import camera_preset, read_color
from depthfill.io.depth import read_raw_uint16
from depthfill.io.atomic import write_text
from depthfill.model.device import cpu_summary
from _args import positive_int, run_script, sizes_arg, slice_arg

REPO = Path(__file__).resolve().parents[1]
DATA = REPO.parent / "shared" / "data" / "7scenes-redkitchen"
PAPER_S = 1.8  # Zhang & Funkhouser 2018: 1.8 s per 320x256 frame (network on a GPU, solve on a CPU)


def read_frame(i: int):
    color = read_color(DATA / f"frame-{i:06d}.color.jpg")
    raw = read_raw_uint16(DATA / f"frame-{i:06d}.depth.png")
    return color, np.where(raw == 65535, 0, raw).astype(np.float32) / 1000.0


def frames_at(frames, K, size):
    """(color, depth) frames and their intrinsics ``K`` resampled to ``size`` = (width, height): colour by area,
    depth nearest (no mixed depths). Returns (frames, intrinsics at ``size``)."""
    out = []
    for c, d in frames:
        c2, K2 = resize_with_intrinsics(c, K, size, interpolation="area")
        d2, _ = resize_with_intrinsics(d, K, size, interpolation="nearest")
        out.append((c2, d2))
    return out, K2


def _hog(stop):
    os.environ["OPENBLAS_NUM_THREADS"] = "1"
    from threadpoolctl import threadpool_limits

    threadpool_limits(1)
    a = np.random.default_rng(0).random((256, 256))
    while not stop.is_set():
        a = a @ a
        a /= np.abs(a).max()


class Hog:
    """One busy process per core while the block runs."""

    def __init__(self, n: int):
        self.n = n

    def __enter__(self):
        ctx = mp.get_context("spawn")
        self.stop = ctx.Event()
        self.procs = [ctx.Process(target=_hog, args=(self.stop,), daemon=True) for _ in range(self.n)]
        for p in self.procs:
            p.start()
        time.sleep(2.0)  # let them start
        return self

    def __exit__(self, *exc):
        self.stop.set()
        for p in self.procs:
            p.join(timeout=5)
            if p.is_alive():
                p.terminate()


def time_frames(completers: dict, frames, rounds: int = 1) -> dict:
    """{key: wall seconds of each call}: ``rounds`` passes over the distinct ``frames``, the completers taking
    turns on every frame (their order rotating), so that the machine's drift hits them alike."""
    walls: dict = {k: [] for k in completers}
    keys = list(completers)
    n = 0
    for _ in range(rounds):
        for c, d in frames:
            for k in keys[n % len(keys):] + keys[:n % len(keys)]:
                t0 = time.perf_counter()
                completers[k](c, d)
                walls[k].append(time.perf_counter() - t0)
            n += 1
    return walls


def spsolve_times(frames, K, completer):
    """Seconds of scipy's spsolve on the system each frame's completion solves (network outputs reused)."""
    import scipy.sparse.linalg as spla

    from depthfill.solve import assemble_system

    out = []
    for c, d in frames:
        res = completer(c, d)
        S = assemble_system(d, res.normals, res.weight, res.intrinsics)
        t0 = time.perf_counter()
        spla.spsolve(S.A, S.b)
        out.append(time.perf_counter() - t0)
    return out


def cli_wall(repeats: int = 3, model=None, runtime: str = "auto"):
    """Median wall time of a fresh single-frame `python -m depthfill complete` at 640x480 (``--model`` when given,
    ``--runtime``)."""
    walls = []
    with tempfile.TemporaryDirectory() as tmp:
        cmd = [sys.executable, "-m", "depthfill", "complete", "--color", str(DATA / "frame-000500.color.jpg"),
               "--depth", str(DATA / "frame-000500.depth.png"), "--camera", "kinect-v1", "-o", f"{tmp}/out.png", "--runtime", runtime] + ([] if model is None else ["--model", str(model)])
        for _ in range(repeats):
            t0 = time.perf_counter()
            subprocess.run(cmd, check=True, capture_output=True, cwd=REPO)
            walls.append(time.perf_counter() - t0)
        imports = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            subprocess.run([sys.executable, "-c", "import torch"], check=True)
            imports.append(time.perf_counter() - t0)
    return {"median_s": float(np.median(walls)), "runs_s": walls, "import_torch_s": float(np.median(imports)),
            "import_torch_runs_s": imports}


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--model", default=None, help="checkpoint or bundled network name (default: the default network)")
    ap.add_argument("--runtime", default="auto", choices=("auto", "torch", "onnx"),
                    help="what runs the network (default auto, what complete() does)")
    ap.add_argument("--sizes", type=sizes_arg, default="320x256,640x480")
    ap.add_argument("--frames", type=slice_arg, default="500:600:5", help="START:STOP:STEP of 7-Scenes frames (default 20 frames)")
    ap.add_argument("--rounds", type=positive_int, default=3,
                    help="passes over the frames per condition (the median is over all calls; default 3)")
    ap.add_argument("--no-load", action="store_true", help="skip the under-load condition")
    ap.add_argument("--no-cli", action="store_true", help="skip the single-frame CLI timing")
    ap.add_argument("--out", default=str(REPO / "out" / "bench_complete"))
    args = ap.parse_args()
    if not DATA.exists():
        raise SystemExit(f"needs {DATA}")
    loadavg_start = os.getloadavg()
    start, stop, step = args.frames
    ids = list(range(start, stop, step))
    raw_frames = [read_frame(i) for i in ids]
    warm = read_frame(ids[0] - 1 if ids[0] > 0 else stop)  # a frame outside the timed ones
    K = camera_preset("kinect-v1")
    cores = available_cores()
    thread_settings = [None] + sorted({1, cores})  # None: the default, measured per call (measured_threads)
    rows = []
    for w, h in args.sizes:
        fr, K2 = frames_at(raw_frames + [warm], K, (w, h))
        frames, warm_frame = fr[:-1], fr[-1]
        completers = {t: Completer(K2, (w, h), model=args.model, device="cpu", threads=t, runtime=args.runtime)
                      for t in thread_settings}
        label = {t: "auto" if t is None else str(t) for t in thread_settings}
        for comp in completers.values():
            comp(*warm_frame)
        row = {"size": f"{w}x{h}", "frames": len(frames), "rounds": args.rounds, "missing_mean": float(np.mean([(d == 0).mean() for _, d in frames])),
               "precision": completers[thread_settings[0]].predictor.precision,
               "runtime": completers[thread_settings[0]].predictor.describe().get("engine", "torch"),
               "batch": 1, "median_ms": {}}
        conditions = [("idle", None)] + ([] if args.no_load else [("load", cores)])
        for cond, hog in conditions:
            ctx = Hog(hog) if hog else None
            if ctx:
                ctx.__enter__()
            try:
                for t, walls in time_frames(completers, frames, args.rounds).items():
                    row["median_ms"][f"{cond}_threads{label[t]}"] = 1e3 * float(np.median(walls))
            finally:
                if ctx:
                    ctx.__exit__(None, None, None)
        # per-stage medians (idle, default threads), before the stream's worker processes run (their exit would
        # share the cores with these frames)
        comp = completers[None]
        stages = {}
        for c, d in frames:
            for k, v in comp(c, d).timings.items():
                stages.setdefault(k, []).append(1e3 * v)
        row["stages_idle_ms"] = {k: float(np.median(v)) for k, v in stages.items()}
        # a sequence through Completer.stream with one worker process per core: per-frame cost from the first
        # result to the last (the workers' start-up excluded), the 20 frames twice over
        seq = []
        for _ in range(2):
            stamps = [time.perf_counter() for _ in comp.stream(frames * 2, workers=cores)]
            seq.append((stamps[-1] - stamps[0]) / (len(stamps) - 1))
        row["stream_ms_per_frame_idle"] = 1e3 * float(np.median(seq))
        # the spsolve reference on every 4th frame
        sp = spsolve_times(frames[::4], K2, comp)
        ours_solve = [comp(c, d).timings["solve"] for c, d in frames[::4]]
        row["spsolve_ms"] = 1e3 * float(np.median(sp))
        row["solve_speedup_vs_spsolve"] = float(np.median(np.array(sp) / np.array(ours_solve)))
        t_idle = row["median_ms"]["idle_threadsauto"]
        row["end_to_end_vs_spsolve_solve"] = row["spsolve_ms"] / t_idle
        row["paper_ratio"] = PAPER_S * 1e3 / t_idle
        if not args.no_load:
            row["load_over_idle"] = {label[t]: row["median_ms"][f"load_threads{label[t]}"]
                                     / row["median_ms"][f"idle_threads{label[t]}"] for t in thread_settings}
        rows.append(row)
        print(json.dumps(row), flush=True)
    result = {"meta": {"machine": platform.processor() or platform.machine(), "cores": cores, "cpu": cpu_summary(),
                       "model": args.model or "compact (the default)", "runtime": args.runtime,
                       "default_threads": "measured per call (auto)", "loadavg_at_start": loadavg_start,
                       "loadavg_at_end": os.getloadavg(),
                       "note": "wall time around Completer(...)(color, depth) on distinct real frames, model warm; "
                               "'idle' = no hog started by the benchmark (other users of the machine not "
                               "controlled), 'load' = one busy process per core"},
              "rows": rows}
    if not args.no_cli:
        result["cli_640x480"] = cli_wall(model=args.model, runtime=args.runtime)
        print(json.dumps(result["cli_640x480"]))
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    write_text(out / "complete.json", json.dumps(result, indent=2))
    ts = ["auto" if t is None else str(t) for t in thread_settings]
    lines = ["| size | frames | missing | " + " | ".join(f"idle, {t} thr" for t in ts) + " | "
             + ("".join(f"load, {t} thr | " for t in ts) if not args.no_load else "")
             + "sequence (stream, 1 process/core), idle | network / solve (idle) | spsolve of the frame | vs paper 1.8 s |",
             "|---|---|---|" + "---|" * (len(ts) * (1 if args.no_load else 2) + 4)]
    for r in rows:
        m = r["median_ms"]
        cells = [f"{m[f'idle_threads{t}']:.0f} ms" for t in ts]
        if not args.no_load:
            cells += [f"{m[f'load_threads{t}']:.0f} ms ({r['load_over_idle'][t]:.1f}x)" for t in ts]
        s = r["stages_idle_ms"]
        lines.append(f"| {r['size']} | {r['frames']} | {100 * r['missing_mean']:.0f}% | " + " | ".join(cells)
                     + f" | {r['stream_ms_per_frame_idle']:.0f} ms/frame | {s['network']:.0f} / {s['solve']:.0f} ms | {r['spsolve_ms']:.0f} ms "
                     f"({r['end_to_end_vs_spsolve_solve']:.1f}x our whole frame) | {r['paper_ratio']:.0f}x faster |")
    if "cli_640x480" in result:
        c = result["cli_640x480"]
        lines.append(f"\nSingle-frame CLI at 640x480 (fresh process, start-up included): {c['median_s']:.2f} s "
                     f"median of {len(c['runs_s'])}; `import torch` alone: {c['import_torch_s']:.2f} s.")
    la0, la1 = result["meta"]["loadavg_at_start"], result["meta"]["loadavg_at_end"]
    cpu = result["meta"]["cpu"]
    lines.append(f"\nCPU: {cpu['cpu']} ({cpu['capability']}; network in {cpu['precision']}"
                 + ("" if cpu["bf16"] else ": no bf16 on this CPU") + ").")
    lines.append(f"\n{cores} cores; 1-minute load average {la0[0]:.1f} at the start, {la1[0]:.1f} at the end "
                 "(other users' work included: 'idle' means no hog started by this benchmark).")
    write_text(out / "complete.md", "\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    sys.exit(run_script(main))
