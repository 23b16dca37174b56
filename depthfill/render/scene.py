"""Procedural indoor scenes: a room (floor, ceiling, walls with windows and doors) furnished with 10-40
objects built from boxes, cylinders and spheres, with random materials and 1-3 point lights.

World frame: metres, z up, the floor at z = 0, the room spans [0, width] x [0, depth] x [0, height].
Everything is deterministic given a ``numpy.random.Generator``. Numpy only (ray casting is in raycast.py).
"""
from __future__ import annotations

import dataclasses

import numpy as np

from ..errors import InputError

#: Texture kinds of :class:`Material` (procedural solid textures evaluated at world points by the shader).
TEX_PLAIN, TEX_STRIPES, TEX_CHECKER, TEX_NOISE, TEX_PLANKS = range(5)


@dataclasses.dataclass(frozen=True)
class Material:
    """Surface appearance of one object.

    Attributes:
        albedo: (3,) linear RGB in [0, 1].
        albedo2: (3,) second color of the texture.
        texture: one of TEX_*.
        texture_scale: metres per texture period.
        specular: specular reflectance in [0, 1] (Blinn-Phong).
        shininess: Blinn-Phong exponent.
        ir_albedo: reflectance at the depth sensor's infrared wavelength, [0, 1] (dark surfaces lose depth).
        transparent: glass-like: visible in color, not seen by the depth sensor.
        emissive: glows with its albedo (lamp shades, the outdoor backdrop); no shading.
    """

    albedo: tuple
    albedo2: tuple
    texture: int = TEX_PLAIN
    texture_scale: float = 0.3
    specular: float = 0.05
    shininess: float = 20.0
    ir_albedo: float = 0.6
    transparent: bool = False
    emissive: bool = False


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


class MeshBuilder:
    """Accumulates primitives (each with its own object id) into one triangle soup."""

    def __init__(self):
        self._V: list[np.ndarray] = []
        self._F: list[np.ndarray] = []
        self._N: list[np.ndarray] = []
        self._O: list[np.ndarray] = []
        self._nv = 0
        self.materials: list[Material] = []
        self.names: list[str] = []

    def new_object(self, material: Material, name: str) -> int:
        self.materials.append(material)
        self.names.append(name)
        return len(self.materials) - 1

    def add(self, V: np.ndarray, F: np.ndarray, N_corner: np.ndarray, obj: int, transform: np.ndarray | None = None):
        V = np.asarray(V, np.float64)
        Nc = np.asarray(N_corner, np.float64)
        if transform is not None:
            R, t = transform[:3, :3], transform[:3, 3]
            V = V @ R.T + t
            Nc = Nc @ R.T
        self._V.append(V)
        self._F.append(np.asarray(F, np.int64) + self._nv)
        self._N.append(Nc)
        self._O.append(np.full(len(F), obj, np.int64))
        self._nv += len(V)

    def build(self):
        V = np.concatenate(self._V).astype(np.float32)
        F = np.concatenate(self._F)
        N = np.concatenate(self._N).astype(np.float32)
        N /= np.maximum(np.linalg.norm(N, axis=-1, keepdims=True), 1e-12)
        return V, F, N, np.concatenate(self._O)


def box_mesh(size, *, center=(0.0, 0.0, 0.0), inward: bool = False):
    """An axis-aligned box: (24, 3) vertices, (12, 3) triangles, (12, 3, 3) flat corner normals.

    Triangles wind counter-clockwise seen from outside (inside when ``inward``); normals point out (in)."""
    sx, sy, sz = (float(s) / 2 for s in size)
    c = np.asarray(center, np.float64)
    V, F, N = [], [], []
    # each face: normal, two in-plane axes (u, v) with u x v = normal
    faces = [((1, 0, 0), (0, 1, 0), (0, 0, 1)), ((-1, 0, 0), (0, 0, 1), (0, 1, 0)),
             ((0, 1, 0), (0, 0, 1), (1, 0, 0)), ((0, -1, 0), (1, 0, 0), (0, 0, 1)),
             ((0, 0, 1), (1, 0, 0), (0, 1, 0)), ((0, 0, -1), (0, 1, 0), (1, 0, 0))]
    half = np.array([sx, sy, sz])
    for n, u, v in faces:
        n, u, v = (np.array(a, np.float64) for a in (n, u, v))
        corners = [n * half + su * u * half + sv * v * half for su, sv in ((-1, -1), (1, -1), (1, 1), (-1, 1))]
        base = len(V)
        V.extend(c + p for p in corners)
        tris = [[base, base + 1, base + 2], [base, base + 2, base + 3]]
        if inward:
            tris = [t[::-1] for t in tris]
            n = -n
        F.extend(tris)
        N.extend([[n, n, n]] * 2)
    return np.array(V), np.array(F, np.int64), np.array(N)


