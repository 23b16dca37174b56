"""Furniture, clutter and pictures of the procedural rooms: each piece placed on a free footprint of the floor
(or on a wall), built from the primitives of :mod:`depthfill.render.meshes`. World frame: metres, z up.
"""
from __future__ import annotations

import dataclasses

import numpy as np

from .meshes import _random_material, _yaw, box_mesh, cylinder_mesh, sphere_mesh

def _free(fp, footprints, W, D) -> bool:
    x0, y0, x1, y1 = fp
    if x0 < 0.02 or y0 < 0.02 or x1 > W - 0.02 or y1 > D - 0.02:
        return False
    return all(x1 < a or x0 > c or y1 < b or y0 > d for a, b, c, d in footprints)


def _place(rng, sx, sy, W, D, footprints, *, against_wall: bool):
    """Random yaw (multiple of 90 degrees near walls) and position whose footprint is free."""
    for _ in range(30):
        if against_wall:
            side = int(rng.integers(4))
            yaw = side * np.pi / 2
            ex, ey = (sx, sy) if side % 2 == 0 else (sy, sx)
            if side == 0:
                x, y = rng.uniform(ex / 2, W - ex / 2), ey / 2 + 0.03
            elif side == 2:
                x, y = rng.uniform(ex / 2, W - ex / 2), D - ey / 2 - 0.03
            elif side == 1:
                x, y = W - ex / 2 - 0.03, rng.uniform(ey / 2, D - ey / 2)
            else:
                x, y = ex / 2 + 0.03, rng.uniform(ey / 2, D - ey / 2)
        else:
            yaw = float(rng.uniform(0, 2 * np.pi))
            r = np.hypot(sx, sy) / 2
            ex = ey = 2 * r
            x, y = rng.uniform(r, W - r), rng.uniform(r, D - r)
        fp = (x - ex / 2, y - ey / 2, x + ex / 2, y + ey / 2)
        if _free(fp, footprints, W, D):
            footprints.append(fp)
            return float(x), float(y), float(yaw)
    return None


def _place_object(mb, rng, mat, name: str, sx, sy, W, D, footprints, *, against_wall: bool):
    """Place a new object with an sx x sy footprint (:func:`_place`): (x, y, its yaw transform T, its object id) or
    None when no free spot was found (then no object is created)."""
    pl = _place(rng, sx, sy, W, D, footprints, against_wall=against_wall)
    if pl is None:
        return None
    x, y, yaw = pl
    return x, y, _yaw(yaw, (x, y, 0)), mb.new_object(mat, name)


def _add_table(mb, rng, mat, kind, W, D, footprints, tops) -> int:
    """A table: top and four legs (round or square); its top takes clutter. 1 if placed, else 0."""
    sx, sy, h = rng.uniform(0.6, 1.8), rng.uniform(0.5, 1.0), rng.uniform(0.45, 0.8)
    placed = _place_object(mb, rng, mat, "table", sx, sy, W, D, footprints, against_wall=rng.random() < 0.3)
    if placed is None:
        return 0
    x, y, T, o = placed
    tt = rng.uniform(0.02, 0.06)
    mb.add(*box_mesh((sx, sy, tt), center=(0, 0, h - tt / 2)), o, T)
    leg = rng.uniform(0.025, 0.06)
    for ux in (-1, 1):
        for uy in (-1, 1):
            c = (ux * (sx / 2 - leg), uy * (sy / 2 - leg), (h - tt) / 2)
            if rng.random() < 0.5:
                mb.add(*cylinder_mesh(leg / 2, h - tt, segments=10, center=c), o, T)
            else:
                mb.add(*box_mesh((leg, leg, h - tt), center=c), o, T)
    tops.append((x, y, h, sx * 0.35, sy * 0.35))
    return 1

def _add_chair(mb, rng, mat, kind, W, D, footprints, tops) -> int:
    """A chair: seat, back and four legs. 1 if placed, else 0."""
    s, h = rng.uniform(0.38, 0.5), rng.uniform(0.4, 0.48)
    placed = _place_object(mb, rng, mat, "chair", s, s, W, D, footprints, against_wall=False)
    if placed is None:
        return 0
    x, y, T, o = placed
    mb.add(*box_mesh((s, s, 0.04), center=(0, 0, h)), o, T)
    mb.add(*box_mesh((s, 0.04, rng.uniform(0.35, 0.5)), center=(0, s / 2 - 0.02, h + 0.22)), o, T)
    leg = rng.uniform(0.02, 0.04)
    for ux in (-1, 1):
        for uy in (-1, 1):
            mb.add(*box_mesh((leg, leg, h - 0.02), center=(ux * (s / 2 - leg), uy * (s / 2 - leg), (h - 0.02) / 2)),
                   o, T)
    return 1

