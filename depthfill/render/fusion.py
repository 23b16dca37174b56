"""TSDF fusion of posed depth frames into a triangle mesh (Open3D ``t.geometry.VoxelBlockGrid``).

The legacy ``ScalableTSDFVolume`` returned empty meshes with Open3D 0.20 / numpy 2 here: not used.
"""
from __future__ import annotations

import dataclasses
import time
from typing import Iterable

import numpy as np

from .._checks import as_depth
from ..errors import InputError
from ..types import as_intrinsics
from .raycast import _o3d, check_pose


@dataclasses.dataclass(frozen=True)
class FusedMesh:
    """A mesh extracted from a TSDF volume.

    Attributes:
        vertices: (V, 3) float32 world coordinates, metres.
        triangles: (T, 3) int64 vertex indices.
        vertex_normals: (V, 3) float32 unit normals (from the TSDF gradient), world frame.
        n_frames: number of frames integrated.
        voxel_size: metres.
        seconds: wall time of integration + extraction.
    """

    vertices: np.ndarray
    triangles: np.ndarray
    vertex_normals: np.ndarray
    n_frames: int
    voxel_size: float
    seconds: float

    def corner_normals(self) -> np.ndarray:
        """(T, 3, 3) vertex normals at each triangle corner (for smooth rendering)."""
        return self.vertex_normals[self.triangles]


#: Above this many TSDF blocks mesh extraction is warned of (see TSDFFusion._warn_if_extraction_may_crash).
LARGE_VOLUME_BLOCKS = 30000


