"""Procedural indoor scenes: a room (floor, ceiling, walls with windows and doors) furnished with 10-40
objects built from boxes, cylinders and spheres, with random materials and 1-3 point lights.

World frame: metres, z up, the floor at z = 0, the room spans [0, width] x [0, depth] x [0, height].
Everything is deterministic given a ``numpy.random.Generator``. Numpy only (ray casting is in raycast.py).
"""
from __future__ import annotations

import dataclasses

import numpy as np

from ..errors import InputError
from ..geometry.register import rotation_z
from .furniture import _add_clutter, _add_furniture, _add_picture
from .meshes import (TEX_CHECKER, TEX_NOISE, TEX_PLAIN, TEX_PLANKS, TEX_STRIPES, Material, MeshBuilder,
                     _random_material, box_mesh, cylinder_mesh, quad_mesh, sphere_mesh)

__all__ = ["Scene", "generate_room", "sample_camera_poses", "Material", "MeshBuilder", "box_mesh", "quad_mesh",
           "cylinder_mesh", "sphere_mesh", "TEX_PLAIN", "TEX_STRIPES", "TEX_CHECKER", "TEX_NOISE", "TEX_PLANKS"]


@dataclasses.dataclass(frozen=True)
class Scene:
    """A triangle soup with one object id per triangle.

    Attributes:
        vertices: (V, 3) float32 metres.
        triangles: (T, 3) int64.
        corner_normals: (T, 3, 3) float32 outward unit normals at the triangle corners.
        object_ids: (T,) int64 index into ``materials``.
        materials: one Material per object.
        object_names: one name per object ("floor", "wall", "table", ...).
        lights: (L, 3) float64 point-light positions, metres.
        light_colors: (L, 3) float64 linear RGB intensities (radiant intensity, scaled so that 1 lights a
            surface 1 m away to its albedo).
        room: (width, depth, height) metres.
        footprints: (N, 4) float64 axis-aligned (xmin, ymin, xmax, ymax) of floor-standing furniture, metres.
        seed: the seed the scene was made from (or -1).
    """

    vertices: np.ndarray
    triangles: np.ndarray
    corner_normals: np.ndarray
    object_ids: np.ndarray
    materials: tuple
    object_names: tuple
    lights: np.ndarray
    light_colors: np.ndarray
    room: tuple
    footprints: np.ndarray
    seed: int = -1


def _wall_with_openings(mb: MeshBuilder, obj: int, origin, along, up, normal, length, height, openings):
    """A wall rectangle ``origin + [0,length] along + [0,height] up`` with rectangular holes.

    openings: list of (x0, x1, z0, z1) in wall coordinates, non-overlapping in x."""
    along, up = np.asarray(along, float), np.asarray(up, float)
    o = np.asarray(origin, float)
    xs = [0.0]
    segs = []
    for x0, x1, z0, z1 in sorted(openings):
        segs.append((xs[-1], x0, 0.0, height))
        segs.append((x0, x1, 0.0, z0))
        segs.append((x0, x1, z1, height))
        xs.append(x1)
    segs.append((xs[-1], length, 0.0, height))
    for x0, x1, z0, z1 in segs:
        if x1 - x0 < 1e-6 or z1 - z0 < 1e-6:
            continue
        V, F, N = quad_mesh(o + along * x0 + up * z0, along * (x1 - x0), up * (z1 - z0), normal)
        mb.add(V, F, N, obj)


def generate_room(rng: np.random.Generator, *, n_objects: tuple[int, int] = (10, 40), seed: int = -1) -> Scene:
    """A random furnished room.

    Args:
        rng: the random generator (all randomness comes from it).
        n_objects: inclusive range of the number of furniture/clutter objects.
        seed: recorded in the Scene.

    Returns:
        Scene in world coordinates (z up, metres).
    """
    if n_objects[0] < 0 or n_objects[1] < n_objects[0]:
        raise InputError(f"n_objects must be a (min, max) range, got {n_objects}")
    W = float(rng.uniform(3.0, 7.0))
    D = float(rng.uniform(3.0, 7.0))
    Hh = float(rng.uniform(2.4, 3.2))
    mb = MeshBuilder()
    _add_floor_and_ceiling(mb, rng, W, D, Hh)
    _add_walls(mb, rng, W, D, Hh)
    footprints = _furnish(mb, rng, n_objects, W, D, Hh)
    lights, light_colors = _add_lights(mb, rng, W, D, Hh)
    V, F, N, O = mb.build()
    return Scene(vertices=V, triangles=F, corner_normals=N, object_ids=O, materials=tuple(mb.materials),
                 object_names=tuple(mb.names), lights=lights, light_colors=light_colors, room=(W, D, Hh),
                 footprints=np.array(footprints, np.float64).reshape(-1, 4), seed=seed)