def quad_mesh(origin, u, v, normal):
    """A parallelogram origin + [0,1]u + [0,1]v facing ``normal``: (4,3) V, (2,3) F, (2,3,3) N."""
    o, u, v, n = (np.asarray(a, np.float64) for a in (origin, u, v, normal))
    V = np.array([o, o + u, o + u + v, o + v])
    F = np.array([[0, 1, 2], [0, 2, 3]], np.int64)
    if np.dot(np.cross(u, v), n) < 0:
        F = F[:, ::-1].copy()
    return V, F, np.tile(n / np.linalg.norm(n), (2, 3, 1))


def cylinder_mesh(radius: float, height: float, *, segments: int = 24, center=(0.0, 0.0, 0.0)):
    """A capped cylinder along z, centred at ``center``; smooth side normals, flat caps."""
    a = np.linspace(0, 2 * np.pi, segments, endpoint=False)
    ring = np.stack([np.cos(a), np.sin(a), np.zeros_like(a)], 1)
    c = np.asarray(center, np.float64)
    h = height / 2
    V, F, N = [], [], []
    bot = ring * radius + [0, 0, -h]
    top = ring * radius + [0, 0, h]
    V.extend(bot)
    V.extend(top)
    for i in range(segments):
        j = (i + 1) % segments
        F.append([i, j, segments + j])
        N.append([ring[i], ring[j], ring[j]])
        F.append([i, segments + j, segments + i])
        N.append([ring[i], ring[j], ring[i]])
    cb = len(V)
    V.append([0, 0, -h])
    ct = len(V)
    V.append([0, 0, h])
    for i in range(segments):
        j = (i + 1) % segments
        F.append([cb, j, i])
        N.append([[0, 0, -1]] * 3)
        F.append([ct, segments + i, segments + j])
        N.append([[0, 0, 1]] * 3)
    return np.array(V) + c, np.array(F, np.int64), np.array(N, np.float64)


def sphere_mesh(radius: float, *, rings: int = 12, segments: int = 24, center=(0.0, 0.0, 0.0)):
    """A UV sphere with smooth normals."""
    th = np.linspace(0, np.pi, rings + 1)
    ph = np.linspace(0, 2 * np.pi, segments, endpoint=False)
    T, P = np.meshgrid(th, ph, indexing="ij")
    dirs = np.stack([np.sin(T) * np.cos(P), np.sin(T) * np.sin(P), np.cos(T)], -1).reshape(-1, 3)
    F = []
    for r in range(rings):
        for s in range(segments):
            a = r * segments + s
            b = r * segments + (s + 1) % segments
            c = (r + 1) * segments + s
            d = (r + 1) * segments + (s + 1) % segments
            if r > 0:
                F.append([a, c, b])
            if r < rings - 1:
                F.append([b, c, d])
    F = np.array(F, np.int64)
    return dirs * radius + np.asarray(center, np.float64), F, dirs[F]


def _yaw(theta: float, t=(0.0, 0.0, 0.0)) -> np.ndarray:
    c, s = np.cos(theta), np.sin(theta)
    T = np.eye(4)
    T[:3, :3] = [[c, -s, 0], [s, c, 0], [0, 0, 1]]
    T[:3, 3] = t
    return T


