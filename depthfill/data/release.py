"""Readers for the original release's rendered training data (Matterport3D / ScanNet renders, for users who
have access), driven by a file list of color images and path rewriting rules.

The release lists color images relative to a root, e.g. ``17DRP5sb8fy/undistorted_color_images/<id>_i1_0.jpg``,
and keeps the raw depth, the rendered depth and the rendered normals beside them under other folders and
suffixes. A :class:`PathRules` says how to get from a color path to each of them; ``MATTERPORT_RULES`` is the
Matterport3D layout (``undistorted_depth_images/<id>_d1_0.png``, ``mesh_images/<id>_d1_0_mesh_depth.png``,
``mesh_images/<id>_d1_0_mesh_n{x,y,z}.png``), all depth at 4000 per metre, normals as three 16-bit PNGs in the
paper's OpenGL camera frame. Boundary labels are not part of that release: they are computed here from the
rendered depth and normals with :func:`depthfill.render.boundaries.boundary_labels`.

This reader has been tested on a small fake tree in that layout only (the real data needs a licence).
"""
from __future__ import annotations

import dataclasses
import re
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..io import read_color, read_depth, read_normals_png3
from ..io.intrinsics import CAMERA_PRESETS
from ..render.boundaries import boundary_labels
from ..types import Intrinsics


@dataclasses.dataclass(frozen=True)
class PathRules:
    """Regex rewrites (pattern, replacement) applied in order to a color path, per target."""

    raw: tuple
    depth: tuple
    normals: tuple  # three rule lists: x, y, z
    depth_scale: float = 4000.0
    normals_frame: str = "opengl"


_MP_IMG = (r"_i(\d+)_(\d+)\.(jpg|png)$",)
MATTERPORT_RULES = PathRules(
    raw=(("undistorted_color_images", "undistorted_depth_images"), (_MP_IMG[0], r"_d\1_\2.png")),
    depth=(("undistorted_color_images", "mesh_images"), (_MP_IMG[0], r"_d\1_\2_mesh_depth.png")),
    normals=tuple((("undistorted_color_images", "mesh_images"), (_MP_IMG[0], rf"_d\1_\2_mesh_n{c}.png"))
                  for c in "xyz"),
)


def _rewrite(path: str, rules) -> str:
    out = path
    for pat, rep in rules:
        out = re.sub(pat, rep, out)
    if out == path:
        raise InputError(f"path rules do not apply to {path!r}")
    return out


class ReleaseFileListDataset:
    """Samples named by a file list of color images (one relative path a line, '#' comments).

    Args:
        root: folder the listed paths are relative to.
        list_file: the file list.
        rules: PathRules (default: Matterport3D's).
        intrinsics: of the listed images (default: the "matterport" camera preset, 1280x1024); used only for
            the boundary labels.
        size: (width, height) to resize to (the paper trains at 320x256), or None.

    Items: numpy dicts with the keys of :func:`depthfill.data.format.read_sample` (boundary computed).
    """

    def __init__(self, root, list_file, *, rules: PathRules = MATTERPORT_RULES, intrinsics: Intrinsics | None = None,
                 size: tuple[int, int] | None = (320, 256)):
        self.root = Path(root)
        lf = Path(list_file)
        if not lf.is_file():
            raise InputError(f"{lf}: no such file list")
        self.items = [ln.split()[0] for ln in lf.read_text().splitlines() if ln.strip() and not ln.startswith("#")]
        if not self.items:
            raise InputError(f"{lf}: the file list is empty")
        self.rules = rules
        self.intrinsics = intrinsics or CAMERA_PRESETS["matterport"]
        self.size = size

    def __len__(self) -> int:
        return len(self.items)

    def paths(self, i: int) -> dict[str, Path]:
        c = self.items[i]
        r = self.rules
        return {"color": self.root / c, "raw": self.root / _rewrite(c, r.raw),
                "depth": self.root / _rewrite(c, r.depth),
                "normals": [self.root / _rewrite(c, n) for n in r.normals]}

    def __getitem__(self, i: int) -> dict:
        from . import augment as aug

        p = self.paths(i)
        raw = read_depth(p["raw"], scale=self.rules.depth_scale)
        depth = read_depth(p["depth"], scale=self.rules.depth_scale)
        normals = read_normals_png3(*p["normals"], frame=self.rules.normals_frame)
        from ..geometry import fit_intrinsics

        K = fit_intrinsics(self.intrinsics, depth.shape[1], depth.shape[0], what=p["depth"].name)
        s = {"color": read_color(p["color"]), "depth_raw": raw, "depth": depth, "normals": normals,
             "boundary": boundary_labels(depth, normals, K), "observed": (raw > 0) & (depth > 0),
             "unobserved": (raw == 0) & (depth > 0)}
        if s["color"].shape[:2] != depth.shape:
            from ..geometry import resize_with_intrinsics

            s["color"], _ = resize_with_intrinsics(s["color"], K, (depth.shape[1], depth.shape[0]),
                                                   interpolation="area")
        if self.size is not None:
            s, K = aug.resize(s, K, self.size)
        s["intrinsics"] = np.array([K.fx, K.fy, K.cx, K.cy], np.float32)
        s["name"] = self.items[i]
        return s
