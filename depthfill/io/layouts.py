"""RGB-D folder layouts for batch completion: TUM, 7-Scenes, ScanNet, Open3D/Redwood, NYU Depth v2 raw dumps,
SUN RGB-D frame folders and plain pairs.

Each layout yields frames (name, color path, depth path) with the depth scale and default intrinsics of its
sensor; nothing is decoded here. The TUM and 7-Scenes rules (list parsing, association in time, file names,
intrinsics) are written once, here: ``depthfill.data.sequences`` reads posed sequences with the same functions.
"""
from __future__ import annotations

import dataclasses
import math
import re
from pathlib import Path

from .._checks import INVALID_DEPTH
from ..errors import InputError
from ..types import Intrinsics
from .intrinsics import CAMERA_PRESETS, read_intrinsics_txt

LAYOUTS = ("auto", "tum", "7scenes", "scannet", "redwood", "nyu", "sunrgbd", "pairs")
_IMG = (".png", ".jpg", ".jpeg", ".ppm")


@dataclasses.dataclass(frozen=True)
class FrameFiles:
    """One frame's files: its name (the outputs' stem), color and depth paths, and (TUM) the depth's time."""

    name: str
    color: Path
    depth: Path
    timestamp: float | None = None  # TUM: the depth image's timestamp, seconds
    intrinsics: Intrinsics | None = None  # the frame's own camera (SUN RGB-D), pixels; None = the folder's


@dataclasses.dataclass(frozen=True)
class FolderLayout:
    """A detected layout: its frames, depth scale (units per metre) and default intrinsics (or None)."""

    layout: str
    frames: tuple
    depth_scale: float
    intrinsics: Intrinsics | None
    invalid_value: int | None = None  # stored value meaning 'missing' besides 0 (7-Scenes: 65535)
    encoding: str = "linear"  # how the depth files store metres (depthfill.io.read_depth's encoding)
    rig: str | None = None  # a bundled rig registering the depth into the color camera (unregistered sensors)
    #: files of the folder's frames that have no partner (a color image without its depth, or the other way
    #: round, or beyond the layout's time rule), by name: not completed, and said so
    unpaired: tuple[str, ...] = ()


# ---- TUM RGB-D: rgb.txt, depth.txt (and groundtruth.txt), associated by time -----------------------------------
#: TUM depth units per metre.
TUM_DEPTH_SCALE = 5000.0
#: TUM's association rule: a depth image goes with the color image (and the pose) nearest in time, when at most
#: this many seconds apart (the TUM benchmark's associate.py uses 0.02 s too); other depth images are skipped.
TUM_MAX_DT = 0.02


def read_tum_list(path, *, fields: int = 1, numbers: bool = False) -> list[tuple[float, list[str]]]:
    """A TUM list: "TIMESTAMP FIELD ..." lines (``rgb.txt``/``depth.txt``: one path each; ``groundtruth.txt``:
    tx ty tz qx qy qz qw). Blank lines and ``#`` comments are skipped.

    Args:
        path: the list file.
        fields: how many fields each line needs after the timestamp (more are kept).
        numbers: the fields must be finite numbers too.

    Returns:
        [(timestamp seconds, [field, ...]), ...] in file order.

    Raises:
        InputError naming the file (unreadable) or the file and line (malformed).
    """
    path = Path(path)
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"{path}: unreadable TUM list ({exc})") from None
    expected = "TIMESTAMP " + " ".join(["NUMBER" if numbers else "PATH"] * fields)
    out = []
    for i, line in enumerate(text.splitlines(), 1):
        line = line.strip()
        if not line or line.startswith("#"):
            continue
        parts = line.split()
        try:
            if len(parts) < 1 + fields:
                raise ValueError
            values = [float(v) for v in (parts if numbers else parts[:1])]
            if not all(math.isfinite(v) for v in values):
                raise ValueError
        except ValueError:
            raise InputError(f"{path}:{i}: malformed line {line[:60]!r} (expected {expected!r})") from None
        out.append((values[0], parts[1:]))
    return out


def nearest_in_time(times, t: float, max_dt: float = TUM_MAX_DT) -> int | None:
    """Index of the entry of ``times`` (seconds) nearest to ``t``, or None when it is more than ``max_dt`` away."""
    import numpy as np

    times = np.asarray(times, np.float64)
    if times.size == 0:
        return None
    i = int(np.argmin(np.abs(times - t)))
    return i if abs(times[i] - t) <= max_dt else None


