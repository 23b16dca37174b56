"""RGB-D folder layouts for batch completion: TUM, 7-Scenes, ScanNet, Open3D/Redwood and plain pairs.

Each layout yields frames (name, color path, depth path) with the depth scale and default intrinsics of its
sensor; nothing is decoded here.
"""
from __future__ import annotations

import dataclasses
import re
from pathlib import Path

from ..errors import InputError
from ..types import Intrinsics
from .intrinsics import CAMERA_PRESETS, read_intrinsics_txt

LAYOUTS = ("auto", "tum", "7scenes", "scannet", "redwood", "pairs")
_IMG = (".png", ".jpg", ".jpeg", ".ppm")


@dataclasses.dataclass(frozen=True)
class FrameFiles:
    name: str
    color: Path
    depth: Path


@dataclasses.dataclass(frozen=True)
class FolderLayout:
    """A detected layout: its frames, depth scale (units per metre) and default intrinsics (or None)."""

    layout: str
    frames: tuple
    depth_scale: float
    intrinsics: Intrinsics | None
    invalid_value: int | None = None  # stored value meaning 'missing' besides 0 (7-Scenes: 65535)


def _tum_list(path: Path) -> list[tuple[float, str]]:
    """TUM's "timestamp path" lines; InputError naming the file and line for a malformed one."""
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"{path}: unreadable TUM list ({exc})") from None
    out = []
    for i, line in enumerate(text.splitlines(), 1):
        if line.startswith("#") or not line.strip():
            continue
        parts = line.split()
        try:
            if len(parts) < 2:
                raise ValueError
            ts = float(parts[0])
            if ts != ts or ts in (float("inf"), float("-inf")):
                raise ValueError
        except ValueError:
            raise InputError(f"{path}:{i}: malformed line {line[:60]!r} (expected 'TIMESTAMP PATH')") from None
        out.append((ts, parts[1]))
    return out


def _tum(root: Path) -> FolderLayout:
    rgb = _tum_list(root / "rgb.txt")
    if not rgb:
        raise InputError(f"{root}/rgb.txt lists no image")
    import numpy as np

    ts = np.array([t for t, _ in rgb])
    frames = []
    for t, rel in _tum_list(root / "depth.txt"):
        i = int(np.argmin(np.abs(ts - t)))
        if abs(ts[i] - t) <= 0.02:
            frames.append(FrameFiles(f"{t:.6f}", root / rgb[i][1], root / rel))
    return FolderLayout("tum", tuple(frames), 5000.0, CAMERA_PRESETS["tum"])


def _7scenes(root: Path) -> FolderLayout:
    frames = []
    for d in sorted(root.glob("frame-*.depth.png")):
        stem = d.name[: -len(".depth.png")]
        color = next((root / f"{stem}.color{e}" for e in _IMG if (root / f"{stem}.color{e}").is_file()), None)
        if color is not None:
            frames.append(FrameFiles(stem, color, d))
    K = CAMERA_PRESETS["kinect-v1"]
    if (root / "camera-intrinsics.txt").is_file():
        K = read_intrinsics_txt(root / "camera-intrinsics.txt", width=640, height=480)
    return FolderLayout("7scenes", tuple(frames), 1000.0, K, invalid_value=65535)


def _paired_dirs(root: Path, color_dir: str, depth_dir: str) -> list[FrameFiles]:
    colors = {p.stem: p for p in sorted((root / color_dir).iterdir()) if p.suffix.lower() in _IMG}
    frames = []
    for d in sorted((root / depth_dir).iterdir()):
        if d.suffix.lower() == ".png" and d.stem in colors:
            frames.append(FrameFiles(d.stem, colors[d.stem], d))
    if not frames:  # Redwood numbers color and depth files independently: pair them in order
        cs = [p for p in sorted((root / color_dir).iterdir()) if p.suffix.lower() in _IMG]
        ds = [p for p in sorted((root / depth_dir).iterdir()) if p.suffix.lower() == ".png"]
        if len(cs) == len(ds):
            frames = [FrameFiles(d.stem, c, d) for c, d in zip(cs, ds)]
    return frames


def _scannet(root: Path) -> FolderLayout:
    frames = _paired_dirs(root, "color", "depth")
    K = None
    f = root / "intrinsic" / "intrinsic_depth.txt"
    if f.is_file():
        K = read_intrinsics_txt(f, width=640, height=480)
    return FolderLayout("scannet", tuple(frames), 1000.0, K or CAMERA_PRESETS["scannet"])


def _redwood(root: Path) -> FolderLayout:
    frames = _paired_dirs(root, "color" if (root / "color").is_dir() else "image", "depth")
    return FolderLayout("redwood", tuple(frames), 1000.0, CAMERA_PRESETS["primesense"])


_PAIR = re.compile(r"^(?P<stem>.+?)[._-](?P<kind>color|rgb|depth)$", re.IGNORECASE)


def _pairs(root: Path) -> FolderLayout:
    groups: dict[str, dict[str, Path]] = {}
    for p in sorted(root.iterdir()):
        if p.suffix.lower() not in _IMG + (".exr", ".pfm", ".npy", ".pgm"):
            continue
        m = _PAIR.match(p.stem)
        if m:
            kind = "depth" if m["kind"].lower() == "depth" else "color"
            groups.setdefault(m["stem"], {})[kind] = p
    frames = [FrameFiles(s, g["color"], g["depth"]) for s, g in sorted(groups.items()) if len(g) == 2]
    return FolderLayout("pairs", tuple(frames), 1000.0, None)


def detect_layout(root, layout: str = "auto") -> FolderLayout:
    """Detect (or force) the layout of ``root`` and list its frames; InputError if none is found."""
    root = Path(root)
    if not root.is_dir():
        raise InputError(f"{root}: not a directory")
    if layout not in LAYOUTS:
        raise InputError(f"layout must be one of {LAYOUTS}, got {layout!r}")
    if layout == "auto":
        if (root / "rgb.txt").is_file() and (root / "depth.txt").is_file():
            layout = "tum"
        elif any(root.glob("frame-*.depth.png")):
            layout = "7scenes"
        elif (root / "color").is_dir() and (root / "depth").is_dir() and (root / "intrinsic").is_dir():
            layout = "scannet"
        elif ((root / "color").is_dir() or (root / "image").is_dir()) and (root / "depth").is_dir():
            layout = "redwood"
        else:
            layout = "pairs"
    found = {"tum": _tum, "7scenes": _7scenes, "scannet": _scannet, "redwood": _redwood, "pairs": _pairs}[layout](root)
    if not found.frames:
        raise InputError(f"{root}: no color/depth frame pairs found for layout {layout!r} (TUM rgb.txt/depth.txt, "
                         "7-Scenes frame-N.color.jpg/.depth.png, ScanNet color/ depth/ intrinsic/, Redwood "
                         "color/ depth/, or pairs NAME_color.png + NAME_depth.png)")
    return found
