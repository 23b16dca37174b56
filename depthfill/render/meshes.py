"""Building blocks of the procedural scenes: materials, a mesh builder and primitive meshes (boxes, quads,
cylinders, spheres), all numpy.

World frame: metres, z up (see :mod:`depthfill.render.scene`).
"""
from __future__ import annotations

import dataclasses

import numpy as np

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
