"""`depthfill calibrate-rig`: estimate the color camera of an unregistered depth/color sequence."""
from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from ..errors import InputError

#: Fewer frames than this give an unstable rig estimate (measured: TUM fr3 cabinet, 3 frames: fy/fx 1.088, a 38 mm
#: y-baseline; all 58: 1.035, a 17 mm x-baseline).
MIN_GOOD_FRAMES = 10

#: A fit whose edge-alignment score is less than this many times the score without registration (identity) is
#: warned as a sequence that is registered already: measured 2.32x on 7-Scenes' unregistered Kinect (every 20th
#: of frames 0-599), 1.19x and 1.06x on TUM fr3/cabinet and fr1/rpy, whose depth the driver registered to color
#: (the cabinet's fit would shift pixels ~6 px at 1.5 m: fy/fx 1.035, a 17 mm x-baseline).
REGISTERED_SCORE_RATIO = 1.5
#: A fit whose color fx and fy differ by more than this fraction, or whose baseline is longer than this (metres),
#: is refused as implausible (not written; --force writes it): RGB-D sensors have square pixels and cameras a few
#: cm apart; measured on 7-Scenes: every 10th of frames 0-299 gave fx / fy 604.9 / 475.5, every 30th a 1.4 m
#: baseline; every 20th of 0-599 525.5 / 528.0 and 25 mm.
MAX_ANISOTROPY = 0.05
MAX_BASELINE_M = 0.10