def tum_frames(root, *, max_dt: float = TUM_MAX_DT) -> tuple[FrameFiles, ...]:
    """The frames of a TUM folder: each image of ``depth.txt`` with the ``rgb.txt`` image nearest in time
    (:data:`TUM_MAX_DT`); named by the depth timestamp (``%.6f``), which ``FrameFiles.timestamp`` holds."""
    root = Path(root)
    rgb = read_tum_list(root / "rgb.txt")
    if not rgb:
        raise InputError(f"{root}/rgb.txt lists no image")
    times = [t for t, _ in rgb]
    frames = []
    for t, (rel, *_rest) in read_tum_list(root / "depth.txt"):
        i = nearest_in_time(times, t, max_dt)
        if i is not None:
            frames.append(FrameFiles(f"{t:.6f}", root / rgb[i][1][0], root / rel, t))
    return tuple(frames)


def tum_intrinsics(root) -> Intrinsics:
    """A TUM folder's depth intrinsics: its ``camera-intrinsics.txt`` (a 3x3 matrix; no size stated) when present,
    else the TUM / PrimeSense defaults (``CAMERA_PRESETS["tum"]``: 525 / 319.5 / 239.5 at 640x480, which TUM's own
    per-sequence calibrations differ from by a few pixels). Fit them to the images with fit_intrinsics."""
    txt = Path(root) / "camera-intrinsics.txt"
    return read_intrinsics_txt(txt) if txt.is_file() else CAMERA_PRESETS["tum"]


def _tum(root: Path) -> FolderLayout:
    frames = tum_frames(root)
    paired = {f.depth for f in frames}
    unpaired = tuple(rel for _, (rel, *_r) in read_tum_list(root / "depth.txt") if root / rel not in paired)
    return FolderLayout("tum", frames, TUM_DEPTH_SCALE, tum_intrinsics(root), unpaired=unpaired)


def natural_key(name) -> tuple:
    """A sort key ordering the numbers in file names by value: frame-2 before frame-10 (as a sequence was
    recorded), where text order puts frame-10 first.

    >>> sorted(["frame-10", "frame-2", "frame-1"], key=natural_key)
    ['frame-1', 'frame-2', 'frame-10']
    """
    import re

    text = getattr(name, "name", str(name))
    return tuple((0, int(t), t) if t.isdigit() else (1, 0, t) for t in re.split(r"(\d+)", text))


# ---- 7-Scenes: frame-N.color.png|jpg, frame-N.depth.png (and frame-N.pose.txt) -----------------------------------
#: 7-Scenes depth: uint16 millimetres, 65535 = no depth.
SEVEN_SCENES_DEPTH_SCALE = 1000.0
SEVEN_SCENES_INVALID = INVALID_DEPTH


def seven_scenes_files(root) -> list[tuple[str, Path | None, Path]]:
    """The frames of a 7-Scenes folder, in name order: (stem, color image or None, depth image) for every
    ``frame-*.depth.png``; the color image is ``STEM.color`` + .png, .jpg, .jpeg or .ppm (the first found)."""
    root = Path(root)
    out = []
    for d in sorted(root.glob("frame-*.depth.png"), key=natural_key):
        stem = d.name[: -len(".depth.png")]
        color = next((root / f"{stem}.color{e}" for e in _IMG if (root / f"{stem}.color{e}").is_file()), None)
        out.append((stem, color, d))
    return out


def seven_scenes_intrinsics(root) -> Intrinsics:
    """A 7-Scenes folder's depth intrinsics: its ``camera-intrinsics.txt`` (a 3x3 matrix for this folder's
    images; no size stated) when present, else the dataset's published Kinect v1 values at 640x480
    (``CAMERA_PRESETS["kinect-v1"]``). Fit them to the images with ``depthfill.geometry.fit_intrinsics``."""
    txt = Path(root) / "camera-intrinsics.txt"
    return read_intrinsics_txt(txt) if txt.is_file() else CAMERA_PRESETS["kinect-v1"]


def _7scenes(root: Path) -> FolderLayout:
    files = seven_scenes_files(root)
    frames = tuple(FrameFiles(stem, color, d) for stem, color, d in files if color is not None)
    stems = {stem for stem, _, _ in files}
    unpaired = [d.name for _, color, d in files if color is None]
    unpaired += [c.name for c in sorted(root.glob("frame-*.color.*"))
                 if c.suffix.lower() in _IMG and c.name[: -len(".color" + c.suffix)] not in stems]
    return FolderLayout("7scenes", frames, SEVEN_SCENES_DEPTH_SCALE, seven_scenes_intrinsics(root),
                        invalid_value=SEVEN_SCENES_INVALID, unpaired=tuple(sorted(unpaired)))


