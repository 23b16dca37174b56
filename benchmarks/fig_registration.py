"""The registration figure of docs/registration.md: depth discontinuities drawn on a 7-Scenes color image,
before (depth pixel = color pixel) and after registering the depth with the bundled 7scenes rig.

    .venv/bin/python benchmarks/fig_registration.py [--frame 550] [--out docs/img/registration_7scenes.jpg]
"""
from __future__ import annotations

import argparse
from pathlib import Path

import cv2
import numpy as np

from depthfill.geometry.register import edge_alignment_score, load_rig, register_depth
from depthfill.io import read_color, read_depth

ROOT = Path(__file__).resolve().parents[1]


def depth_edges(z: np.ndarray) -> np.ndarray:
    e = np.zeros(z.shape, bool)
    for a, b, sl in ((z[:, :-1], z[:, 1:], (slice(None), slice(0, -1))), (z[:-1], z[1:], (slice(0, -1), slice(None)))):
        e[sl] |= (a > 0) & (b > 0) & (np.abs(a - b) > 0.05 * np.minimum(a, b))
    return cv2.dilate(e.astype(np.uint8), np.ones((2, 2), np.uint8)) > 0


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--data", default=str(ROOT.parent / "shared/data/7scenes-redkitchen"))
    ap.add_argument("--frame", type=int, default=550)
    ap.add_argument("--out", default=str(ROOT / "docs/img/registration_7scenes.jpg"))
    args = ap.parse_args()
    rig = load_rig("7scenes")
    color = read_color(Path(args.data) / f"frame-{args.frame:06d}.color.jpg")
    raw = read_depth(Path(args.data) / f"frame-{args.frame:06d}.depth.png", scale=1000, invalid_value=65535)
    reg = register_depth(raw, rig)
    panels = []
    for z, title in ((raw, "depth pixel = color pixel (as stored)"), (reg, "registered: --rig 7scenes")):
        im = color[..., ::-1].copy()
        im[z == 0] = im[z == 0] // 2
        im[depth_edges(z)] = (0, 0, 255)
        cv2.putText(im, title, (10, 28), cv2.FONT_HERSHEY_SIMPLEX, 0.8, (0, 255, 255), 2)
        panels.append(im)
    cv2.imwrite(args.out, np.concatenate(panels, 1), [cv2.IMWRITE_JPEG_QUALITY, 80])
    ident = load_rig("7scenes").__class__(rig.depth, rig.depth, np.eye(4))
    print(f"wrote {args.out}; edge alignment on this frame: stored {edge_alignment_score(ident, [(color, raw)]):.2f}, "
          f"registered {edge_alignment_score(rig, [(color, raw)]):.2f}")


if __name__ == "__main__":
    main()