def _add_cabinet_or_sofa(mb, rng, mat, kind, W, D, footprints, tops) -> int:
    """A cabinet (with handles; low ones take clutter) or a sofa (seat, back, arms, a cushion), against a wall.
    1 if placed, else 0."""
    if kind == "cabinet":
        sx, sy, h = rng.uniform(0.4, 1.6), rng.uniform(0.35, 0.65), rng.uniform(0.5, 2.0)
    else:
        sx, sy, h = rng.uniform(1.4, 2.2), rng.uniform(0.8, 1.0), rng.uniform(0.7, 0.9)
    placed = _place_object(mb, rng, mat, kind, sx, sy, W, D, footprints, against_wall=True)
    if placed is None:
        return 0
    x, y, T, o = placed
    if kind == "cabinet":
        mb.add(*box_mesh((sx, sy, h), center=(0, 0, h / 2)), o, T)
        # door gaps / handles: small boxes on the front (the -y side in the object frame faces the room)
        h2 = mb.new_object(dataclasses.replace(_random_material(rng), specular=0.8, shininess=100.0), "handle")
        for hx in (-sx / 6, sx / 6):
            mb.add(*box_mesh((0.02, 0.03, 0.12), center=(hx, -sy / 2 - 0.015, h * 0.6)), h2, T)
        if h < 1.2:
            tops.append((x, y, h, sx * 0.35, sy * 0.3))
    else:
        seat = h * 0.5
        mb.add(*box_mesh((sx, sy, seat), center=(0, 0, seat / 2)), o, T)
        mb.add(*box_mesh((sx, 0.2, h), center=(0, sy / 2 - 0.1, h / 2)), o, T)
        for ax in (-1, 1):
            mb.add(*box_mesh((0.18, sy, seat + 0.2), center=(ax * (sx / 2 - 0.09), 0, (seat + 0.2) / 2)), o, T)
        cush = mb.new_object(_random_material(rng), "cushion")
        mb.add(*sphere_mesh(0.18, rings=8, segments=16, center=(rng.uniform(-sx / 3, sx / 3), sy / 4, seat + 0.15)),
               cush, T)
    return 1

def _add_shelf(mb, rng, mat, kind, W, D, footprints, tops) -> int:
    """A shelf against a wall, with books on some boards. 1 if placed, else 0."""
    sx, sy, h = rng.uniform(0.6, 1.4), rng.uniform(0.25, 0.4), rng.uniform(1.0, 2.2)
    placed = _place_object(mb, rng, mat, "shelf", sx, sy, W, D, footprints, against_wall=True)
    if placed is None:
        return 0
    x, y, T, o = placed
    t = 0.025
    for ax in (-1, 1):
        mb.add(*box_mesh((t, sy, h), center=(ax * (sx / 2 - t / 2), 0, h / 2)), o, T)
    mb.add(*box_mesh((sx, t, h), center=(0, sy / 2 - t / 2, h / 2)), o, T)
    n_sh = int(rng.integers(3, 6))
    for k in range(n_sh):
        z = k * (h - t) / (n_sh - 1) + t / 2
        mb.add(*box_mesh((sx - 2 * t, sy - t, t), center=(0, -t / 2, z)), o, T)
        if 0 < k < n_sh - 1 and rng.random() < 0.7:  # books
            bm = mb.new_object(_random_material(rng), "books")
            bx = -sx / 2 + 2 * t
            while bx < sx / 2 - 3 * t:
                bw = rng.uniform(0.02, 0.06)
                bh = rng.uniform(0.12, min(0.3, (h - t) / (n_sh - 1) - 0.03))
                mb.add(*box_mesh((bw, sy * 0.7, bh), center=(bx + bw / 2, 0, z + t / 2 + bh / 2)), bm, T)
                bx += bw + rng.uniform(0.0, 0.04)
    return 1

