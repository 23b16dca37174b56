"""Benchmark the dataset builders (a script, not a test).

    .venv/bin/python benchmarks/bench_dataset.py [--scenes 20] [--views 10] [--workers 2] [--size 320x256]
                                                 [--sequence ../shared/data/7scenes-redkitchen] [--skip-fuse]
                                                 [--json out.json]

1. Synthetic views per second (complete views: scene generation, ray casting, shading with shadow rays,
   boundaries, sensor model, all PNGs written) at 320x256 with 2 processes. Goal: >= 10 views/s on 2 cores.
   A per-stage breakdown (single process) follows.
2. Fusion + rendering of the 600 7-Scenes frames at 320x240 (1 cm voxels, 4 m). Goal: < 5 minutes.

The machines are shared: run it when nothing else is busy, and compare numbers from the same machine only.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]


def bench_synth(scenes: int, views: int, workers: int, size: tuple[int, int]) -> dict:
    from depthfill.data.build_synth import build_synth_dataset

    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        stats = build_synth_dataset(tmp, n_scenes=scenes, views_per_scene=views, seed=1, size=size,
                                    workers=workers, progress=False)
        dt = time.perf_counter() - t0
    return {"views": stats["views"], "seconds": round(dt, 2), "views_per_second": round(stats["views"] / dt, 2),
            "workers": workers, "size": list(size), "hole_fraction_mean": round(stats["hole_fraction_mean"], 4)}


def bench_stages(views: int, size: tuple[int, int]) -> dict:
    """Median milliseconds per view of each stage, one process: wall time and CPU time (all threads; on a
    shared, busy machine the CPU time is the better estimate of what an idle core would take)."""
    from depthfill.data.build_synth import PNG_COMPRESSION, RAYCAST_THREADS, scene_seed, synth_intrinsics
    from depthfill.data.format import write_sample
    from depthfill.data.sensor import simulate_raw_depth
    from depthfill.render.boundaries import boundary_labels
    from depthfill.render.raycast import MeshRaycaster
    from depthfill.render.scene import generate_room, sample_camera_poses
    from depthfill.render.shade import material_table, shade_view

    t = {k: [] for k in ("scene+bvh", "poses", "raycast", "shade", "boundaries", "sensor", "write")}
    cpu = {k: [] for k in t}
    clock = time.perf_counter
    pclock = time.process_time
    K = synth_intrinsics(*size)
    with tempfile.TemporaryDirectory() as tmp:
        for s in range(3):
            a, b, c = scene_seed(5, s).spawn(3)
            t0, c0 = clock(), pclock()
            scene = generate_room(np.random.default_rng(a))
            caster = MeshRaycaster(scene.vertices, scene.triangles, object_ids=scene.object_ids,
                                   corner_normals=scene.corner_normals, nthreads=RAYCAST_THREADS)
            mats = material_table(scene)
            t["scene+bvh"].append((clock() - t0) / views)
            cpu["scene+bvh"].append((pclock() - c0) / views)
            t0, c0 = clock(), pclock()
            poses = sample_camera_poses(scene, np.random.default_rng(b), views, caster=caster, intrinsics=K)
            t["poses"].append((clock() - t0) / views)
            cpu["poses"].append((pclock() - c0) / views)
            for k, T in enumerate(poses):
                rng = np.random.default_rng(k)
                marks = [(clock(), pclock())]
                v = caster.render(K, T)
                marks.append((clock(), pclock()))
                color = shade_view(scene, caster, v, T, rng=rng, mats=mats)
                marks.append((clock(), pclock()))
                lab = boundary_labels(v.depth, v.normals, K)
                marks.append((clock(), pclock()))
                obj = np.maximum(v.object_ids, 0)
                raw = simulate_raw_depth(v.depth, K, rng=rng, normals=v.normals, ir_albedo=mats["ir_albedo"][obj],
                                         specular=mats["specular"][obj], transparent=mats["transparent"][obj],
                                         object_ids=v.object_ids)
                marks.append((clock(), pclock()))
                write_sample(tmp, f"v{s}_{k}", color=color, raw=raw, depth=v.depth, normals=v.normals, boundary=lab,
                             color_ext="png", png_compression=PNG_COMPRESSION)
                marks.append((clock(), pclock()))
                for j, key in enumerate(("raycast", "shade", "boundaries", "sensor", "write")):
                    t[key].append(marks[j + 1][0] - marks[j][0])
                    cpu[key].append(marks[j + 1][1] - marks[j][1])
    out = {"wall_ms": {k: round(float(np.median(v)) * 1000, 1) for k, v in t.items()},
           "cpu_ms": {k: round(float(np.median(v)) * 1000, 1) for k, v in cpu.items()}}
    for d in (out["wall_ms"], out["cpu_ms"]):
        d["total"] = round(sum(d.values()), 1)
    out["views_per_s_on_2_idle_cores_from_cpu_time"] = round(2000.0 / out["cpu_ms"]["total"], 1)
    return out


def bench_fuse(sequence: Path) -> dict:
    from depthfill.data.build_fused import build_fused_dataset
    from depthfill.data.sequences import read_sequence

    seq = read_sequence(sequence)
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        stats = build_fused_dataset(seq, tmp, size=(320, 240), voxel_size=0.01, progress=False, save_mesh=False)
        dt = time.perf_counter() - t0
    stats["wall_seconds"] = round(dt, 2)
    return stats


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenes", type=int, default=20)
    ap.add_argument("--views", type=int, default=10, help="views per scene")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--size", default="320x256")
    ap.add_argument("--sequence", default=str(REPO.parent / "shared" / "data" / "7scenes-redkitchen"))
    ap.add_argument("--skip-fuse", action="store_true")
    ap.add_argument("--skip-synth", action="store_true")
    ap.add_argument("--json", default=None, help="also write the results here")
    args = ap.parse_args(argv)
    size = tuple(int(x) for x in args.size.split("x"))
    res = {"cpu_count": os.cpu_count(), "load_average_before": os.getloadavg()}
    if not args.skip_synth:
        res["synth_stages_ms"] = bench_stages(args.views, size)
        print("stages (ms/view):", res["synth_stages_ms"], flush=True)
        res["synth"] = bench_synth(args.scenes, args.views, args.workers, size)
        print("synth:", res["synth"], flush=True)
    if not args.skip_fuse:
        if Path(args.sequence).is_dir():
            res["fuse_7scenes"] = bench_fuse(Path(args.sequence))
            print("fuse:", res["fuse_7scenes"], flush=True)
        else:
            print(f"skipping fusion: no sequence at {args.sequence}", file=sys.stderr)
    res["load_average_after"] = os.getloadavg()
    if args.json:
        Path(args.json).write_text(json.dumps(res, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