def auto_frames(n: int) -> list[int]:
    """--frames auto for a sequence of ``n`` frames: every 20th of the first 600 (the bundled 7scenes rig's), or for
    a shorter sequence about 30 frames spread over all of it (every frame below 60)."""
    return list(range(0, 600, 20)) if n >= 600 else list(range(0, n, max(1, n // 30)))


def _frames(args):
    """The folder's frames (any layout `complete --input` reads; no poses needed), the depth camera's intrinsics
    (the flags', else the layout's), and a reader of frame i: (color as recorded, depth in metres)."""
    from ..data.folders import detect_layout
    from ..io import read_color, read_depth
    from ._args import flag_intrinsics

    layout = detect_layout(Path(args.sequence_dir), args.layout)
    K = flag_intrinsics(args)
    K = K if K is not None else layout.intrinsics
    if K is None:
        raise InputError(f"{args.sequence_dir}: no camera intrinsics in this folder (layout {layout.layout}): give the "
                         "depth camera's with --camera NAME, --intrinsics fx,fy,cx,cy or --intrinsics-json K.json")
    scale = args.depth_scale if args.depth_scale is not None else layout.depth_scale
    if not (np.isfinite(scale) and scale > 0):
        raise InputError(f"--depth-scale must be > 0 units per metre, got {scale}")
    encoding = args.depth_encoding or layout.encoding
    invalid = layout.invalid_value if layout.invalid_value is not None else 65535

    def read(i: int):
        fr = layout.frames[i]
        return read_color(fr.color), read_depth(fr.depth, scale=scale, invalid_value=invalid, encoding=encoding)
    return layout, K, read


def _run(args) -> int:
    from ..data.build_fused import parse_frame_ranges
    from ..geometry import fit_intrinsics
    from ..geometry.register import estimate_rig, write_rig_json

    layout, K_flags, read = _frames(args)
    from ..io.atomic import check_output_path

    check_output_path(args.output, suffixes=(".json",), what="-o")
    if Path(args.output).exists() and not args.overwrite:
        raise InputError(f"-o {args.output} exists (a rig of yours?): give another name, or --overwrite to replace it")
    n = len(layout.frames)
    if args.frames == "auto":
        idx = auto_frames(n)
    else:
        idx = parse_frame_ranges(args.frames, n)
    if len(idx) < 3:
        raise InputError(f"--frames selects {len(idx)} frames; use at least 3 from different viewpoints")
    if len(idx) < MIN_GOOD_FRAMES:
        print(f"[calibrate-rig] warning: fitting on {len(idx)} frames; with fewer than {MIN_GOOD_FRAMES} the "
              "estimate is unstable (give more with --frames)", file=sys.stderr)
    c0, d0 = read(idx[0])
    K = fit_intrinsics(K_flags, d0.shape[1], d0.shape[0], what="the depth image")
    frames = (read(i) for i in idx)
    if not args.quiet:
        from tqdm import tqdm

        frames = tqdm(frames, total=len(idx), desc="read", unit="frame")
    try:
        rig, info = estimate_rig(frames, K, color_size=(c0.shape[1], c0.shape[0]), name=args.name)
    except InputError as exc:
        if not str(exc).startswith("intrinsics:"):
            raise
        raise InputError(f"the rig fit diverged on these {len(idx)} frames ({exc}): use more frames, from "
                         "different viewpoints (--frames)") from None
    if not info["score_identity"] > 0:
        raise InputError(f"nothing to align on these {len(idx)} frames: no color edges at the depth's discontinuities "
                         "(depth without discontinuities, e.g. a flat wall or a wrong --depth-scale, or blank / "
                         "untextured color images); no rig written")
    print(json.dumps({"rig": rig.to_dict(), "fit": info}, indent=1))
    aniso = abs(rig.color.fx / rig.color.fy - 1.0)
    baseline = float(np.linalg.norm(rig.color_from_depth[:3, 3]))
    if aniso > MAX_ANISOTROPY or baseline > MAX_BASELINE_M:
        msg = (f"the fit is not a plausible RGB-D rig (color fx / fy {rig.color.fx:.1f} / {rig.color.fy:.1f}, "
               f"{100 * aniso:.0f}% apart; baseline {1000 * baseline:.0f} mm; a Kinect's: square pixels, ~25 mm): "
               "fit on more frames from more viewpoints (--frames auto, or 0:600:20 on a long sequence)")
        if not args.force:
            print(f"depthfill calibrate-rig: error: {msg}; not written (--force writes it anyway)", file=sys.stderr,
                  flush=True)
            return 1
        print(f"depthfill calibrate-rig: warning: {msg}", file=sys.stderr, flush=True)
    import dataclasses

    from ..geometry.register import common_view_box

    try:  # the box make-dataset fuse --crop rig keeps, as the bundled rigs state it
        rig = dataclasses.replace(rig, common_view=common_view_box(rig))
    except InputError as exc:
        print(f"depthfill calibrate-rig: warning: {exc}: no common_view written", file=sys.stderr)
    write_rig_json(args.output, rig, extra={"estimated_from": str(Path(args.sequence_dir).resolve()), "frames": idx,
                                            "fit": info})
    ratio = info["score"] / max(info["score_identity"], 1e-12)
    if ratio < REGISTERED_SCORE_RATIO and not (aniso > MAX_ANISOTROPY or baseline > MAX_BASELINE_M):
        print(f"depthfill calibrate-rig: warning: the fitted rig aligns depth edges with color edges only "
              f"{ratio:.2f}x better than no registration (an unregistered Kinect's fit: 2.3x): the sequence is "
              f"most likely registered already; complete it without --rig (the rig was written to {args.output}, "
              "but would misplace depth)", file=sys.stderr, flush=True)
    return 0


def register(subparsers) -> None:
    import argparse

    p = subparsers.add_parser(
        "calibrate-rig", formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="examples:\n"
               "  depthfill calibrate-rig ../shared/data/7scenes-redkitchen -o runs/rig-7scenes.json\n"
               "  depthfill complete --input ../shared/data/7scenes-redkitchen --out out/kitchen "
               "--rig runs/rig-7scenes.json\n"
               "  depthfill calibrate-rig SEQ_DIR -o rig.json --frames 0:600:20 --name my-sensor\n"
               "  depthfill calibrate-rig MY_PAIRS_DIR -o rig.json --camera kinect-v1 --depth-scale 1000\n",
        help="estimate color intrinsics + baseline of an unregistered RGB-D sequence",
        description="Fit the color camera (fx, fy, cx, cy, x/y baseline, roll) of a sequence whose depth and "
                    "color images are not registered, by aligning depth discontinuities with color edges. "
                    "Writes a rig JSON for `complete --rig` and `make-dataset fuse --rig`.")
    from ..io.depth import ENCODINGS
    from ..io.intrinsics import CAMERA_PRESETS
    from ..data.folders import LAYOUTS

    p.add_argument("sequence_dir", help="sequence folder, in any layout `complete --input` reads (7-Scenes, TUM, "
                                        "ScanNet, Redwood, NYU raw, pairs NAME_color / NAME_depth); no poses needed")
    p.add_argument("--layout", default="auto", choices=LAYOUTS, help="folder layout (default: auto-detect)")
    p.add_argument("--intrinsics", help="the DEPTH camera's fx,fy,cx,cy (default: the folder's, e.g. its "
                                        "camera-intrinsics.txt)")
    p.add_argument("--intrinsics-json", help="the depth camera's intrinsics as Open3D JSON")
    p.add_argument("--camera", choices=sorted(CAMERA_PRESETS), help="the depth camera's factory intrinsics")
    p.add_argument("--depth-scale", type=float, default=None,
                   help="depth units per metre (default: the layout's: 1000, TUM 5000)")
    p.add_argument("--depth-encoding", default=None, choices=ENCODINGS, help="how the depth files store metres "
                                                                             "(default: the layout's)")
    p.add_argument("-o", "--output", required=True, help="rig JSON to write")
    p.add_argument("--frames", default="auto",
                   help="frames to fit on: 'auto' (default: every 20th of the first 600, or ~30 spread over a "
                        "shorter sequence), or ranges as '0:600:20', '0-99', '1,5,9'")
    p.add_argument("--name", default="estimated", help="label stored in the rig")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--overwrite", action="store_true", help="replace an existing -o file")
    p.add_argument("--force", action="store_true",
                   help="write a fit that is not a plausible RGB-D rig (fx / fy more than 5%% apart or a baseline "
                        "over 10 cm; refused with exit status 1 otherwise); over 30 cm --rig refuses it all the same")
    p.set_defaults(func=_run)
