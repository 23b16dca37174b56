"""Readers for posed RGB-D sequences on disk: the 7-Scenes layout and the TUM RGB-D layout.

A sequence is a list of :class:`Frame` (paths + camera-to-world pose) and the depth camera's intrinsics.
Nothing is decoded until :meth:`Sequence.depth` / :meth:`Sequence.color` are called. The folders are parsed by
``depthfill.io.layouts`` (the same TUM lists, association in time, 7-Scenes file names and intrinsics as
``depthfill complete --input``); this module adds the poses.
"""
from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..geometry import fit_intrinsics
from ..io import read_color, read_depth
from ..io.layouts import (SEVEN_SCENES_DEPTH_SCALE, SEVEN_SCENES_INVALID, TUM_DEPTH_SCALE, TUM_MAX_DT,
                          nearest_in_time, read_tum_list, seven_scenes_files, seven_scenes_intrinsics, tum_frames,
                          tum_intrinsics)
from ..types import Intrinsics


@dataclasses.dataclass(frozen=True)
class Frame:
    """One posed RGB-D frame.

    Attributes:
        index: position in the sequence (0-based).
        name: a stable name for output files ("frame-000123" or the TUM depth timestamp).
        color_path, depth_path: files.
        pose: (4, 4) float64 camera-to-world, metres, OpenCV camera frame (x right, y down, z forward).
    """

    index: int
    name: str
    color_path: Path
    depth_path: Path
    pose: np.ndarray


@dataclasses.dataclass(frozen=True)
class Sequence:
    """A posed RGB-D sequence.

    Attributes:
        root: the sequence folder.
        layout: "7scenes" or "tum".
        frames: the frames in order.
        intrinsics: depth camera Intrinsics at the native depth resolution.
        depth_scale: stored depth units per metre (1000 for 7-Scenes, 5000 for TUM).
        invalid_value: stored value meaning "no depth" besides 0 (7-Scenes: 65535), or None.
    """

    root: Path
    layout: str
    frames: tuple
    intrinsics: Intrinsics
    depth_scale: float
    invalid_value: int | None = None

    def __len__(self) -> int:
        return len(self.frames)

    def depth(self, i: int) -> np.ndarray:
        """(H, W) float32 metres, 0 = missing (7-Scenes' 65535 'invalid' is mapped to 0)."""
        return read_depth(self.frames[i].depth_path, scale=self.depth_scale, invalid_value=self.invalid_value)

    def color(self, i: int) -> np.ndarray:
        """(H, W, 3) uint8 RGB."""
        return read_color(self.frames[i].color_path)


def _read_pose_txt(path: Path) -> np.ndarray:
    import warnings

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)  # numpy's "input contained no data": said below
            T = np.loadtxt(path, dtype=np.float64)
    except (OSError, ValueError) as exc:
        raise InputError(f"{path}: unreadable pose ({exc})") from None
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        raise InputError(f"{path}: a pose must be a finite 4x4 matrix, got shape {T.shape}")
    from ..render.raycast import check_pose  # (rigid, not mirrored: named by its file, not at fusion time)

    return check_pose(T, name=str(path))


def read_7scenes(root, *, intrinsics: Intrinsics | None = None) -> Sequence:
    """A 7-Scenes folder: ``frame-NNNNNN.color.png|jpg``, ``.depth.png`` (uint16 mm, 65535 = missing),
    ``.pose.txt`` (4x4 camera-to-world, metres). Intrinsics: ``intrinsics``, else the folder's
    ``camera-intrinsics.txt``, else fx = fy = 585, cx = 320, cy = 240 at 640x480 (the dataset's published
    values), fitted to the depth size (:func:`depthfill.geometry.fit_intrinsics`: rescaled for a resized
    sequence, an InputError for another aspect ratio). The image size is taken from the first depth image."""
    root = Path(root)
    if not root.is_dir():
        raise InputError(f"{root}: not a directory")
    frames = []
    for stem, color, depth in seven_scenes_files(root):
        pose = root / f"{stem}.pose.txt"
        if color is None or not pose.is_file():
            what = " and ".join(w for w, ok in (("its color image", color is not None), (pose.name, pose.is_file()))
                                if not ok)
            raise InputError(f"{root}: frame {stem} lacks {what}")
        frames.append((stem, color, depth, _read_pose_txt(pose)))
    if not frames:
        raise InputError(f"{root}: no frame-NNNNNN.depth.png files (not a 7-Scenes sequence folder)")
    have = {s for s, _, _, _ in frames}
    orphans = sorted({q.name.split(".")[0] for pattern in ("frame-*.color.*", "frame-*.pose.txt")
                      for q in root.glob(pattern)} - have)
    if orphans:
        from ..errors import warn_input

        warn_input(f"{root}: {len(orphans)} frame(s) have no depth file and are left out (first: {orphans[0]}); "
                   "frame numbers (--frames) count the frames that are there")
    from PIL import Image

    with Image.open(frames[0][2]) as im:
        width, height = im.size
    if intrinsics is None and not (root / "camera-intrinsics.txt").is_file():
        from ..errors import warn_input

        warn_input(f"{root}: no camera-intrinsics.txt: 7-Scenes' Kinect v1 values fx = fy = 585, (320, 240) at "
                   "640x480 are used; for another camera put its 3x3 matrix in camera-intrinsics.txt")
    K = fit_intrinsics(intrinsics if intrinsics is not None else seven_scenes_intrinsics(root), width, height,
                       what=frames[0][2].name)
    return Sequence(root=root, layout="7scenes",
                    frames=tuple(Frame(i, s, c, d, T) for i, (s, c, d, T) in enumerate(frames)),
                    intrinsics=K, depth_scale=SEVEN_SCENES_DEPTH_SCALE, invalid_value=SEVEN_SCENES_INVALID)


