"""`depthfill calibrate-rig`: estimate the color camera of an unregistered depth/color sequence."""
from __future__ import annotations

import json

from ..errors import InputError


def _run(args) -> int:
    from ..data.build_fused import parse_frame_ranges
    from ..data.sequences import read_sequence
    from ..geometry.register import estimate_rig, write_rig_json

    seq = read_sequence(args.sequence_dir)
    from ..io.atomic import check_output_path

    check_output_path(args.output, suffixes=(".json",), what="-o")
    idx = parse_frame_ranges(args.frames, len(seq))
    if len(idx) < 3:
        raise InputError(f"--frames selects {len(idx)} frames; use at least 3 from different viewpoints")
    c0 = seq.color(idx[0])
    d0 = seq.depth(idx[0])
    K = seq.intrinsics if seq.intrinsics.width else seq.intrinsics.with_size(d0.shape[1], d0.shape[0])
    frames = ((seq.color(i), seq.depth(i)) for i in idx)
    if not args.quiet:
        from tqdm import tqdm

        frames = tqdm(frames, total=len(idx), desc="read", unit="frame")
    rig, info = estimate_rig(frames, K, color_size=(c0.shape[1], c0.shape[0]), name=args.name)
    write_rig_json(args.output, rig, extra={"estimated_from": str(seq.root), "frames": idx, "fit": info})
    print(json.dumps({"rig": rig.to_dict(), "fit": info}, indent=1))
    if info["score"] < info["score_identity"] * 1.05:
        print("note: the estimated rig aligns edges barely better than no registration; the sequence may "
              "already be registered", flush=True)
    return 0


def register(subparsers) -> None:
    import argparse

    p = subparsers.add_parser(
        "calibrate-rig", formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="examples:\n"
               "  depthfill calibrate-rig ../shared/data/7scenes-redkitchen -o runs/rig-7scenes.json\n"
               "  depthfill complete --input ../shared/data/7scenes-redkitchen --out out/kitchen "
               "--rig runs/rig-7scenes.json\n"
               "  depthfill calibrate-rig SEQ_DIR -o rig.json --frames 0:300:10 --name my-sensor\n",
        help="estimate color intrinsics + baseline of an unregistered RGB-D sequence",
        description="Fit the color camera (fx, fy, cx, cy, x/y baseline, roll) of a sequence whose depth and "
                    "color images are not registered, by aligning depth discontinuities with color edges. "
                    "Writes a rig JSON for `complete --rig` and `make-dataset fuse --rig`.")
    p.add_argument("sequence_dir", help="sequence folder (7-Scenes or TUM layout)")
    p.add_argument("-o", "--output", required=True, help="rig JSON to write")
    p.add_argument("--frames", default="0:600:20", help="frames to fit on (default 0:600:20, clipped to the sequence)")
    p.add_argument("--name", default="estimated", help="label stored in the rig")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_run)
