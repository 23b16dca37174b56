"""Picture of the photo-textured synthetic rooms: per row one room, its view with procedural textures only,
then two views with photo textures cut from real frames (``--textures``, folders of color frames or datasets).

    .venv/bin/python benchmarks/fig_synth_photo.py [--textures runs/data/tum-fr1-rpy,runs/data/tum-fr3-cabinet]
        [--seed 1] [--rooms 3] [--out out/synth-photo.jpg]
"""
from __future__ import annotations

import argparse
import sys

import cv2
import numpy as np

from depthfill.data.build_synth import render_scene_views
from depthfill.io.atomic import write_bytes
from depthfill.render.photo import load_patches
from _args import positive_int, run_script


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--textures", default="runs/data/tum-fr1-rpy,runs/data/tum-fr3-cabinet")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--rooms", type=positive_int, default=3)
    ap.add_argument("--fraction", type=float, default=0.6)
    ap.add_argument("--out", default="out/synth-photo.jpg")
    args = ap.parse_args(argv)
    photos = load_patches(tuple(args.textures.split(",")), n=256, seed=args.seed)
    rows = []
    for s in range(args.rooms):
        _, plain = render_scene_views(args.seed, s, views=2, size=(320, 240))
        _, photo = render_scene_views(args.seed, s, views=2, size=(320, 240), photos=photos,
                                      photo_fraction=args.fraction)
        rows.append(np.concatenate([plain[0].color, photo[0].color, photo[1].color], 1))
    ok, buf = cv2.imencode(".jpg", cv2.cvtColor(np.concatenate(rows, 0), cv2.COLOR_RGB2BGR),
                           [cv2.IMWRITE_JPEG_QUALITY, 85])
    write_bytes(args.out, buf.tobytes())
    print(args.out)
    return 0


if __name__ == "__main__":
    sys.exit(run_script(main))