def _paired_dirs(root: Path, color_dir: str, depth_dir: str, layout: str) -> tuple[list[FrameFiles], list[str]]:
    """(frames, unpaired file names) of a folder with ``color_dir`` and ``depth_dir``: files paired by stem, or, when
    no stem pairs (Redwood numbers them independently), in order when both hold as many."""
    for sub in (color_dir, depth_dir):
        if not (root / sub).is_dir():
            raise InputError(f"{root}: layout {layout!r} needs a {sub}/ folder, and there is none")
    cs = [p for p in sorted((root / color_dir).iterdir(), key=natural_key) if p.suffix.lower() in _IMG]
    ds = [p for p in sorted((root / depth_dir).iterdir(), key=natural_key) if p.suffix.lower() == ".png"]
    colors = {p.stem: p for p in cs}
    frames = [FrameFiles(d.stem, colors[d.stem], d) for d in ds if d.stem in colors]
    if not frames and len(cs) == len(ds):
        return [FrameFiles(d.stem, c, d) for c, d in zip(cs, ds)], []
    depths = {d.stem for d in ds}
    unpaired = [f"{color_dir}/{c.name}" for c in cs if c.stem not in depths]
    unpaired += [f"{depth_dir}/{d.name}" for d in ds if d.stem not in colors]
    return frames, unpaired


def _scannet(root: Path) -> FolderLayout:
    frames, unpaired = _paired_dirs(root, "color", "depth", "scannet")
    K = None
    f = root / "intrinsic" / "intrinsic_depth.txt"
    if f.is_file():
        K = read_intrinsics_txt(f, width=640, height=480)
    return FolderLayout("scannet", tuple(frames), 1000.0, K or CAMERA_PRESETS["scannet"], unpaired=tuple(unpaired))


def _redwood(root: Path) -> FolderLayout:
    frames, unpaired = _paired_dirs(root, "color" if (root / "color").is_dir() else "image", "depth", "redwood")
    return FolderLayout("redwood", tuple(frames), 1000.0, CAMERA_PRESETS["primesense"], unpaired=tuple(unpaired))


# ---- NYU Depth v2 raw dumps: d-TIME-N.pgm (Kinect disparity), r-TIME-N.ppm (color), a-TIME-N.dump -----------------
#: NYU's raw pairing: every depth frame with the color frame nearest in time (the toolbox's get_synched_frames.m),
#: here only when at most this many seconds apart (the Kinect runs at 30 Hz; a longer gap is a dropped frame).
NYU_MAX_DT = 0.05
_NYU = re.compile(r"^(?P<kind>[dr])-(?P<t>\d+(?:\.\d+)?)-\d+\.(?P<ext>pgm|ppm)$")


def nyu_frames(root, *, max_dt: float = NYU_MAX_DT) -> tuple[FrameFiles, ...]:
    """The frames of an NYU Depth v2 raw scene folder: each ``d-TIME-N.pgm`` with the ``r-TIME-N.ppm`` nearest in
    time (at most ``max_dt`` seconds apart), in time order, named by the depth file (without ``d-``);
    ``FrameFiles.timestamp`` is the depth's time (seconds). Accelerometer dumps and other files are ignored."""
    depth, color = [], []
    for p in Path(root).iterdir():
        m = _NYU.match(p.name)
        if m and (m["kind"], m["ext"]) in (("d", "pgm"), ("r", "ppm")):
            (depth if m["kind"] == "d" else color).append((float(m["t"]), p))
    depth.sort()
    color.sort()
    times = [t for t, _ in color]
    frames = []
    for t, d in depth:
        i = nearest_in_time(times, t, max_dt)
        if i is not None:
            frames.append(FrameFiles(d.stem[2:], color[i][1], d, t))
    return tuple(frames)


def _nyu(root: Path) -> FolderLayout:
    # the intrinsics are the depth images' as stored (--rig none); the nyu rig's color camera replaces them
    frames = nyu_frames(root)
    paired = {f.depth.name for f in frames}
    unpaired = tuple(sorted(p.name for p in root.glob("d-*.pgm") if _NYU.match(p.name) and p.name not in paired))
    return FolderLayout("nyu", frames, 1000.0, CAMERA_PRESETS["nyu-depth"], encoding="nyu-raw", rig="nyu",
                        unpaired=unpaired)


# ---- SUN RGB-D: one folder per frame, image/NAME.jpg, depth/NAME.png (bit-rotated mm), intrinsics.txt ------------
def _sun_frame_dir(d: Path) -> bool:
    return (d / "intrinsics.txt").is_file() and (d / "image").is_dir() and (d / "depth").is_dir()


def _first_file(d: Path, suffixes) -> Path | None:
    return next((p for p in sorted(d.iterdir()) if p.suffix.lower() in suffixes), None)


