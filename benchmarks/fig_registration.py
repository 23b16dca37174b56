"""The registration figures of docs/registration.md: depth discontinuities drawn on the color image, before
(depth pixel = color pixel) and after registering the depth with a bundled rig: a 7-Scenes frame with the 7scenes
rig, or the NYU Depth v2 raw sample with the nyu rig (without and with its lens distortion).

    .venv/bin/python benchmarks/fig_registration.py [--frame 550] [--out out/registration_7scenes.jpg]
    .venv/bin/python benchmarks/fig_registration.py --rig nyu [--out out/registration_nyu.jpg]
    (the docs' figures: --out docs/img/registration_RIG.jpg)
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import cv2
import numpy as np

from depthfill.geometry.register import (Rig, edge_alignment_score, load_rig, register_depth, undistort_color,
                                         undistort_depth)
from depthfill.io import read_color, read_depth
from _args import run_script

ROOT = Path(__file__).resolve().parents[1]


def depth_edges(z: np.ndarray) -> np.ndarray:
    e = np.zeros(z.shape, bool)
    for a, b, sl in ((z[:, :-1], z[:, 1:], (slice(None), slice(0, -1))), (z[:-1], z[1:], (slice(0, -1), slice(None)))):
        e[sl] |= (a > 0) & (b > 0) & (np.abs(a - b) > 0.05 * np.minimum(a, b))
    return cv2.dilate(e.astype(np.uint8), np.ones((2, 2), np.uint8)) > 0


def _panel(color: np.ndarray, z: np.ndarray, title: str) -> np.ndarray:
    im = color[..., ::-1].copy()
    im[z == 0] = im[z == 0] // 2
    im[depth_edges(z)] = (0, 0, 255)
    cv2.putText(im, title, (10, 28), cv2.FONT_HERSHEY_SIMPLEX, 0.8, (0, 255, 255), 2)
    return im


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--rig", choices=("7scenes", "nyu"), default="7scenes")
    ap.add_argument("--data", default=None, help="default: ../shared/data/7scenes-redkitchen, or the NYU raw sample "
                                                 "in ../shared/data/rgbd-samples/other_formats")
    ap.add_argument("--frame", type=int, default=550, help="7-Scenes frame number")
    ap.add_argument("--out", default=None, help="default: out/registration_RIG.jpg")
    args = ap.parse_args()
    rig = load_rig(args.rig)
    out = args.out or str(ROOT / f"out/registration_{args.rig}.jpg")
    if args.rig == "nyu":
        data = Path(args.data or ROOT.parent / "shared/data/rgbd-samples/other_formats")
        color = read_color(data / "NYU_color.ppm")
        raw = read_depth(data / "NYU_depth.pgm", encoding="nyu-raw")
    else:
        data = Path(args.data or ROOT.parent / "shared/data/7scenes-redkitchen")
        color = read_color(data / f"frame-{args.frame:06d}.color.jpg")
        raw = read_depth(data / f"frame-{args.frame:06d}.depth.png", scale=1000, invalid_value=65535)
    ident = Rig(rig.depth, rig.depth, np.eye(4))
    pinhole = Rig(rig.depth, rig.color, rig.color_from_depth)
    panels = [_panel(color, raw, "depth pixel = color pixel (as stored)")]
    scores = [f"stored {edge_alignment_score(ident, [(color, raw)]):.2f}"]
    if rig.has_distortion:
        panels.append(_panel(color, register_depth(raw, pinhole), "registered, lenses ignored"))
        scores.append(f"registered without the lenses {edge_alignment_score(pinhole, [(color, raw)]):.2f}")
        c_u, d_u = undistort_color(color, rig), undistort_depth(raw, rig)
        panels.append(_panel(c_u, register_depth(raw, rig), f"registered: --rig {args.rig}"))
        scores.append(f"registered {edge_alignment_score(pinhole, [(c_u, d_u)]):.2f}")
    else:
        panels.append(_panel(color, register_depth(raw, rig), f"registered: --rig {args.rig}"))
        scores.append(f"registered {edge_alignment_score(rig, [(color, raw)]):.2f}")
    Path(out).parent.mkdir(parents=True, exist_ok=True)
    if not cv2.imwrite(out, np.concatenate(panels, 1), [cv2.IMWRITE_JPEG_QUALITY, 80]):
        raise SystemExit(f"could not write {out} (a .jpg / .png path?)")
    print(f"wrote {out}; edge alignment on this frame: {', '.join(scores)}")


if __name__ == "__main__":
    sys.exit(run_script(main))
