"""Ray casting a triangle mesh into a pinhole view: depth, normals, triangle and object ids.

Rays follow depthfill's pixel convention (OpenCV, pixel centres at integer coordinates: see
depthfill.types), generated with :func:`depthfill.geometry.pixel_rays`. Open3D's own
``RaycastingScene.create_rays_pinhole`` puts pixel centres at ``u + 0.5``; it is not used here.
"""
from __future__ import annotations

import dataclasses

import numpy as np

from ..errors import InputError, MissingDependency
from ..geometry import pixel_rays
from ..types import Intrinsics, as_intrinsics

#: Open3D's id for "no hit" (primitive and geometry ids).
INVALID_ID = np.uint32(0xFFFFFFFF)


def _o3d():
    try:
        import open3d as o3d
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise MissingDependency("depthfill.render (make-dataset, TSDF fusion, ray casting) needs Open3D: pip "
                                "install 'depthfill[render]' (and apt-get install -y libusb-1.0-0 on Debian; "
                                f"import said: {exc})") from None
    return o3d


def check_pose(cam_to_world, *, name: str = "cam_to_world") -> np.ndarray:
    """Check a (4, 4) rigid camera-to-world matrix (metres); return it as float64."""
    T = np.asarray(cam_to_world, dtype=np.float64)
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        raise InputError(f"{name} must be a finite (4, 4) matrix, got shape {T.shape}")
    R = T[:3, :3]
    if not np.allclose(R @ R.T, np.eye(3), atol=1e-3) or not np.allclose(T[3], [0, 0, 0, 1]):
        raise InputError(f"{name} is not a rigid transform (rotation not orthonormal or last row not 0 0 0 1)")
    if np.linalg.det(R) < 0:
        raise InputError(f"{name} mirrors (its rotation's determinant is -1): a rigid camera pose rotates; a flipped "
                         "axis (another camera convention, e.g. OpenGL's y up / z back applied to one axis only) "
                         "is the usual cause")
    return T


@dataclasses.dataclass(frozen=True)
class RenderedView:
    """What a ray-cast view sees.

    Attributes:
        depth: (H, W) float32 z-depth in metres along the camera's optical axis, 0 = no surface.
        normals: (H, W, 3) float32 unit normals in the OpenCV camera frame, facing the camera (n . ray <= 0),
            0 where depth is 0.
        triangle_ids: (H, W) int64 index of the hit triangle, -1 = none.
        object_ids: (H, W) int64 object (or geometry) id of the hit triangle, -1 = none.
        points: (H, W, 3) float32 hit points in world coordinates, metres (0 where none).
        intrinsics: the view's Intrinsics (width, height set).
    """

    depth: np.ndarray
    normals: np.ndarray
    triangle_ids: np.ndarray
    object_ids: np.ndarray
    points: np.ndarray
    intrinsics: Intrinsics