def _random_material(rng: np.random.Generator, *, kind: str = "object") -> Material:
    """Random appearance. Darker colors get lower IR albedo; a few materials are glossy, dark or glass."""
    hue = rng.random()
    sat = rng.uniform(0.0, 0.8) if kind == "object" else rng.uniform(0.0, 0.3)
    val = rng.uniform(0.08, 0.95) if kind == "object" else rng.uniform(0.45, 0.95)
    rgb = _hsv_to_rgb(hue, sat, val)
    rgb2 = np.clip(rgb * rng.uniform(0.5, 1.2) + rng.normal(0, 0.08, 3), 0.02, 1.0)
    tex = int(rng.choice([TEX_PLAIN, TEX_STRIPES, TEX_CHECKER, TEX_NOISE, TEX_PLANKS],
                         p=[0.35, 0.15, 0.15, 0.25, 0.10]))
    spec = float(rng.choice([0.02, 0.1, 0.4, 0.8], p=[0.45, 0.3, 0.15, 0.1]))
    shin = float(rng.choice([8.0, 30.0, 100.0]))
    ir = float(np.clip(0.15 + 0.85 * rgb.mean() + rng.normal(0, 0.1), 0.03, 1.0))
    transparent = kind == "object" and rng.random() < 0.05
    if transparent:
        rgb = np.clip(rgb * 0.3 + 0.6, 0, 1)
        spec = 0.8
    return Material(tuple(rgb), tuple(rgb2), tex, float(rng.uniform(0.05, 0.6)), spec, shin, ir,
                    bool(transparent), False)


def _hsv_to_rgb(h, s, v) -> np.ndarray:
    i = int(h * 6) % 6
    f = h * 6 - int(h * 6)
    p, q, t = v * (1 - s), v * (1 - f * s), v * (1 - (1 - f) * s)
    return np.array([(v, t, p), (q, v, p), (p, v, t), (p, q, v), (t, p, v), (v, p, q)][i], np.float64)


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

    # floor and ceiling (inward-facing quads)
    floor_mat = _random_material(rng, kind="floor")
    floor_mat = dataclasses.replace(floor_mat, texture=int(rng.choice([TEX_PLANKS, TEX_CHECKER, TEX_NOISE, TEX_PLAIN])))
    f = mb.new_object(floor_mat, "floor")
    mb.add(*quad_mesh([0, 0, 0], [W, 0, 0], [0, D, 0], [0, 0, 1]), f)
    c = mb.new_object(dataclasses.replace(_random_material(rng, kind="wall"), texture=TEX_PLAIN, specular=0.02),
                      "ceiling")
    mb.add(*quad_mesh([0, 0, Hh], [W, 0, 0], [0, D, 0], [0, 0, -1]), c)

    # walls: (origin, along, inward normal, length)
    walls = [((0, 0, 0), (1, 0, 0), (0, 1, 0), W), ((W, D, 0), (-1, 0, 0), (0, -1, 0), W),
             ((0, D, 0), (0, -1, 0), (1, 0, 0), D), ((W, 0, 0), (0, 1, 0), (-1, 0, 0), D)]
    wall_mat = _random_material(rng, kind="wall")
    backdrop = mb.new_object(Material(tuple(rng.uniform(0.6, 1.0, 3)), tuple(rng.uniform(0.3, 0.8, 3)), TEX_NOISE,
                                      2.0, 0.0, 1.0, 0.5, False, True), "outdoor")
    dist = float(rng.uniform(6.0, 15.0))
    mb.add(*box_mesh((W + 2 * dist, D + 2 * dist, Hh + 2 * dist), center=(W / 2, D / 2, Hh / 2), inward=True), backdrop)
    door_spans = []
    for o, along, nrm, L in walls:
        wm = wall_mat if rng.random() < 0.75 else _random_material(rng, kind="wall")
        w = mb.new_object(wm, "wall")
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
            dw = float(rng.uniform(0.8, 1.0))
            for _ in range(10):
                dx0 = float(rng.uniform(0.2, L - dw - 0.2))
                if all(dx0 + dw < a - 0.1 or dx0 > b + 0.1 for a, b, _, _ in openings):
                    break
            else:
                dx0 = None
            if dx0 is not None:
                door = mb.new_object(_random_material(rng), "door")
                cen = o + along * (dx0 + dw / 2) + np.array([0, 0, 1.0]) + nrm * 0.02
                size = np.abs(along) * dw + np.abs(nrm) * 0.04 + np.array([0, 0, 2.0])
                mb.add(*box_mesh(size, center=cen), door)
                a = o + along * dx0 + nrm * 0.0
                door_spans.append(tuple(sorted([a[0], (a + along * dw)[0]]) + sorted([a[1], (a + along * dw)[1]])))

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
        made = _add_furniture(mb, rng, kind, W, D, Hh, footprints, top_surfaces)
        n_made += made

    # lights: 1-3 points below the ceiling, with a glowing fixture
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
    V, F, N, O = mb.build()
    return Scene(vertices=V, triangles=F, corner_normals=N, object_ids=O, materials=tuple(mb.materials),
                 object_names=tuple(mb.names), lights=lights, light_colors=light_colors, room=(W, D, Hh),
                 footprints=np.array(footprints, np.float64).reshape(-1, 4), seed=seed)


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