def quaternion_pose(t, q_xyzw) -> np.ndarray:
    """(4, 4) pose from a translation and a unit quaternion (x, y, z, w), TUM's order."""
    x, y, z, w = np.asarray(q_xyzw, np.float64) / np.linalg.norm(q_xyzw)
    R = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                  [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                  [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = t
    return T


def read_tum(root, *, intrinsics: Intrinsics | None = None, max_dt: float = TUM_MAX_DT) -> Sequence:
    """A TUM RGB-D folder: ``rgb.txt``, ``depth.txt``, ``groundtruth.txt`` (timestamp tx ty tz qx qy qz qw).

    Each depth frame is matched to the nearest color image and the nearest ground-truth pose, both within
    ``max_dt`` seconds (``depthfill.io.layouts.TUM_MAX_DT``, the rule of ``depthfill complete --input``);
    unmatched depth frames are skipped. Depth is uint16 at 5000 per metre. Intrinsics default to the
    folder's ``camera-intrinsics.txt`` (a 3x3 matrix) when present, else, with a warning, the TUM/PrimeSense
    525 / 319.5 / 239.5 at 640x480."""
    root = Path(root)
    need = [root / n for n in ("rgb.txt", "depth.txt", "groundtruth.txt")]
    missing = [p.name for p in need if not p.is_file()]
    if missing:
        raise InputError(f"{root}: not a TUM sequence folder (missing {', '.join(missing)})")
    gt = read_tum_list(need[2], fields=7, numbers=True)
    if not gt:
        raise InputError(f"{root}: groundtruth.txt lists no pose")
    gt_t = [t for t, _ in gt]
    frames, no_pose = [], []
    paired = tum_frames(root, max_dt=max_dt)
    no_color = len(read_tum_list(need[1])) - len(paired)
    for f in paired:
        j = nearest_in_time(gt_t, f.timestamp, max_dt)
        if j is None:
            no_pose.append(f.name)
            continue
        vals = [float(v) for v in gt[j][1][:7]]
        frames.append(Frame(len(frames), f.name, f.color, f.depth, quaternion_pose(vals[:3], vals[3:7])))
    if not frames:
        raise InputError(f"{root}: no depth frame has a color image and a pose within {max_dt} s")
    if no_pose or no_color:
        from ..errors import warn_input

        why = [f"{n} {what} within {max_dt} s" for n, what in ((no_color, "have no color image"),
                                                                (len(no_pose), "have no ground-truth pose")) if n]
        warn_input(f"{root}: depth frames left out: {' and '.join(why)}"
                   + (f" (first without a pose: {no_pose[0]})" if no_pose else "")
                   + "; frame numbers (--frames) count the frames that are kept")
    if intrinsics is None:
        intrinsics = tum_intrinsics(root)  # the folder's camera-intrinsics.txt, as `complete --input` reads it
        if not (root / "camera-intrinsics.txt").is_file():
            from ..errors import warn_input

            warn_input(f"{root}: no camera-intrinsics.txt: the PrimeSense defaults fx = fy = 525, (319.5, 239.5) are "
                       "used; TUM's own calibrations differ (fr1 517.3 / 516.5 / 318.6 / 255.3, fr2 520.9 / 521.0 "
                       "/ 325.1 / 249.7, fr3 535.4 / 539.2 / 320.1 / 247.6): put yours, as a 3x3 matrix, in "
                       "camera-intrinsics.txt")
    return Sequence(root=root, layout="tum", frames=tuple(frames), intrinsics=intrinsics,
                    depth_scale=TUM_DEPTH_SCALE)


def read_sequence(root, *, intrinsics: Intrinsics | None = None) -> Sequence:
    """Detect the layout of ``root`` (7-Scenes or TUM) and read it."""
    root = Path(root)
    if not root.is_dir():
        raise InputError(f"{root}: not a directory")
    if (root / "depth.txt").is_file():
        return read_tum(root, intrinsics=intrinsics)
    if any(root.glob("frame-*.depth.png")):
        return read_7scenes(root, intrinsics=intrinsics)
    raise InputError(f"{root}: unknown sequence layout: expected 7-Scenes frame-NNNNNN.depth.png files "
                     "or a TUM folder with rgb.txt/depth.txt/groundtruth.txt")
