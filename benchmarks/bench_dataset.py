"""Benchmark the dataset builders (a script, not a test).

    .venv/bin/python benchmarks/bench_dataset.py [--scenes 20] [--views 10] [--workers 2] [--size 320x256]
                                                 [--sequence ../shared/data/7scenes-redkitchen] [--skip-fuse]
                                                 [--json out.json]

1. Synthetic views per second (complete views: scene generation, ray casting, shading with shadow rays,
   boundaries, sensor model, all PNGs written) at 320x256 with 2 processes. Goal: >= 10 views/s on 2 cores.
   A per-stage breakdown (single process) follows.
2. Fusion + rendering of the 600 7-Scenes frames at 320x240 (1 cm voxels, 4 m). Goal: < 5 minutes.
3. ``--sensor-calibration DIR``: hole statistics of the real 7-Scenes raw depth against the kinect-v1 model
   applied to the same frames' D* (a fused dataset, ``--fused``), and of synthetic rooms; writes
   sensor_calibration_histogram.png and sensor_calibration_real_vs_sim.png to DIR.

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
from depthfill.io.atomic import write_text
from _args import positive_int, run_script, size_arg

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


def _depth_edges(d: np.ndarray) -> np.ndarray:
    from depthfill.data.sensor import _depth_edges as edges

    return edges(d)


def hole_stats(d: np.ndarray, hole: np.ndarray) -> dict:
    """Hole statistics within D* (d > 0): fraction, share near (<= 3 px) occluding edges, rate far from them,
    share of hole pixels in components of <= 4 px (speckle), components per 1000 pixels, and the area-weighted
    elongation (sqrt of the eigenvalue ratio of the second moments) of components of >= 12 px."""
    import cv2

    have = d > 0
    h = (hole & have).astype(np.uint8)
    e = _depth_edges(d).astype(np.uint8)
    near = cv2.distanceTransform(1 - e, cv2.DIST_L2, 3) <= 3
    n, lab, st, _ = cv2.connectedComponentsWithStats(h, connectivity=8)
    area = st[:, cv2.CC_STAT_AREA].astype(np.float64)
    yy, xx = np.nonzero(h)
    lb = lab[yy, xx]
    m = [np.bincount(lb, w, n) for w in (xx, yy, xx * xx, yy * yy, xx * yy)]
    a = np.maximum(area, 1)
    cxx = m[2] / a - (m[0] / a) ** 2 + 1 / 12
    cyy = m[3] / a - (m[1] / a) ** 2 + 1 / 12
    cxy = m[4] / a - m[0] * m[1] / a ** 2
    tr, det = cxx + cyy, cxx * cyy - cxy ** 2
    disc = np.sqrt(np.maximum(tr * tr / 4 - det, 0))
    elong = np.sqrt((tr / 2 + disc) / np.maximum(tr / 2 - disc, 1e-6))
    big = (np.arange(n) > 0) & (area >= 12)
    tot = max(int(h.sum()), 1)
    return {"frac": h.sum() / max(have.sum(), 1), "near_edge_share": (h.astype(bool) & near).sum() / tot,
            "p_hole_far_from_edge": (h.astype(bool) & ~near).sum() / max((have & ~near).sum(), 1),
            "speckle_share": float(area[1:][area[1:] <= 4].sum() / tot),
            "components_per_1k_px": (n - 1) / max(have.sum(), 1) * 1000,
            "elongation": float(np.sum(np.minimum(elong[big], 20) * area[big]) / area[big].sum()) if big.any() else np.nan}


def _mean_stats(rows: list[dict]) -> dict:
    out = {k: round(float(np.nanmean([r[k] for r in rows])), 4) for k in rows[0]}
    out["frac_p5_p50_p95"] = [round(float(v), 4) for v in np.percentile([r["frac"] for r in rows], [5, 50, 95])]
    return out


def bench_sensor_calibration(fused: Path, out_dir: Path, *, step: int = 10, sensor: str = "kinect-v1",
                             synth_scenes: int = 16, synth_views: int = 3) -> dict:
    """Real 7-Scenes holes vs the sensor model on the same D* (IR albedo guessed from color brightness) and on
    synthetic rooms (seed 99). Writes the two figures; returns the statistics."""
    import cv2
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from depthfill.data.build_synth import render_scene_views
    from depthfill.data.format import read_manifest, read_sample
    from depthfill.data.sensor import simulate_raw_depth
    from depthfill.types import as_intrinsics

    mf = read_manifest(fused)
    K = as_intrinsics(mf["intrinsics"])
    real, sim, tiles = [], [], []

    def holes_vis(have, hole):
        c = np.full(hole.shape + (3,), 255, np.uint8)
        c[~have] = (120, 120, 200)
        c[hole & have] = 0
        return c

    for i, r in enumerate(mf["samples"]):
        if i % step:
            continue
        x = read_sample(fused, r["name"], color_ext=mf["color_ext"])
        have = x["depth"] > 0
        if have.mean() < 0.5:
            continue
        lum = x["color"].astype(np.float32).mean(axis=2) / 255.0
        raw = simulate_raw_depth(x["depth"], K, sensor=sensor, rng=np.random.default_rng([7, i]),
                                 normals=x["normals"], ir_albedo=0.15 + 0.85 * lum)
        real.append(hole_stats(x["depth"], x["depth_raw"] == 0))
        sim.append(hole_stats(x["depth"], raw == 0))
        if i in (50, 250, 420):
            tiles.append(np.hstack([x["color"], holes_vis(have, x["depth_raw"] == 0), holes_vis(have, raw == 0)]))
    synth_full, synth_rows = [], []
    for s in range(synth_scenes):
        _, views = render_scene_views(99, s, views=synth_views, size=(320, 256), sensor=sensor)
        for v in views:
            synth_full.append(float((v.raw == 0).mean()))
            synth_rows.append(hole_stats(v.depth, v.raw == 0))
            if s == 3 and len(tiles) < 4:
                h = tiles[0].shape[0]
                syn = np.hstack([v.color, holes_vis(v.depth > 0, v.raw == 0)])
                syn = cv2.resize(syn, (int(syn.shape[1] * h / syn.shape[0]), h), interpolation=cv2.INTER_NEAREST)
                tiles.append(np.pad(syn, ((0, 0), (0, tiles[0].shape[1] - syn.shape[1]), (0, 0)), constant_values=255))
    res = {"7scenes_real": _mean_stats(real), "7scenes_model": _mean_stats(sim), "synth_within_dstar": _mean_stats(synth_rows),
           "frames": len(real), "corr_real_model": round(float(np.corrcoef([r["frac"] for r in real],
                                                                           [r["frac"] for r in sim])[0, 1]), 3),
           "synth_views": len(synth_full), "synth_full_frame_mean": round(float(np.mean(synth_full)), 4),
           "synth_full_frame_p5_p50_p95": [round(float(v), 4) for v in np.percentile(synth_full, [5, 50, 95])],
           "synth_full_frame_over_50pct": round(float(np.mean(np.array(synth_full) > 0.5)), 3)}
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    from PIL import Image

    Image.fromarray(np.vstack(tiles)).quantize(colors=128).save(out_dir / "sensor_calibration_real_vs_sim.png", optimize=True)
    fig, ax = plt.subplots(figsize=(6.4, 3.4), dpi=100)
    bins = np.linspace(0, 0.6, 31)
    rf, sf = [r["frac"] for r in real], [r["frac"] for r in sim]
    ax.hist(rf, bins=bins, density=True, alpha=0.6, label=f"7-Scenes real raw ({len(rf)} frames), mean {np.mean(rf):.1%}")
    ax.hist(sf, bins=bins, density=True, histtype="step", lw=1.5,
            label=f"{sensor} model on the same D*, mean {np.mean(sf):.1%}")
    ax.hist(synth_full, bins=bins, density=True, alpha=0.45,
            label=f"synthetic rooms, {sensor} ({len(synth_full)} views), mean {np.mean(synth_full):.1%}")
    for k, (nm, v) in enumerate((("TUM", 0.192), ("SUN RGB-D", 0.182))):
        ax.axvline(v, color=f"C{k + 3}", ls="--", label=f"{nm} sample frame {v:.1%}")
    ax.set_xlabel("fraction of pixels without depth (7-Scenes: within D*)")
    ax.set_ylabel("density")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out_dir / "sensor_calibration_histogram.png")
    plt.close(fig)
    return res


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenes", type=positive_int, default=20)
    ap.add_argument("--views", type=positive_int, default=10, help="views per scene")
    ap.add_argument("--workers", type=positive_int, default=2)
    ap.add_argument("--size", type=size_arg, default="320x256")
    ap.add_argument("--sequence", default=str(REPO.parent / "shared" / "data" / "7scenes-redkitchen"))
    ap.add_argument("--skip-fuse", action="store_true")
    ap.add_argument("--skip-synth", action="store_true")
    ap.add_argument("--json", default=None, help="also write the results here")
    ap.add_argument("--sensor-calibration", default=None, metavar="DIR",
                    help="also compare real and simulated holes; figures go to DIR (e.g. docs/img)")
    ap.add_argument("--fused", default=str(REPO / "runs" / "data" / "7scenes-reg-al"),
                    help="fused 7-Scenes dataset for --sensor-calibration")
    args = ap.parse_args(argv)
    size = args.size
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
    if args.sensor_calibration:
        res["sensor_calibration"] = bench_sensor_calibration(Path(args.fused), Path(args.sensor_calibration))
        print("sensor calibration:", json.dumps(res["sensor_calibration"]), flush=True)
    res["load_average_after"] = os.getloadavg()
    if args.json:
        write_text(args.json, json.dumps(res, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(run_script(main))
