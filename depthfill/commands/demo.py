"""`depthfill demo`: run the main job on the bundled samples and write pictures, point clouds and records.

1. `depthfill complete` on a bundled 7-Scenes Kinect frame and a TUM frame (network + global solve with the
   bundled model, or ``--method``): completed depth, panel, PLY, JSON per frame.
2. The global optimisation on the bundled depth2depth reference frame (ClearGrasp's sample with the
   original's normals and occlusion weights), compared with the original binary's recorded output.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..samples import SAMPLES


def run_d2d_reference(out: Path) -> dict:
    from ..io import write_color, write_depth
    from ..samples import load_d2d_reference, quantize_like_depth2depth
    from ..solve import solve_depth
    from ..viz import colorize_depth, colorize_error, colorize_normals, panel

    ref = load_d2d_reference()
    raw, expected, normals, weight, K = (ref[k] for k in ("raw", "expected", "normals", "weight", "intrinsics"))
    H, W = raw.shape
    depth, info = solve_depth(raw, normals, weight, K)
    _, info = solve_depth(raw, normals, weight, K)  # second call: the symbolic analysis is reused
    q = quantize_like_depth2depth(depth)
    err = np.abs(q - expected)
    write_depth(out / "d2d-reference.completed.png", q, scale=4000, clip=True)
    vmin, vmax = float(expected.min()), float(expected.max())
    pic = panel([colorize_depth(raw, vmin=vmin, vmax=vmax), colorize_normals(normals),
                 (np.clip(weight, 0, 1) * 255).astype(np.uint8), colorize_depth(q, vmin=vmin, vmax=vmax),
                 colorize_error(err, vmax=0.005)],
                ["raw depth", "normals (input)", "occlusion weight", "completed (depthfill)",
                 "|ours - original| (0-5 mm)"], bar=(vmin, vmax), bar_after=3)
    write_color(out / "d2d-reference.panel.png", pic)
    record = {"sample": "d2d-reference", "size": [W, H], "hole_fraction": float((raw == 0).mean()),
              "vs_original_mm": {"median": float(np.median(err) * 1e3), "p99": float(np.percentile(err, 99) * 1e3),
                                 "max": float(err.max() * 1e3)},
              "solver": info.to_dict()}
    from ..io.atomic import write_text

    write_text(out / "d2d-reference.json", json.dumps(record, indent=2))
    return record


#: (folder, color file, depth file, depth units per metre, camera preset, rig). 7-Scenes color and depth are not
#: registered: its depth is registered into the color camera with the bundled rig first.
FRAMES = (("7scenes", "color.jpg", "depth.png", 1000.0, None, "7scenes"),
          ("tum", "color.png", "depth.png", 5000.0, "tum", None))


def run_frames(out: Path, *, method: str | None = None) -> list[dict]:
    from ..frame_io import frame_outputs, read_frame, write_outputs
    from ..geometry.register import load_rig
    from ..io import camera_preset
    from ..pipeline import complete

    if method is None:
        method = "ours"  # the bundled model
    records = []
    for name, color_file, depth_file, scale, camera, rig in FRAMES:
        src = SAMPLES / name
        rig = load_rig(rig) if rig else None
        color, raw = read_frame(src / color_file, src / depth_file, depth_scale=scale, rig=rig)
        K = rig.color if rig else camera_preset(camera)
        result = complete(color, raw, K, method=method)
        result = complete(color, raw, K, method=method)  # timed again, warm (model loaded, caches filled)
        paths = frame_outputs(out / name, ("panel", "ply", "json"))
        write_outputs(result, paths, color=color, raw=raw, depth_scale=scale)
        rec = result.record()
        rec.update(frame=name, hole_fraction=float((raw == 0).mean()))
        records.append(rec)
        t = rec["timings_s"]
        print(f"[demo] {name}: {raw.shape[1]}x{raw.shape[0]}, {100 * rec['hole_fraction']:.1f}% missing, "
              f"method {method}: {t['total'] * 1e3:.0f} ms"
              + (f" (network {t['network'] * 1e3:.0f} ms, solve {t['solve'] * 1e3:.0f} ms)" if "network" in t else "")
              + " -> " + ", ".join(p.name for p in paths.values()))
    return records


def run(args) -> int:
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    run_frames(out, method=args.method)
    rec = run_d2d_reference(out)
    e = rec["vs_original_mm"]
    print(f"[demo] depth2depth reference frame {rec['size'][0]}x{rec['size'][1]}, "
          f"{100 * rec['hole_fraction']:.1f}% missing: solved in {rec['solver']['total_s'] * 1e3:.1f} ms "
          f"({rec['solver']['backend']}); vs the original binary: median {e['median']:.2f} mm, "
          f"p99 {e['p99']:.2f} mm")
    print(f"[demo] wrote {out}/d2d-reference.panel.png, .completed.png, .json")
    return 0


def register(sub) -> None:
    import argparse

    p = sub.add_parser("demo", help="run the main job on the bundled sample", description=__doc__,
                       formatter_class=argparse.RawDescriptionHelpFormatter,
                       epilog="examples:\n"
                              "  depthfill demo                      # writes out/demo/*.panel.png, .ply, .json\n"
                              "  depthfill demo --out /tmp/demo --method smooth   # the Smooth baseline instead\n")
    p.add_argument("--out", default="out/demo", help="output folder (default out/demo)")
    p.add_argument("--method", default=None, help="completion method (default: ours, the bundled model)")
    p.set_defaults(func=run)