def _add_floor_and_ceiling(mb: MeshBuilder, rng: np.random.Generator, W: float, D: float, Hh: float) -> None:
    """The floor and the ceiling of the W x D x Hh room (inward-facing quads)."""
    floor_mat = _random_material(rng, kind="floor")
    floor_mat = dataclasses.replace(floor_mat, texture=int(rng.choice([TEX_PLANKS, TEX_CHECKER, TEX_NOISE, TEX_PLAIN])))
    f = mb.new_object(floor_mat, "floor")
    mb.add(*quad_mesh([0, 0, 0], [W, 0, 0], [0, D, 0], [0, 0, 1]), f)
    c = mb.new_object(dataclasses.replace(_random_material(rng, kind="wall"), texture=TEX_PLAIN, specular=0.02),
                      "ceiling")
    mb.add(*quad_mesh([0, 0, Hh], [W, 0, 0], [0, D, 0], [0, 0, -1]), c)


def _add_walls(mb: MeshBuilder, rng: np.random.Generator, W: float, D: float, Hh: float) -> None:
    """The four walls with their windows and doors, and the outdoor backdrop seen through the windows."""
    # walls: (origin, along, inward normal, length)
    walls = [((0, 0, 0), (1, 0, 0), (0, 1, 0), W), ((W, D, 0), (-1, 0, 0), (0, -1, 0), W),
             ((0, D, 0), (0, -1, 0), (1, 0, 0), D), ((W, 0, 0), (0, 1, 0), (-1, 0, 0), D)]
    wall_mat = _random_material(rng, kind="wall")
    backdrop = mb.new_object(Material(tuple(rng.uniform(0.6, 1.0, 3)), tuple(rng.uniform(0.3, 0.8, 3)), TEX_NOISE,
                                      2.0, 0.0, 1.0, 0.5, False, True), "outdoor")
    dist = float(rng.uniform(6.0, 15.0))
    mb.add(*box_mesh((W + 2 * dist, D + 2 * dist, Hh + 2 * dist), center=(W / 2, D / 2, Hh / 2), inward=True), backdrop)
    for o, along, nrm, L in walls:
        wm = wall_mat if rng.random() < 0.75 else _random_material(rng, kind="wall")
        w = mb.new_object(wm, "wall")
        openings = _window_openings(rng, L, Hh)
        _wall_with_openings(mb, w, o, along, (0, 0, 1), nrm, L, Hh, openings)
        o, along, nrm = (np.asarray(a, float) for a in (o, along, nrm))
        for x0, x1, z0, z1 in openings:
            # a window frame (the outdoor backdrop box around the room is seen through the opening)
            frame = mb.new_object(_random_material(rng), "window frame")
            t = 0.05
            for (a0, a1, b0, b1) in ((x0 - t, x1 + t, z0 - t, z0), (x0 - t, x1 + t, z1, z1 + t),
                                     (x0 - t, x0, z0, z1), (x1, x1 + t, z0, z1)):
                cen = o + along * (a0 + a1) / 2 + np.array([0, 0, (b0 + b1) / 2]) + nrm * 0.03
                size = np.abs(along) * (a1 - a0) + np.abs(nrm) * 0.06 + np.array([0, 0, b1 - b0])
                mb.add(*box_mesh(size, center=cen), frame)
        # a door panel (closed) on some walls, where no window is
        if rng.random() < 0.5 and L > 1.6:
            _add_door(mb, rng, o, along, nrm, L, openings)


def _window_openings(rng: np.random.Generator, L: float, Hh: float) -> list[tuple[float, float, float, float]]:
    """0-2 window openings (x0, x1, z0, z1) along a wall of length L and height Hh, metres."""
    openings = []
    n_win = int(rng.choice([0, 1, 2], p=[0.45, 0.4, 0.15]))
    x = 0.3
    for _ in range(n_win):
        ww = float(rng.uniform(0.6, 1.6))
        if x + ww + 0.3 > L:
            break
        x0 = float(rng.uniform(x, L - ww - 0.3))
        z0 = float(rng.uniform(0.7, 1.1))
        z1 = float(min(Hh - 0.2, z0 + rng.uniform(0.8, 1.5)))
        openings.append((x0, x0 + ww, z0, z1))
        x = x0 + ww + 0.3
    return openings


def _add_door(mb: MeshBuilder, rng: np.random.Generator, o, along, nrm, L: float, openings) -> None:
    """A closed door panel on the wall (origin o, direction along, inward normal nrm), clear of the windows;
    none where 10 tries find no room."""
    dw = float(rng.uniform(0.8, 1.0))
    for _ in range(10):
        dx0 = float(rng.uniform(0.2, L - dw - 0.2))
        if all(dx0 + dw < a - 0.1 or dx0 > b + 0.1 for a, b, _, _ in openings):
            break
    else:
        return
    door = mb.new_object(_random_material(rng), "door")
    cen = o + along * (dx0 + dw / 2) + np.array([0, 0, 1.0]) + nrm * 0.02
    size = np.abs(along) * dw + np.abs(nrm) * 0.04 + np.array([0, 0, 2.0])
    mb.add(*box_mesh(size, center=cen), door)