def sun_rgbd_frames(root) -> tuple[FrameFiles, ...]:
    """The frames of a SUN RGB-D folder: ``root`` itself when it is one frame's folder (``image/``, ``depth/``,
    ``intrinsics.txt``), else every such folder below it, in path order; each frame's color is the first image in
    ``image/``, its depth the first PNG in ``depth/`` (``depth_bfx/``, the dataset's own filled depth, is not
    read), its intrinsics its ``intrinsics.txt``. Named by the folder's path below ``root`` ("/" -> "__")."""
    root = Path(root)
    dirs = [root] if _sun_frame_dir(root) else sorted(p.parent for p in root.rglob("intrinsics.txt")
                                                      if _sun_frame_dir(p.parent))
    frames = []
    for d in dirs:
        color, depth = _first_file(d / "image", _IMG), _first_file(d / "depth", (".png",))
        if color is None or depth is None:
            continue
        name = "__".join(d.relative_to(root).parts) or d.name
        frames.append(FrameFiles(name, color, depth, intrinsics=read_intrinsics_txt(d / "intrinsics.txt")))
    return tuple(frames)


def _sunrgbd(root: Path) -> FolderLayout:
    return FolderLayout("sunrgbd", sun_rgbd_frames(root), 1000.0, None, encoding="sun-rgbd")


_PAIR = re.compile(r"^(?:(?P<stem>.+?)[._-])?(?P<kind>color|rgb|depth)$", re.IGNORECASE)


def _pairs(root: Path) -> FolderLayout:
    """NAME_color.EXT + NAME_depth.EXT (or NAME.color / NAME-rgb ...), and a folder's bare color.EXT + depth.EXT
    (one frame, named as the folder). A second file for one frame's color or depth (x_color.png beside
    x_color.jpg) is listed among the unpaired files, not used."""
    groups: dict[str, dict[str, Path]] = {}
    extra: list[str] = []
    # lossless files first: of x_color.png and x_color.jpg the PNG is used (the JPEG listed as not used)
    lossless = (".png", ".ppm", ".pgm", ".pfm", ".exr", ".npy", ".tif", ".tiff")
    for p in sorted(root.iterdir(), key=lambda q: (q.suffix.lower() not in lossless, q.name)):
        if p.name.startswith(".") or p.suffix.lower() not in _IMG + (".exr", ".pfm", ".npy", ".pgm"):
            continue
        m = _PAIR.match(p.stem)
        if m:
            kind = "depth" if m["kind"].lower() == "depth" else "color"
            group = groups.setdefault(m["stem"] if m["stem"] is not None else root.resolve().name, {})
            if kind in group:
                extra.append(f"{p.name} (a second {kind} file for {group[kind].name}'s frame)")
                continue
            group[kind] = p
    frames = [FrameFiles(s, g["color"], g["depth"])
              for s, g in sorted(groups.items(), key=lambda kv: natural_key(kv[0])) if len(g) == 2]
    unpaired = tuple(p.name for g in groups.values() if len(g) == 1 for p in g.values())
    return FolderLayout("pairs", tuple(frames), 1000.0, None, unpaired=tuple(sorted(unpaired)) + tuple(extra))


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
        elif _sun_frame_dir(root) or (not (root / "depth").is_dir() and any(
                _sun_frame_dir(p.parent) for p in root.rglob("intrinsics.txt"))):
            layout = "sunrgbd"
        elif ((root / "color").is_dir() or (root / "image").is_dir()) and (root / "depth").is_dir():
            layout = "redwood"
        elif any(root.glob("d-*.pgm")) and any(root.glob("r-*.ppm")):
            layout = "nyu"
        else:
            layout = "pairs"
    found = {"tum": _tum, "7scenes": _7scenes, "scannet": _scannet, "redwood": _redwood, "nyu": _nyu,
             "sunrgbd": _sunrgbd, "pairs": _pairs}[layout](root)
    if not found.frames:
        files = sorted(p.name for p in root.iterdir() if not p.name.startswith("."))
        what = (f"; it holds {', '.join(files[:6])}" + (f" and {len(files) - 6} more" if len(files) > 6 else "")
                if files else "; it is empty")
        raise InputError(f"{root}: no color/depth frame pairs found for layout {layout!r} (TUM rgb.txt/depth.txt, "
                         "7-Scenes frame-N.color.jpg/.depth.png, ScanNet color/ depth/ intrinsic/, Redwood "
                         "color/ depth/, NYU raw d-*.pgm + r-*.ppm, SUN RGB-D image/ depth/ intrinsics.txt, or pairs "
                         f"NAME_color.png + NAME_depth.png, or one color.png + depth.png){what}")
    return found
