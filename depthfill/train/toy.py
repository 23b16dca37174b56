"""Procedural piecewise-planar scenes for tests and the debug config (numpy only, exact labels).

A room (floor, back wall, side walls, ceiling: a convex box seen from inside, so the visible surface is the
nearest positive ray hit) plus a few tilted rectangles floating in front. Color is a per-plane albedo with a
texture, Lambert-shaded by a light: normals are inferable from color, as in real images.
"""
from __future__ import annotations

import numpy as np

from ..types import Intrinsics


def _label_boundaries(depth: np.ndarray, plane_id: np.ndarray, *, rel_jump: float = 0.03) -> np.ndarray:
    """0 none / 1 occlusion (relative depth jump to a 4-neighbour) / 2 crease (plane change, no jump)."""
    labels = np.zeros(depth.shape, np.uint8)
    for axis in (0, 1):
        a = depth
        b = np.roll(depth, -1, axis=axis)
        ia, ib = plane_id, np.roll(plane_id, -1, axis=axis)
        jump = np.abs(a - b) > rel_jump * np.minimum(a, b)
        change = ia != ib
        if axis == 0:
            jump[-1, :] = False
            change[-1, :] = False
        else:
            jump[:, -1] = False
            change[:, -1] = False
        crease = change & ~jump
        for m, lab in ((crease, 2), (jump, 1)):
            labels[m] = np.maximum(labels[m], lab)
            shifted = np.roll(m, 1, axis=axis)
            labels[shifted] = np.maximum(labels[shifted], lab)
    return labels


def toy_frame(seed: int, *, height: int = 64, width: int = 80, hole_fraction: float = 0.3) -> dict:
    """One synthetic frame.

    Returns dict: color (H, W, 3) uint8; depth (H, W) float32 metres (complete); raw_depth (with holes);
    normals (H, W, 3) float32 OpenCV frame, camera-facing; boundaries (H, W) uint8; intrinsics.
    """
    rng = np.random.default_rng(seed)
    H, W = height, width
    f = 0.9 * W
    K = Intrinsics(f, f, (W - 1) / 2, (H - 1) / 2, W, H)
    u = (np.arange(W) - K.cx) / K.fx
    v = (np.arange(H) - K.cy) / K.fy
    rays = np.stack(np.broadcast_arrays(u[None, :], v[:, None], np.ones((H, W))), axis=-1)  # (H, W, 3)

    # Room planes n.X = d with n pointing into the room (toward the camera), camera inside.
    yaw = rng.uniform(-0.5, 0.5)
    pitch = rng.uniform(-0.3, 0.3)
    cy_, sy_ = np.cos(yaw), np.sin(yaw)
    cp, sp = np.cos(pitch), np.sin(pitch)
    R = np.array([[cy_, 0, sy_], [0, 1, 0], [-sy_, 0, cy_]]) @ np.array([[1, 0, 0], [0, cp, -sp], [0, sp, cp]])
    room = [((0, -1, 0), -rng.uniform(1.0, 1.6)),   # floor below (y down): n=(0,-1,0), -y = d -> y = 1.0..1.6
            ((0, 1, 0), -rng.uniform(1.0, 1.6)),    # ceiling
            ((0, 0, -1), -rng.uniform(3.0, 6.0)),   # back wall
            ((1, 0, 0), -rng.uniform(1.5, 3.0)),    # left wall
            ((-1, 0, 0), -rng.uniform(1.5, 3.0))]   # right wall
    planes = [(R @ np.array(n, float), d) for n, d in room]
    depth = np.full((H, W), np.inf)
    pid = np.full((H, W), -1)
    normal = np.zeros((H, W, 3))
    for k, (n, d) in enumerate(planes):
        denom = rays @ n
        with np.errstate(divide="ignore", invalid="ignore"):
            t = d / denom
        ok = (denom < -1e-6) & (t > 0) & (t < depth)
        depth[ok], pid[ok], normal[ok] = t[ok], k, n
    # Floating rectangles: a plane through a point at depth z0 with a tilted normal, kept inside a box.
    for j in range(rng.integers(1, 4)):
        z0 = rng.uniform(1.2, 2.5)
        c = np.array([rng.uniform(-0.5, 0.5), rng.uniform(-0.4, 0.4), 1.0]) * z0
        n = np.array([rng.uniform(-0.7, 0.7), rng.uniform(-0.7, 0.7), -1.0])
        n /= np.linalg.norm(n)
        d = n @ c
        t = d / (rays @ n)
        pts = rays * t[..., None]
        half = rng.uniform(0.2, 0.5, size=2) * z0 * 0.5
        inside = (np.abs(pts[..., 0] - c[0]) < half[0]) & (np.abs(pts[..., 1] - c[1]) < half[1]) & (t > 0)
        ok = inside & (t < depth)
        depth[ok], pid[ok], normal[ok] = t[ok], len(planes) + j, n
    depth = depth.astype(np.float32)
    normal = normal.astype(np.float32)

    light = np.array([rng.uniform(-0.5, 0.5), rng.uniform(-1.0, -0.3), -1.0])
    light /= np.linalg.norm(light)
    shade = 0.25 + 0.75 * np.clip(normal @ light, 0, 1)
    albedo = rng.uniform(0.35, 1.0, size=(pid.max() + 2, 3))[pid + 1]
    pts = rays * depth[..., None]
    freq = rng.uniform(4, 12)
    tex = 0.85 + 0.15 * np.sin(freq * (pts[..., 0] + pts[..., 1] + pts[..., 2]))[..., None]
    color = albedo * tex * shade[..., None] + rng.normal(0, 0.01, size=(H, W, 3))
    color = (np.clip(color, 0, 1) * 255).astype(np.uint8)

    raw = depth.copy()
    n_holes = rng.integers(1, 5)
    yy, xx = np.mgrid[0:H, 0:W]
    for _ in range(n_holes):
        cx0, cy0 = rng.uniform(0, W), rng.uniform(0, H)
        rx, ry = rng.uniform(0.05, 0.3) * W, rng.uniform(0.05, 0.3) * H
        raw[((xx - cx0) / rx) ** 2 + ((yy - cy0) / ry) ** 2 < 1] = 0
    raw[rng.random((H, W)) < hole_fraction * 0.1] = 0
    return {"color": color, "depth": depth, "raw_depth": raw.astype(np.float32), "normals": normal,
            "boundaries": _label_boundaries(depth, pid), "intrinsics": K}


class ToyFrames:
    """A sequence of toy_frame(seed0 + i) frames; the Dataset-style interface of depthfill.train.data."""

    def __init__(self, n: int, *, seed: int = 0, height: int = 64, width: int = 80) -> None:
        self.n, self.seed, self.height, self.width = int(n), int(seed), int(height), int(width)

    def __len__(self) -> int:
        return self.n

    def __getitem__(self, i: int) -> dict:
        if not 0 <= i < self.n:
            raise IndexError(i)
        return toy_frame(self.seed + i, height=self.height, width=self.width)
