"""Figures and numbers of docs/dataset.md (a script, not a test).

    .venv/bin/python benchmarks/dataset_figures.py --fused runs/data/7scenes-reg-al --synth runs/data/synth \
        [--sequence ../shared/data/7scenes-redkitchen] [--out out/img]     # --out docs/img: the docs' figures

Writes OUT/dataset_{synth,7scenes}_stages.png, sensor_hole_histogram.png, sensor_real_vs_sim.png and
prints the calibration numbers as JSON.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
from _args import positive_int, run_script

REPO = Path(__file__).resolve().parents[1]


def depth_vis(d: np.ndarray, dmax: float) -> np.ndarray:
    import cv2

    x = np.clip(d / dmax, 0, 1)
    c = cv2.applyColorMap((x * 255).astype(np.uint8), cv2.COLORMAP_TURBO)[..., ::-1]
    c[d == 0] = 0
    return c


def normals_vis(n: np.ndarray) -> np.ndarray:
    """OpenGL-frame normals (x right, y up, z toward the camera) as RGB = (n + 1) / 2; invalid black."""
    from depthfill.geometry import opencv_to_opengl

    g = opencv_to_opengl(n)
    c = ((g + 1) * 0.5 * 255).clip(0, 255).astype(np.uint8)
    c[~np.any(n != 0, axis=-1)] = 0
    return c


def boundary_vis(b: np.ndarray) -> np.ndarray:
    c = np.zeros(b.shape + (3,), np.uint8)
    c[b == 1] = (255, 60, 40)
    c[b == 2] = (60, 220, 60)
    return c


def label(img: np.ndarray, text: str) -> np.ndarray:
    import cv2

    img = np.ascontiguousarray(img)
    cv2.rectangle(img, (0, 0), (8 + 8 * len(text), 18), (0, 0, 0), -1)
    cv2.putText(img, text, (4, 13), cv2.FONT_HERSHEY_SIMPLEX, 0.42, (255, 255, 255), 1, cv2.LINE_AA)
    return img


def save_png(path: Path, rgb: np.ndarray, colors: int = 192) -> int:
    """Palette PNG (keeps docs figures small). Returns the file size in bytes."""
    from PIL import Image

    Image.fromarray(rgb).quantize(colors=colors, method=Image.Quantize.MEDIANCUT).save(path, optimize=True)
    return path.stat().st_size


def stages_panel(s: dict) -> np.ndarray:
    dmax = float(np.percentile(s["depth"][s["depth"] > 0], 99)) if np.any(s["depth"] > 0) else 5.0
    tiles = [label(s["color"], "color"), label(depth_vis(s["depth_raw"], dmax), "raw depth"),
             label(depth_vis(s["depth"], dmax), "completed D*"), label(normals_vis(s["normals"]), "normals"),
             label(boundary_vis(s["boundary"]), "boundaries")]
    return np.hstack(tiles)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--fused", default=str(REPO / "runs/data/7scenes-reg-al"))
    ap.add_argument("--synth", default=str(REPO / "runs/data/synth"))
    ap.add_argument("--sequence", default=str(REPO.parent / "shared/data/7scenes-redkitchen"))
    ap.add_argument("--samples", default=str(REPO.parent / "shared/data/rgbd-samples"))
    ap.add_argument("--out", default=str(REPO / "out/img"), help="folder (default out/img; the docs' are docs/img)")
    ap.add_argument("--synth-name", default="s00003_v002")
    ap.add_argument("--fused-name", default="frame-000250")
    ap.add_argument("--step", type=positive_int, default=1, help="simulate holes on every STEP-th fused frame")
    args = ap.parse_args(argv)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from depthfill.data.format import read_manifest, read_sample
    from depthfill.data.sensor import simulate_raw_depth
    from depthfill.io import read_depth
    from depthfill.types import as_intrinsics

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    res: dict = {}
    fused, synth = Path(args.fused), Path(args.synth)
    ms = read_manifest(synth)
    mf = read_manifest(fused)
    s = read_sample(synth, args.synth_name, color_ext=ms["color_ext"])
    res["size_synth_stages"] = save_png(out / "dataset_synth_stages.png", stages_panel(s))
    f = read_sample(fused, args.fused_name, color_ext=mf["color_ext"])
    res["size_7scenes_stages"] = save_png(out / "dataset_7scenes_stages.png", stages_panel(f))

    # real holes vs the sensor model applied to the same geometry (the rendered 7-Scenes D*)
    K = as_intrinsics(mf["intrinsics"])
    real, sim, names = [], [], [r["name"] for r in mf["samples"]]
    pick = None
    for i, name in enumerate(names):
        if i % args.step and name != args.fused_name:
            continue
        x = read_sample(fused, name, color_ext=mf["color_ext"])
        have = x["depth"] > 0
        if have.mean() < 0.5:
            continue
        lum = x["color"].astype(np.float32).mean(axis=2) / 255.0
        raw_sim = simulate_raw_depth(x["depth"], K, sensor="kinect-v1", rng=np.random.default_rng([7, i]),
                                     normals=x["normals"], ir_albedo=0.15 + 0.85 * lum)
        real.append(float(np.mean((x["depth_raw"] == 0) & have) / have.mean()))
        sim.append(float(np.mean((raw_sim == 0) & have) / have.mean()))
        if name == args.fused_name:
            pick = (x, raw_sim)
    res["7scenes_holes_within_dstar_real_mean"] = float(np.mean(real))
    res["7scenes_holes_within_dstar_sim_mean"] = float(np.mean(sim))
    res["7scenes_holes_within_dstar_corr"] = float(np.corrcoef(real, sim)[0, 1])
    if pick is not None:
        x, raw_sim = pick
        dmax = float(np.percentile(x["depth"][x["depth"] > 0], 99))
        panel = np.hstack([label(x["color"], "color"), label(depth_vis(x["depth_raw"], dmax), "real Kinect raw"),
                           label(depth_vis(raw_sim, dmax), "simulated (kinect-v1 on D*)")])
        sv = read_sample(synth, args.synth_name, color_ext=ms["color_ext"])
        dm2 = float(np.percentile(sv["depth"][sv["depth"] > 0], 99))
        h = panel.shape[0]
        import cv2

        syn = [cv2.resize(t, (int(t.shape[1] * h / t.shape[0]), h), interpolation=cv2.INTER_NEAREST)
               for t in (label(sv["color"], "synthetic color"), label(depth_vis(sv["depth_raw"], dm2), "synthetic raw"),
                         label(depth_vis(sv["depth"], dm2), "synthetic D*"))]
        syn = np.hstack(syn)[:, : panel.shape[1]]
        if syn.shape[1] < panel.shape[1]:
            syn = np.pad(syn, ((0, 0), (0, panel.shape[1] - syn.shape[1]), (0, 0)))
        res["size_real_vs_sim"] = save_png(out / "sensor_real_vs_sim.png", np.vstack([panel, syn]))

    # hole-fraction histogram: real 7-Scenes frames (native 640x480) vs synthetic views
    # real per-frame fractions: from the fused dataset's manifest (raw resized to 320x240 by nearest neighbour)
    real_native = [r["hole_fraction"] for r in mf["samples"]]
    synth_h = [r["hole_fraction"] for r in ms["samples"]]
    others = {}
    sp = Path(args.samples) / "other_formats"
    if sp.is_dir():
        others["TUM"] = float(np.mean(read_depth(sp / "TUM_depth.png", scale=5000) == 0))
        others["SUN RGB-D"] = float(np.mean(read_depth(sp / "SUN_depth.png", encoding="sun-rgbd") == 0))
    res["7scenes_hole_mean"] = float(np.mean(real_native)) if real_native else None
    res["7scenes_hole_p5_p50_p95"] = [float(v) for v in np.percentile(real_native, [5, 50, 95])] if real_native else None
    res["synth_hole_mean"] = float(np.mean(synth_h))
    res["synth_hole_p5_p50_p95"] = [float(v) for v in np.percentile(synth_h, [5, 50, 95])]
    res["single_frames"] = others
    fig, ax = plt.subplots(figsize=(6.4, 3.4), dpi=100)
    bins = np.linspace(0, 0.7, 36)
    if real_native:
        ax.hist(real_native, bins=bins, density=True, alpha=0.6, label=f"7-Scenes raw (600 frames), mean {np.mean(real_native):.1%}")
    ax.hist(sim, bins=bins, density=True, histtype="step", lw=1.5,
            label=f"kinect-v1 model on 7-Scenes D* ({len(sim)} frames), mean {np.mean(sim):.1%}")
    ax.hist(synth_h, bins=bins, density=True, alpha=0.45, label=f"synthetic kinect-v1 ({len(synth_h)} views), mean {np.mean(synth_h):.1%}")
    for k, (nm, v) in enumerate(others.items()):
        ax.axvline(v, color=f"C{k + 3}", ls="--", label=f"{nm} sample frame {v:.1%}")
    ax.set_xlabel("fraction of pixels without depth")
    ax.set_ylabel("density")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "sensor_hole_histogram.png")
    res["size_hist"] = (out / "sensor_hole_histogram.png").stat().st_size
    print(json.dumps(res, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(run_script(main))