def _add_furniture(mb, rng, kind, W, D, Hh, footprints, tops) -> int:
    """Add one piece of floor-standing furniture; returns 1 if placed, else 0."""
    mat = _random_material(rng)
    if kind == "table":
        sx, sy, h = rng.uniform(0.6, 1.8), rng.uniform(0.5, 1.0), rng.uniform(0.45, 0.8)
        pl = _place(rng, sx, sy, W, D, footprints, against_wall=rng.random() < 0.3)
        if pl is None:
            return 0
        x, y, yaw = pl
        T = _yaw(yaw, (x, y, 0))
        o = mb.new_object(mat, "table")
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
    elif kind == "chair":
        s, h = rng.uniform(0.38, 0.5), rng.uniform(0.4, 0.48)
        pl = _place(rng, s, s, W, D, footprints, against_wall=False)
        if pl is None:
            return 0
        x, y, yaw = pl
        T = _yaw(yaw, (x, y, 0))
        o = mb.new_object(mat, "chair")
        mb.add(*box_mesh((s, s, 0.04), center=(0, 0, h)), o, T)
        mb.add(*box_mesh((s, 0.04, rng.uniform(0.35, 0.5)), center=(0, s / 2 - 0.02, h + 0.22)), o, T)
        leg = rng.uniform(0.02, 0.04)
        for ux in (-1, 1):
            for uy in (-1, 1):
                mb.add(*box_mesh((leg, leg, h - 0.02), center=(ux * (s / 2 - leg), uy * (s / 2 - leg), (h - 0.02) / 2)),
                       o, T)
    elif kind in ("cabinet", "sofa"):
        if kind == "cabinet":
            sx, sy, h = rng.uniform(0.4, 1.6), rng.uniform(0.35, 0.65), rng.uniform(0.5, 2.0)
        else:
            sx, sy, h = rng.uniform(1.4, 2.2), rng.uniform(0.8, 1.0), rng.uniform(0.7, 0.9)
        pl = _place(rng, sx, sy, W, D, footprints, against_wall=True)
        if pl is None:
            return 0
        x, y, yaw = pl
        T = _yaw(yaw, (x, y, 0))
        o = mb.new_object(mat, kind)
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
    elif kind == "shelf":
        sx, sy, h = rng.uniform(0.6, 1.4), rng.uniform(0.25, 0.4), rng.uniform(1.0, 2.2)
        pl = _place(rng, sx, sy, W, D, footprints, against_wall=True)
        if pl is None:
            return 0
        x, y, yaw = pl
        T = _yaw(yaw, (x, y, 0))
        o = mb.new_object(mat, "shelf")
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
    elif kind in ("box", "cylinder", "sphere", "lamp"):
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
            roll = rng.normal(0, np.radians(3))
            c, s = np.cos(roll), np.sin(roll)
            T[:3, :3] = T[:3, :3] @ np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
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