def _furnish(mb: MeshBuilder, rng: np.random.Generator, n_objects: tuple[int, int], W: float, D: float,
             Hh: float) -> list[tuple]:
    """Furniture, clutter on top surfaces and pictures on the walls, up to a number drawn from ``n_objects``;
    returns the furniture's floor footprints."""
    footprints: list[tuple] = []
    top_surfaces: list[tuple] = []  # (x, y, z, rx, ry) areas to put clutter on
    n_target = int(rng.integers(n_objects[0], n_objects[1] + 1))
    n_made = 0
    kinds = ["table", "chair", "cabinet", "shelf", "box", "cylinder", "sphere", "lamp", "sofa", "picture"]
    probs = np.array([0.12, 0.14, 0.12, 0.08, 0.12, 0.08, 0.05, 0.07, 0.07, 0.15])
    attempts = 0
    while n_made < n_target and attempts < 400:
        attempts += 1
        if top_surfaces and rng.random() < 0.3:
            n_made += _add_clutter(mb, rng, top_surfaces)
            continue
        kind = str(rng.choice(kinds, p=probs / probs.sum()))
        if kind == "picture":
            n_made += _add_picture(mb, rng, W, D, Hh)
            continue
        n_made += _add_furniture(mb, rng, kind, W, D, Hh, footprints, top_surfaces)
    return footprints


def _add_lights(mb: MeshBuilder, rng: np.random.Generator, W: float, D: float, Hh: float):
    """1-3 point lights below the ceiling, each with a glowing fixture: (positions (n, 3), colors (n, 3))."""
    n_lights = int(rng.integers(1, 4))
    lights = np.stack([rng.uniform(0.15 * W, 0.85 * W, n_lights), rng.uniform(0.15 * D, 0.85 * D, n_lights),
                       np.full(n_lights, Hh - 0.25)], 1)
    warm = rng.uniform(0.85, 1.0, (n_lights, 1)) * np.array([1.0, 0.92, 0.8]) + rng.uniform(0, 0.15, (n_lights, 3))
    power = rng.uniform(1.2, 3.0, (n_lights, 1)) * (W * D / 20.0) ** 0.5 * 2.5 / np.sqrt(n_lights)
    light_colors = warm * power
    fixture = mb.new_object(Material((1.0, 0.97, 0.9), (1.0, 0.97, 0.9), TEX_PLAIN, 1.0, 0.0, 1.0, 0.7, False, True),
                            "light")
    for p in lights:
        mb.add(*cylinder_mesh(0.12, 0.04, segments=16, center=p + [0, 0, 0.2]), fixture)
    return lights, light_colors


def sample_camera_poses(scene: Scene, rng: np.random.Generator, n: int, *, caster=None, intrinsics=None,
                        min_clearance: float = 0.4, max_tries: int = 50) -> list[np.ndarray]:
    """``n`` camera-to-world poses (OpenCV frame) inside the room, 1.0-1.9 m high, looking at random points
    of the furniture or the walls, with a small roll. When ``caster`` (a MeshRaycaster of the scene) and
    ``intrinsics`` are given, views whose median depth is under ``min_clearance`` + 0.4 m or with more
    than 20% of pixels nearer than ``min_clearance`` are rejected (low-resolution test render)."""
    from .raycast import look_at

    W, D, Hh = scene.room
    poses = []
    for _ in range(n):
        best = None
        for _try in range(max_tries):
            eye = np.array([rng.uniform(0.35, W - 0.35), rng.uniform(0.35, D - 0.35),
                            rng.uniform(1.0, min(1.9, Hh - 0.3))])
            if any(a - 0.1 <= eye[0] <= c + 0.1 and b - 0.1 <= eye[1] <= d + 0.1 for a, b, c, d in scene.footprints):
                continue
            if rng.random() < 0.6 and len(scene.footprints):
                a, b, c, d = scene.footprints[int(rng.integers(len(scene.footprints)))]
                target = np.array([rng.uniform(a, c), rng.uniform(b, d), rng.uniform(0.2, 1.0)])
            else:
                target = np.array([rng.uniform(0, W), rng.uniform(0, D), rng.uniform(0.3, 1.6)])
            if np.linalg.norm(target[:2] - eye[:2]) < 0.5:
                continue
            T = look_at(eye, target)
            T[:3, :3] = T[:3, :3] @ rotation_z(rng.normal(0, np.radians(3)))  # a little camera roll
            if caster is not None and intrinsics is not None:
                from ..geometry import scale_intrinsics

                Ks = scale_intrinsics(intrinsics, 40, 32)
                d = caster.render(Ks, T).depth
                if (d[d > 0].size == 0 or np.median(d[d > 0]) < min_clearance + 0.4
                        or np.mean((d > 0) & (d < min_clearance)) > 0.2):
                    best = best if best is not None else T
                    continue
            best = T
            break
        if best is None:
            best = look_at([W / 2, D / 2, 1.5], [W / 2 + 1.0, D / 2, 1.0])
        poses.append(best)
    return poses