class TSDFFusion:
    """Integrate depth frames one at a time, then extract a mesh.

    Args:
        voxel_size: voxel edge in metres (0.01 = 1 cm).
        trunc_voxels: signed-distance truncation, in voxels (Open3D's ``trunc_voxel_multiplier``).
        depth_max: depth beyond which raw depth is ignored, metres (the paper fuses up to 4 m).
        block_resolution: voxels per block edge.
        block_count: initial hash-map capacity in blocks.

    Notes:
        Pixel convention. Open3D's integration reads the depth pixel ``floor(u)`` for a voxel projecting to
        ``u`` (pixel centres at ``u + 0.5``), whereas depthfill's pixel centres are at integer ``u``
        (OpenCV). The principal point handed to Open3D is therefore shifted by +0.5 so that a voxel reads the
        pixel nearest to its projection, ``round(u)``.
    """

    def __init__(self, *, voxel_size: float = 0.01, trunc_voxels: float = 8.0, depth_max: float = 4.0,
                 block_resolution: int = 16, block_count: int = 20000):
        if voxel_size <= 0:
            raise InputError(f"voxel_size must be positive metres, got {voxel_size}")
        if depth_max <= 0:
            raise InputError(f"depth_max must be positive metres, got {depth_max}")
        o3d = _o3d()
        self._o3d = o3d
        self.voxel_size = float(voxel_size)
        self.trunc_voxels = float(trunc_voxels)
        self.depth_max = float(depth_max)
        self._device = o3d.core.Device("CPU:0")
        self._vbg = o3d.t.geometry.VoxelBlockGrid(
            attr_names=("tsdf", "weight"), attr_dtypes=(o3d.core.float32, o3d.core.float32),
            attr_channels=((1,), (1,)), voxel_size=self.voxel_size, block_resolution=int(block_resolution),
            block_count=int(block_count), device=self._device)
        self.n_frames = 0
        self.seconds = 0.0

    def integrate(self, depth, intrinsics, cam_to_world) -> None:
        """Fuse one frame.

        Args:
            depth: (H, W) float metres, 0 = missing.
            intrinsics: of this depth image (OpenCV convention).
            cam_to_world: (4, 4) camera-to-world pose, metres.
        """
        t0 = time.perf_counter()
        o3d = self._o3d
        d = as_depth(depth)
        if not np.any(d > 0):  # all 0 / NaN: Open3D would fail with a bare RuntimeError
            raise InputError("depth has no observed pixel (all 0 or NaN): nothing to integrate")
        K = as_intrinsics(intrinsics)
        T = check_pose(cam_to_world)
        Kt = o3d.core.Tensor(np.array([[K.fx, 0, K.cx + 0.5], [0, K.fy, K.cy + 0.5], [0, 0, 1]], np.float64))
        ext = o3d.core.Tensor(np.linalg.inv(T))
        img = o3d.t.geometry.Image(o3d.core.Tensor(np.ascontiguousarray(d.astype(np.float32))))
        blocks = self._vbg.compute_unique_block_coordinates(img, Kt, ext, depth_scale=1.0,
                                                            depth_max=self.depth_max,
                                                            trunc_voxel_multiplier=self.trunc_voxels)
        self._vbg.integrate(blocks, img, Kt, ext, depth_scale=1.0, depth_max=self.depth_max,
                            trunc_voxel_multiplier=self.trunc_voxels)
        self.n_frames += 1
        self.seconds += time.perf_counter() - t0

    def _warn_if_extraction_may_crash(self) -> None:
        """Open3D 0.19's marching cubes died with a segmentation fault (no message, whatever the block capacity)
        on a volume of ~35.6k blocks (the 58-frame TUM cabinet at 3 mm voxels; 5 mm and coarser were fine): above
        LARGE_VOLUME_BLOCKS the user is told before, so that a crash has its reason."""
        try:
            blocks = int(self._vbg.hashmap().size())
        except (AttributeError, RuntimeError):
            return
        if blocks > LARGE_VOLUME_BLOCKS:
            from ..errors import warn_input

            warn_input(f"the TSDF volume holds {blocks} blocks of {self.voxel_size * 1000:g} mm voxels: Open3D's mesh "
                       "extraction has crashed (a segmentation fault) on volumes of about 35k blocks; if the build "
                       "dies now, use a larger --voxel (5 mm or more) or a lower --depth-max")

    def extract_mesh(self, *, min_frames: int = 1) -> FusedMesh:
        """Marching cubes on the fused TSDF, keeping voxels observed in at least ``min_frames`` frames
        (Open3D keeps weights strictly above its threshold, so the threshold passed is ``min_frames - 0.5``).
        An empty volume gives a mesh with no triangles."""
        if self.n_frames == 0:
            raise InputError("no frames were integrated: nothing to extract")
        t0 = time.perf_counter()
        self._warn_if_extraction_may_crash()
        try:
            mesh = self._vbg.extract_triangle_mesh(weight_threshold=float(min_frames) - 0.5)
        except RuntimeError as exc:  # Open3D raises on an empty surface
            if "shape {0}" not in str(exc):
                raise
            self.seconds += time.perf_counter() - t0
            return FusedMesh(np.zeros((0, 3), np.float32), np.zeros((0, 3), np.int64), np.zeros((0, 3), np.float32),
                             self.n_frames, self.voxel_size, self.seconds)
        V = mesh.vertex.positions.numpy().astype(np.float32)
        F = mesh.triangle.indices.numpy().astype(np.int64) if "indices" in mesh.triangle else np.zeros((0, 3), np.int64)
        if "normals" in mesh.vertex:
            N = mesh.vertex.normals.numpy().astype(np.float32)
            N /= np.maximum(np.linalg.norm(N, axis=1, keepdims=True), 1e-12)
        else:
            N = np.zeros_like(V)
        self.seconds += time.perf_counter() - t0
        return FusedMesh(vertices=V, triangles=F, vertex_normals=N, n_frames=self.n_frames,
                         voxel_size=self.voxel_size, seconds=self.seconds)


def fuse_frames(frames: Iterable[tuple[np.ndarray, object, np.ndarray]], *, voxel_size: float = 0.01,
                depth_max: float = 4.0, trunc_voxels: float = 8.0, min_frames: int = 1, progress: bool = False,
                total: int | None = None) -> FusedMesh:
    """Fuse (depth (H, W) metres, intrinsics, cam_to_world (4, 4)) triples into a mesh. See TSDFFusion."""
    fusion = TSDFFusion(voxel_size=voxel_size, depth_max=depth_max, trunc_voxels=trunc_voxels)
    it = frames
    if progress:
        from tqdm import tqdm

        it = tqdm(frames, total=total, desc="fuse", unit="frame")
    for depth, K, pose in it:
        fusion.integrate(depth, K, pose)
    return fusion.extract_mesh(min_frames=min_frames)


def write_mesh_ply(path, mesh: FusedMesh) -> None:
    """Write the mesh as a binary PLY (with vertex normals)."""
    o3d = _o3d()
    m = o3d.t.geometry.TriangleMesh()
    m.vertex.positions = o3d.core.Tensor(mesh.vertices)
    m.vertex.normals = o3d.core.Tensor(mesh.vertex_normals)
    m.triangle.indices = o3d.core.Tensor(mesh.triangles.astype(np.int32))
    o3d.t.io.write_triangle_mesh(str(path), m)