def _add_primitive(mb, rng, mat, kind, W, D, footprints, tops) -> int:
    """A box, cylinder, sphere or floor lamp. 1 if placed, else 0."""
    o = mb.new_object(mat, kind)
    if kind == "box":
        sx, sy, h = rng.uniform(0.2, 0.9, 2).tolist() + [float(rng.uniform(0.2, 1.0))]
        pl = _place(rng, sx, sy, W, D, footprints, against_wall=rng.random() < 0.5)
        if pl is None:
            return 0
        x, y, yaw = pl
        mb.add(*box_mesh((sx, sy, h), center=(0, 0, h / 2)), o, _yaw(yaw, (x, y, 0)))
    elif kind == "cylinder":
        r, h = rng.uniform(0.1, 0.35), rng.uniform(0.2, 1.2)
        pl = _place(rng, 2 * r, 2 * r, W, D, footprints, against_wall=False)
        if pl is None:
            return 0
        x, y, _ = pl
        mb.add(*cylinder_mesh(r, h, center=(x, y, h / 2)), o)
    elif kind == "sphere":
        r = rng.uniform(0.1, 0.4)
        pl = _place(rng, 2 * r, 2 * r, W, D, footprints, against_wall=False)
        if pl is None:
            return 0
        x, y, _ = pl
        mb.add(*sphere_mesh(r, center=(x, y, r)), o)
    else:  # floor lamp: base, thin pole, shade
        pl = _place(rng, 0.4, 0.4, W, D, footprints, against_wall=False)
        if pl is None:
            return 0
        x, y, _ = pl
        h = rng.uniform(1.2, 1.8)
        mb.add(*cylinder_mesh(0.15, 0.03, center=(x, y, 0.015)), o)
        mb.add(*cylinder_mesh(rng.uniform(0.008, 0.02), h, segments=8, center=(x, y, h / 2)), o)
        shade = mb.new_object(dataclasses.replace(_random_material(rng), transparent=False), "lampshade")
        mb.add(*cylinder_mesh(rng.uniform(0.12, 0.22), 0.25, center=(x, y, h)), shade)
    return 1


_BUILDERS = {"table": _add_table, "chair": _add_chair, "cabinet": _add_cabinet_or_sofa, "sofa": _add_cabinet_or_sofa,
             "shelf": _add_shelf, "box": _add_primitive, "cylinder": _add_primitive, "sphere": _add_primitive,
             "lamp": _add_primitive}


def _add_furniture(mb, rng, kind, W, D, Hh, footprints, tops) -> int:
    """Add one piece of floor-standing furniture; returns 1 if placed, else 0."""
    mat = _random_material(rng)
    build = _BUILDERS.get(kind)
    return 1 if build is None else build(mb, rng, mat, kind, W, D, footprints, tops)


def _add_clutter(mb, rng, tops) -> int:
    x, y, z, rx, ry = tops[int(rng.integers(len(tops)))]
    o = mb.new_object(_random_material(rng), "clutter")
    px, py = x + rng.uniform(-rx, rx), y + rng.uniform(-ry, ry)
    k = rng.random()
    if k < 0.4:
        s = rng.uniform(0.05, 0.3, 3)
        mb.add(*box_mesh(s, center=(0, 0, s[2] / 2)), o, _yaw(rng.uniform(0, np.pi), (px, py, z)))
    elif k < 0.75:
        r, h = rng.uniform(0.03, 0.12), rng.uniform(0.08, 0.35)
        mb.add(*cylinder_mesh(r, h, segments=16, center=(px, py, z + h / 2)), o)
    else:
        r = rng.uniform(0.04, 0.15)
        mb.add(*sphere_mesh(r, rings=8, segments=16, center=(px, py, z + r)), o)
    return 1


def _add_picture(mb, rng, W, D, Hh) -> int:
    side = int(rng.integers(4))
    w, h = rng.uniform(0.3, 1.2), rng.uniform(0.3, 0.9)
    z = rng.uniform(1.0, Hh - h / 2 - 0.3)
    t = rng.uniform(0.015, 0.05)
    L = W if side in (0, 1) else D
    if L < w + 0.4:
        return 0
    a = rng.uniform(w / 2 + 0.2, L - w / 2 - 0.2)
    centers = {0: (a, t / 2, z), 1: (a, D - t / 2, z), 2: (t / 2, a, z), 3: (W - t / 2, a, z)}
    size = (w, t, h) if side in (0, 1) else (t, w, h)
    o = mb.new_object(_random_material(rng), "picture")
    mb.add(*box_mesh(size, center=centers[side]), o)
    return 1
