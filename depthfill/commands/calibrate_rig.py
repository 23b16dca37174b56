"""`depthfill calibrate-rig`: estimate the color camera of an unregistered depth/color sequence."""
from __future__ import annotations

import json
import sys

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
#: is warned as implausible (RGB-D sensors have square pixels and cameras a few cm apart; measured on 7-Scenes:
#: every 10th of frames 0-299 gave fx / fy 604.9 / 475.5, every 30th a 1.4 m baseline; every 20th of 0-599
#: 525.5 / 528.0 and 25 mm).
MAX_ANISOTROPY = 0.05
MAX_BASELINE_M = 0.10


def auto_frames(n: int) -> list[int]:
    """--frames auto for a sequence of ``n`` frames: every 20th of the first 600 (the bundled 7scenes rig's), or for
    a shorter sequence about 30 frames spread over all of it (every frame below 60)."""
    return list(range(0, 600, 20)) if n >= 600 else list(range(0, n, max(1, n // 30)))


def _run(args) -> int:
    from ..data.build_fused import parse_frame_ranges
    from ..data.sequences import read_sequence
    from ..geometry.register import estimate_rig, write_rig_json

    seq = read_sequence(args.sequence_dir)
    from ..io.atomic import check_output_path

    check_output_path(args.output, suffixes=(".json",), what="-o")
    from pathlib import Path

    if Path(args.output).exists() and not args.overwrite:
        raise InputError(f"-o {args.output} exists (a rig of yours?): give another name, or --overwrite to replace it")
    if args.frames == "auto":
        idx = auto_frames(len(seq))
    else:
        idx = parse_frame_ranges(args.frames, len(seq))
    if len(idx) < 3:
        raise InputError(f"--frames selects {len(idx)} frames; use at least 3 from different viewpoints")
    if len(idx) < MIN_GOOD_FRAMES:
        print(f"[calibrate-rig] warning: fitting on {len(idx)} frames; with fewer than {MIN_GOOD_FRAMES} the "
              "estimate is unstable (give more with --frames)", file=sys.stderr)
    c0 = seq.color(idx[0])
    d0 = seq.depth(idx[0])
    K = seq.intrinsics if seq.intrinsics.width else seq.intrinsics.with_size(d0.shape[1], d0.shape[0])
    frames = ((seq.color(i), seq.depth(i)) for i in idx)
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
        raise InputError(f"the color images of these {len(idx)} frames have no edges at the depth's edges (untextured "
                         "or blank images?): nothing to align, no rig written")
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
    write_rig_json(args.output, rig, extra={"estimated_from": str(seq.root), "frames": idx, "fit": info})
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
               "  depthfill calibrate-rig SEQ_DIR -o rig.json --frames 0:600:20 --name my-sensor\n",
        help="estimate color intrinsics + baseline of an unregistered RGB-D sequence",
        description="Fit the color camera (fx, fy, cx, cy, x/y baseline, roll) of a sequence whose depth and "
                    "color images are not registered, by aligning depth discontinuities with color edges. "
                    "Writes a rig JSON for `complete --rig` and `make-dataset fuse --rig`.")
    p.add_argument("sequence_dir", help="sequence folder (7-Scenes or TUM layout)")
    p.add_argument("-o", "--output", required=True, help="rig JSON to write")
    p.add_argument("--frames", default="auto",
                   help="frames to fit on: 'auto' (default: every 20th of the first 600, or ~30 spread over a "
                        "shorter sequence), or ranges as '0:600:20', '0-99', '1,5,9'")
    p.add_argument("--name", default="estimated", help="label stored in the rig")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--overwrite", action="store_true", help="replace an existing -o file")
    p.add_argument("--force", action="store_true",
                   help="write a fit that is not a plausible RGB-D rig (fx / fy more than 5%% apart or a baseline "
                        "over 10 cm; refused with exit status 1 otherwise)")
    p.set_defaults(func=_run)