class MeshRaycaster:
    """A triangle mesh prepared for ray casting (Open3D ``RaycastingScene``, Embree BVH).

    Args:
        vertices: (V, 3) float world coordinates, metres.
        triangles: (T, 3) int vertex indices.
        object_ids: optional (T,) int object id per triangle (default: all 0).
        corner_normals: optional (T, 3, 3) float normals at each triangle corner (world frame); the hit normal
            interpolates them barycentrically (smooth shading of spheres, TSDF meshes). Default: face normals.
        nthreads: threads Embree may use per call (0 = all cores). Processes that already run one per core
            (the dataset builders) pass 1: the extra threads only add scheduling cost there.
    """

    def __init__(self, vertices, triangles, *, object_ids=None, corner_normals=None, nthreads: int = 0):
        o3d = _o3d()
        V = np.ascontiguousarray(vertices, dtype=np.float32)
        F = np.ascontiguousarray(triangles, dtype=np.uint32)
        if V.ndim != 2 or V.shape[1] != 3:
            raise InputError(f"vertices must be (V, 3), got shape {V.shape}")
        if F.ndim != 2 or F.shape[1] != 3:
            raise InputError(f"triangles must be (T, 3), got shape {F.shape}")
        if len(F) == 0:
            raise InputError("mesh has no triangles")
        if F.max() >= len(V):
            raise InputError(f"triangles index vertex {int(F.max())} but there are only {len(V)} vertices")
        self.vertices = V
        self.triangles = F.astype(np.int64)
        if object_ids is None:
            self.object_ids = np.zeros(len(F), np.int64)
        else:
            self.object_ids = np.asarray(object_ids, dtype=np.int64)
            if self.object_ids.shape != (len(F),):
                raise InputError(f"object_ids must be ({len(F)},), got shape {self.object_ids.shape}")
        self.corner_normals = None
        if corner_normals is not None:
            cn = np.asarray(corner_normals, dtype=np.float32)
            if cn.shape != (len(F), 3, 3):
                raise InputError(f"corner_normals must be ({len(F)}, 3, 3), got shape {cn.shape}")
            self.corner_normals = cn
            # only triangles whose corner normals differ need interpolation (spheres, cylinder sides, TSDF)
            self._smooth = np.any(np.abs(cn - cn[:, :1]) > 1e-6, axis=(1, 2))
        self.nthreads = int(nthreads)
        self._scene = o3d.t.geometry.RaycastingScene()
        self._scene.add_triangles(o3d.core.Tensor(V), o3d.core.Tensor(F))

    def cast(self, origins: np.ndarray, directions: np.ndarray) -> dict:
        """Cast (N, 3) rays. Returns t_hit (N,) in units of the direction's length (inf = miss), triangle ids
        (N,) int64 (-1 = miss), barycentric uvs (N, 2) and face normals (N, 3)."""
        o3d = _o3d()
        rays = np.concatenate([np.asarray(origins, np.float32).reshape(-1, 3),
                               np.asarray(directions, np.float32).reshape(-1, 3)], axis=1)
        out = self._scene.cast_rays(o3d.core.Tensor(np.ascontiguousarray(rays)), nthreads=self.nthreads)
        prim = out["primitive_ids"].numpy().astype(np.int64)
        prim[prim == int(INVALID_ID)] = -1
        return {"t_hit": out["t_hit"].numpy(), "triangle_ids": prim, "uvs": out["primitive_uvs"].numpy(),
                "face_normals": out["primitive_normals"].numpy()}

    def occluded(self, origins: np.ndarray, directions: np.ndarray, *, tfar: float = 1.0) -> np.ndarray:
        """(N,) bool: does any triangle lie on the segment origin + t direction, 0 < t < tfar?"""
        rays = np.concatenate([np.asarray(origins, np.float32).reshape(-1, 3),
                               np.asarray(directions, np.float32).reshape(-1, 3)], axis=1)
        return self.occluded_rays(rays, tfar=tfar)

    def occluded_rays(self, rays: np.ndarray, *, tfar: float = 1.0) -> np.ndarray:
        """:meth:`occluded` for rays already packed as an (N, 6) float32 array (ox oy oz dx dy dz): no copy."""
        o3d = _o3d()
        rays = np.ascontiguousarray(rays, dtype=np.float32)
        if rays.ndim != 2 or rays.shape[1] != 6:
            raise InputError(f"rays must be (N, 6), got shape {rays.shape}")
        if len(rays) == 0:
            return np.zeros(0, bool)
        occ = self._scene.test_occlusions(o3d.core.Tensor(rays), tnear=0.0, tfar=float(tfar), nthreads=self.nthreads)
        return occ.numpy().astype(bool)

    def hit_normals(self, hits: dict) -> np.ndarray:
        """(N, 3) world-frame unit normals at the hits of :meth:`cast` (0 for misses), not yet oriented."""
        tri = hits["triangle_ids"]
        ok = tri >= 0
        n = np.zeros((len(tri), 3), np.float32)
        n[ok] = hits["face_normals"][ok]
        if self.corner_normals is not None:
            sm = np.flatnonzero(ok)
            sm = sm[self._smooth[tri[sm]]]
            if len(sm):
                uv = hits["uvs"][sm]
                cn = self.corner_normals[tri[sm]]
                m = (cn[:, 0] * (1.0 - uv[:, 0] - uv[:, 1])[:, None] + cn[:, 1] * uv[:, 0:1]
                     + cn[:, 2] * uv[:, 1:2])
                norm = np.sqrt(np.einsum("ij,ij->i", m, m))[:, None]
                n[sm] = np.where(norm > 1e-6, m / np.maximum(norm, 1e-12), n[sm])
        return n

    def render(self, intrinsics, cam_to_world, *, width: int | None = None, height: int | None = None,
               max_depth: float = np.inf) -> RenderedView:
        """Render one pinhole view.

        Args:
            intrinsics: Intrinsics (width/height used unless given here) or anything as_intrinsics takes.
            cam_to_world: (4, 4) camera-to-world pose, metres (OpenCV camera frame: x right, y down, z forward).
            width, height: image size in pixels when the intrinsics do not state it.
            max_depth: z-depth in metres beyond which a hit is reported as 0 (none).

        Returns:
            RenderedView with z-depth = t_hit (rays are (x, y, 1) in the camera frame, so the hit parameter is
            the camera-z distance), camera-frame normals facing the camera.
        """
        K = as_intrinsics(intrinsics)
        W = int(width or K.width)
        H = int(height or K.height)
        if W <= 0 or H <= 0:
            raise InputError("render: image size unknown; pass width/height or intrinsics with the size stated")
        T = check_pose(cam_to_world)
        R, t = T[:3, :3], T[:3, 3]
        rays_cam = pixel_rays(H, W, K).reshape(-1, 3).astype(np.float32)
        dirs = rays_cam @ R.T.astype(np.float32)
        hits = self.cast(np.broadcast_to(t, dirs.shape), dirs)
        th = hits["t_hit"]
        tri = hits["triangle_ids"]
        ok = np.isfinite(th) & (tri >= 0) & (th <= max_depth) & (th > 0)
        depth = np.where(ok, th, 0.0).astype(np.float32)
        n_world = self.hit_normals(hits)
        n_cam = n_world @ R.astype(np.float32)  # R^T n, row-wise
        facing = np.einsum("ij,ij->i", n_cam, rays_cam)
        n_cam[facing > 0] *= -1
        n_cam[~ok] = 0
        tri = np.where(ok, tri, -1)
        obj = np.where(ok, self.object_ids[np.maximum(tri, 0)], -1)
        pts = np.where(ok[:, None], t.astype(np.float32)[None, :] + dirs * th[:, None], np.float32(0))
        return RenderedView(depth=depth.reshape(H, W), normals=n_cam.astype(np.float32).reshape(H, W, 3),
                            triangle_ids=tri.reshape(H, W), object_ids=obj.reshape(H, W),
                            points=pts.astype(np.float32).reshape(H, W, 3), intrinsics=K.with_size(W, H))


def look_at(eye, target, *, up=(0.0, 0.0, 1.0)) -> np.ndarray:
    """(4, 4) camera-to-world pose of an OpenCV camera at ``eye`` looking at ``target`` (world z up by default).

    The camera's y axis (image down) points as close to -up as possible."""
    eye = np.asarray(eye, np.float64)
    z = np.asarray(target, np.float64) - eye
    if np.linalg.norm(z) < 1e-12:
        raise InputError("look_at: eye and target coincide")
    z /= np.linalg.norm(z)
    up = np.asarray(up, np.float64)
    x = np.cross(z, up)
    if np.linalg.norm(x) < 1e-9:  # looking along up: pick any perpendicular
        x = np.cross(z, [1.0, 0.0, 0.0] if abs(z[0]) < 0.9 else [0.0, 1.0, 0.0])
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = x, y, z, eye
    return T
