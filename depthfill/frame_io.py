"""One RGB-D frame on disk: read its color and depth onto one pixel grid, write a completion's output files.

- :func:`read_frame`: a color file and a depth file -> (color (H, W, 3) uint8 RGB, depth (H, W) float32 metres,
  0 = missing); for an unregistered sensor the depth is first registered into the color camera (a Rig).
- :func:`write_outputs`: a Completion -> the files asked for (completed depth, normals, boundaries, occlusion
  weight, confidence, a picture, a point cloud, a JSON record); one small writer per kind (:data:`WRITERS`);
  all of them or none.
- :func:`frame_outputs`: the output paths of one frame of a folder (``BASE.depth.png``, ``BASE.panel.png``, ...).

The ``complete`` and ``demo`` commands read and write frames only through these. The file formats themselves
live in :mod:`depthfill.io`; this module sits above ``geometry`` (registration, back-projection) and ``viz``
(the picture), which ``io`` may not import.
"""
from __future__ import annotations

import dataclasses
import json
import os
from pathlib import Path
from typing import Any, Callable, Mapping

import numpy as np

from ._checks import INVALID_DEPTH, check_number
from .errors import InputError
from .geometry import backproject, fit_intrinsics, same_aspect
from .geometry.register import load_rig, register_depth, undistort_color
from .io import (read_color, read_depth, write_color, write_depth, write_normals_png, write_occlusion_weight,
                 write_uint16_png)
from .io.atomic import check_output_path, make_parent, temporary_path, why_not_written, write_text
from .io.depth import FLOAT_SUFFIXES
from .io.ply import write_ply



def read_frame(color_path, depth_path, *, depth_scale: float | None = None,
               invalid_value: int | None = INVALID_DEPTH, rig=None, resize: bool = False,
               depth_encoding: str = "linear") -> tuple[np.ndarray, np.ndarray]:
    """Read one RGB-D frame: its color image and its depth image, on one pixel grid.

    Args:
        color_path: the color image (JPG, PNG, PPM, ...; grey is replicated, alpha dropped).
        depth_path: the depth image: 16-bit PNG/PGM/TIFF or integer NPY in units of 1 / ``depth_scale`` metres,
            or float metres in EXR/PFM/NPY/TIFF.
        depth_scale: units per metre of integer depth (1000 = mm, 4000 = the paper's files, 5000 = TUM); needed
            for integer files, ignored by float ones.
        invalid_value: an integer depth value that also means missing (default 65535, Kinect / 7-Scenes);
            None = only 0.
        rig: for a sensor whose color and depth are not registered: a :class:`depthfill.Rig`, a bundled rig's
            name ("7scenes", "nyu") or a rig JSON path. The depth (of the rig's depth-camera size) is registered into
            the color camera at the color image's size, which must have the aspect ratio of the rig's color
            camera; the frame's intrinsics are then ``fit_intrinsics(rig.color, W, H)``. A rig that states lens
            distortion ("nyu") undistorts both images: the color returned is the undistorted color camera's.
        resize: when the color and depth sizes differ, resample the color to the depth's size (area
            interpolation); the depth, and so its intrinsics, are kept. False: a size mismatch is an InputError.
            With a rig whose color image is wider than the depth image (a high-resolution color camera), the
            depth is registered into a grid of the depth image's width at the color's aspect ratio and the color
            resampled to it, instead of into the full color grid, where most pixels would get no depth sample.
        depth_encoding: how integer depth stores metres (:func:`depthfill.io.read_depth`'s ``encoding``):
            "linear" (value / ``depth_scale``), "sun-rgbd" (SUN RGB-D's bit-rotated mm) or "nyu-raw" (NYU Depth
            v2's raw Kinect disparity PGM, in the depth camera: ``depth_scale`` is not used).

    Returns:
        (color, depth): (H, W, 3) uint8 RGB and (H, W) float32 z-depth in metres, 0 = missing, same H and W.

    Raises:
        InputError naming the file: missing, unreadable or malformed files, integer depth without
        ``depth_scale``, a depth of another size than the rig's depth camera, a color image of another aspect
        ratio than the rig's color camera, color and depth of different sizes without ``resize``.

    >>> from depthfill.samples import SAMPLES
    >>> color, depth = read_frame(SAMPLES / "tum" / "color.png", SAMPLES / "tum" / "depth.png", depth_scale=5000)
    >>> color.shape, color.dtype, depth.shape, depth.dtype
    ((480, 640, 3), dtype('uint8'), (480, 640), dtype('float32'))
    >>> color, depth = read_frame(SAMPLES / "7scenes" / "color.jpg", SAMPLES / "7scenes" / "depth.png",
    ...                           depth_scale=1000, rig="7scenes")  # depth now in the color camera
    >>> depth.shape, round(float(depth.max()), 3) > 0
    ((480, 640), True)
    """
    color_path, depth_path = Path(color_path), Path(depth_path)
    color = read_color(color_path)
    depth = read_depth(depth_path, scale=depth_scale, invalid_value=invalid_value, encoding=depth_encoding)
    if rig is not None:
        rig = load_rig(rig)
        h, w = color.shape[:2]
        grid = (depth.shape[1], max(1, round(depth.shape[1] * h / w))) if resize and w > depth.shape[1] else None
        depth = _register(color, depth, rig, color_path.name, depth_path.name, size=grid)
        color = undistort_color(color, rig)  # the depth is in the undistorted color camera (a no-op without)
        if grid is not None:
            import cv2

            color = cv2.resize(color, grid, interpolation=cv2.INTER_AREA)
    if color.shape[:2] != depth.shape:
        if not resize:
            raise InputError(f"{color_path.name} is {color.shape[1]}x{color.shape[0]} but {depth_path.name} is "
                             f"{depth.shape[1]}x{depth.shape[0]}: resample the color to the depth's size with "
                             "resize=True (the command's --resize; the depth's intrinsics are kept)")
        (h, w), (hd, wd) = color.shape[:2], depth.shape
        if abs((w / h) / (wd / hd) - 1) > 0.02:
            from .errors import warn_input

            warn_input(f"{color_path.name} ({w}x{h}, aspect {w / h:.3f}) is resampled to {depth_path.name}'s "
                       f"{wd}x{hd} (aspect {wd / hd:.3f}): stretched, it is not the view the depth sees (a crop "
                       "or another camera?); resize only images of one camera's view")
        import cv2

        color = cv2.resize(color, (depth.shape[1], depth.shape[0]), interpolation=cv2.INTER_AREA)
    return color, depth


def _register(color: np.ndarray, depth: np.ndarray, rig, color_name: str, depth_name: str,
              size: tuple[int, int] | None = None) -> np.ndarray:
    """The depth registered into the rig's color camera at the color image's size, or at ``size`` (width, height;
    the same aspect), the checks naming the files."""
    if (depth.shape[1], depth.shape[0]) != (rig.depth.width, rig.depth.height):
        raise InputError(f"{depth_name} is {depth.shape[1]}x{depth.shape[0]} but the rig's depth camera "
                         f"is {rig.depth.width}x{rig.depth.height}")
    h, w = color.shape[:2]
    try:
        fit_intrinsics(rig.color, w, h)
    except InputError:
        raise InputError(f"{color_name} is {w}x{h}, another aspect ratio than the rig's color camera "
                         f"({rig.color.width}x{rig.color.height})") from None
    return register_depth(depth, rig, size=size or (w, h))


# ---- outputs ---------------------------------------------------------------------------------------------------

@dataclasses.dataclass(frozen=True)
class _Frame:
    """What the writers read: the completion, the frame's inputs and the output settings."""

    result: Any  # a depthfill.Completion
    color: np.ndarray  # (H, W, 3) uint8 RGB, the input (any size: resampled to the output's)
    raw: np.ndarray  # (H, W) float32 metres, the raw input depth
    depth_scale: float | None  # units per metre of integer depth files (None = 1000)
    ply_min_confidence: float

    def color_at_output_size(self) -> np.ndarray:
        H, W = self.result.depth.shape
        if self.color.shape[:2] == (H, W):
            return self.color
        import cv2

        return cv2.resize(self.color, (W, H), interpolation=cv2.INTER_AREA)


def _unit_to_uint16(values: np.ndarray) -> np.ndarray:
    """[0, 1] values as a 16-bit image (65535 = 1)."""
    return np.clip(np.rint(values * 65535), 0, 65535).astype(np.uint16)


def _write_depth(path: Path, f: _Frame) -> None:
    scale = f.depth_scale if path.suffix.lower() not in FLOAT_SUFFIXES else 1.0
    write_depth(path, f.result.depth, scale=1000.0 if scale is None else scale)


def _write_normals(path: Path, f: _Frame) -> None:
    write_normals_png(path, f.result.normals)


def _write_boundaries(path: Path, f: _Frame) -> None:
    write_uint16_png(path, _unit_to_uint16(f.result.boundary_probs))


def _write_weight(path: Path, f: _Frame) -> None:
    write_occlusion_weight(path, f.result.weight)


def _write_confidence(path: Path, f: _Frame) -> None:
    write_uint16_png(path, _unit_to_uint16(f.result.confidence))


def _write_panel(path: Path, f: _Frame) -> None:
    """color | raw | completed (one depth colour scale, with its bar) | normals | confidence."""
    import cv2

    from .viz import colorize_confidence, colorize_depth, colorize_normals, depth_range, panel

    r = f.result
    H, W = r.depth.shape
    raw = f.raw if f.raw.shape == (H, W) else cv2.resize(f.raw, (W, H), interpolation=cv2.INTER_NEAREST_EXACT)
    vmin, vmax = depth_range(r.depth)
    tiles = [f.color_at_output_size(), colorize_depth(raw, vmin=vmin, vmax=vmax),
             colorize_depth(r.depth, vmin=vmin, vmax=vmax)]
    titles = ["color", f"raw ({_percent(float((raw == 0).mean()))} missing: grey)", f"completed ({r.method})"]
    if r.normals is not None:
        tiles.append(colorize_normals(r.normals))
        titles.append("predicted normals")
    if r.confidence is not None:
        tiles.append(colorize_confidence(r.confidence, r.underconstrained))
        n_under = int(r.underconstrained.sum()) if r.underconstrained is not None else 0
        titles.append(f"confidence ({n_under} underconstrained: red)" if n_under else "confidence")
    write_color(path, panel(tiles, titles, bar=(vmin, vmax), bar_after=2))  # beside the depths


def _percent(fraction: float) -> str:
    """A share as the panels and the summary lines print it: whole percents, but never "0%" or "100%" for a
    share that is not exactly that (a frame with a few observed pixels is "> 99%" missing)."""
    if 0 < fraction < 0.005:
        return "< 1%"
    if 0.995 <= fraction < 1:
        return "> 99%"
    return f"{100 * fraction:.0f}%"


def _write_ply(path: Path, f: _Frame) -> None:
    """The completed depth's points (metres, the output camera's OpenCV frame) with colour, normals and
    confidence; points below ``ply_min_confidence`` are dropped (underconstrained pixels have 0)."""
    r = f.result
    pts = backproject(r.depth, r.intrinsics).reshape(-1, 3)
    ok = r.depth.reshape(-1) > 0
    conf = None if r.confidence is None else r.confidence.reshape(-1)
    if conf is not None and f.ply_min_confidence > 0:
        ok &= conf >= f.ply_min_confidence
    normals = None if r.normals is None else r.normals.reshape(-1, 3)[ok]
    write_ply(path, pts[ok], f.color_at_output_size().reshape(-1, 3)[ok], normals=normals,
              confidence=None if conf is None else conf[ok])


def _write_json(path: Path, f: _Frame) -> None:
    """The Completion's record (sizes, intrinsics, timings, solver), the raw depth's hole fraction and the units
    per metre of the integer depth files written beside it (``depth_file_scale``; float files hold metres)."""
    from .io.atomic import json_safe

    rec = f.result.record()
    rec["hole_fraction"] = float((f.raw == 0).mean())
    rec["depth_file_scale"] = 1000.0 if f.depth_scale is None else float(f.depth_scale)
    write_text(path, json.dumps(json_safe(rec), indent=2))


@dataclasses.dataclass(frozen=True)
class OutputKind:
    """One kind of output file.

    Attributes:
        write: ``write(path, frame)``, atomic (a temporary file renamed into place).
        suffixes: the file suffixes accepted for it (lower case).
        needs: the Completion field it writes, which must not be None (None = always there).
        save_suffix: the name ending in a folder run (``BASE + save_suffix``; the depth's is ``.depth`` + format).
    """

    write: Callable[[Path, _Frame], None]
    suffixes: tuple[str, ...]
    needs: str | None = None
    save_suffix: str = ""


#: Integer and float depth formats of :func:`depthfill.io.write_depth`.
DEPTH_SUFFIXES = (".png", ".tif", ".tiff", ".pgm") + FLOAT_SUFFIXES

#: The output kinds and their writers.
WRITERS: dict[str, OutputKind] = {
    "depth": OutputKind(_write_depth, DEPTH_SUFFIXES),
    "normals": OutputKind(_write_normals, (".png",), "normals", ".normals.png"),
    "boundaries": OutputKind(_write_boundaries, (".png",), "boundary_probs", ".boundaries.png"),
    "weight": OutputKind(_write_weight, (".png",), "weight", ".weight.png"),
    "confidence": OutputKind(_write_confidence, (".png",), "confidence", ".confidence.png"),
    "panel": OutputKind(_write_panel, (".png", ".jpg", ".jpeg"), None, ".panel.png"),
    "ply": OutputKind(_write_ply, (".ply",), None, ".ply"),
    "json": OutputKind(_write_json, (".json",), None, ".json"),
}
#: File suffixes accepted for each output kind.
OUTPUT_SUFFIXES = {kind: w.suffixes for kind, w in WRITERS.items()}
#: Name endings of the extra outputs of one frame of a folder run (``--save``).
SAVE_SUFFIXES = {kind: w.save_suffix for kind, w in WRITERS.items() if kind != "depth"}

_MISSING = {"normals": "predicts no normals", "boundary_probs": "predicts no boundaries",
            "weight": "used no occlusion weight", "confidence": "has no confidence map"}


def _check_kinds(kinds) -> None:
    bad = [k for k in kinds if k not in WRITERS]
    if bad:
        raise InputError(f"unknown output kind(s) {bad}; choose from {', '.join(WRITERS)}")


def frame_outputs(base, save=(), out_ext: str = ".png") -> dict[str, Path]:
    """Output paths of one frame of a folder run: ``BASE.depth`` + ``out_ext`` plus ``BASE`` + the suffix of
    :data:`SAVE_SUFFIXES` for each kind in ``save`` (kinds, or one comma-separated string as --save takes).

    >>> sorted(frame_outputs(Path("out/frame-000000"), ["panel", "json"]).items())  # doctest: +NORMALIZE_WHITESPACE
    [('depth', PosixPath('out/frame-000000.depth.png')), ('json', PosixPath('out/frame-000000.json')),
     ('panel', PosixPath('out/frame-000000.panel.png'))]
    """
    base = Path(base)
    if isinstance(save, str):  # "panel,json", as --save takes it
        save = [k.strip() for k in save.split(",") if k.strip()]
    bad = [k for k in save if k not in SAVE_SUFFIXES]
    if bad:
        raise InputError(f"unknown output(s) {bad} for a folder run (--save); choose from "
                         f"{', '.join(SAVE_SUFFIXES)}")
    out = {"depth": base.with_name(base.name + ".depth" + out_ext)}
    out.update({k: base.with_name(base.name + SAVE_SUFFIXES[k]) for k in save})
    return out


def check_outputs(paths: Mapping[str, str | Path], *, inputs=(), labels: Mapping[str, str] | None = None) -> None:
    """Check output paths before anything is computed: known kinds with a suffix of theirs, writable folders,
    no two outputs on one path, no output on an input. ``labels`` names each kind in the messages (e.g. the
    command's flag, ``{"depth": "-o"}``; default the kind). InputError otherwise."""
    _check_kinds(paths)
    ins = {Path(p).resolve() for p in inputs}
    for p in paths.values():
        if Path(p).resolve() in ins:
            raise InputError(f"output {p} is also an input: refusing to overwrite an input")
    seen: dict[Path, str] = {}
    for kind, p in paths.items():
        name, resolved = (labels or {}).get(kind, kind), Path(p).resolve()
        if resolved in seen:
            raise InputError(f"{seen[resolved]} and {name} are one path ({p}): give each output its own")
        seen[resolved] = name
    for kind, path in paths.items():
        check_output_path(path, suffixes=WRITERS[kind].suffixes, what=(labels or {}).get(kind, kind))
        if kind == "depth" and Path(path).suffix.lower() == ".exr":
            from .io.depth import check_exr_writer

            check_exr_writer()  # before the frame is completed, not after


def _check_write_inputs(result, color, raw, depth_scale) -> tuple[np.ndarray, np.ndarray]:
    """write_outputs' arguments checked before anything is written: InputError naming the one that is wrong."""
    from ._checks import as_array, float_color_error

    depth = getattr(result, "depth", None)
    if not (hasattr(result, "method") and depth is not None and np.ndim(depth) == 2):  # (core's Completion)
        raise InputError(f"result must be one frame's depthfill.Completion, got {type(result).__name__} (a batch's "
                         "frames are in its .frames)")
    c = as_array(color)
    if c.ndim != 3 or c.shape[2] != 3:
        raise InputError(f"color must be the frame's (H, W, 3) uint8 RGB image, got shape {c.shape}")
    if c.dtype != np.uint8:
        raise float_color_error(c.dtype)
    if raw is None:
        raise InputError("raw must be the frame's (H, W) raw depth in metres (0 = missing), got None")
    r = as_array(raw)
    if r.ndim != 2 or not np.issubdtype(r.dtype, np.floating):
        raise InputError(f"raw must be the frame's (H, W) float raw depth in metres (0 = missing), got shape "
                         f"{r.shape} {r.dtype}")
    H, W = result.depth.shape
    for name, (h, w) in (("color", c.shape[:2]), ("raw", r.shape)):
        if not same_aspect((w, h), (W, H)):
            raise InputError(f"{name} is {w}x{h} but the completed depth {W}x{H}: another aspect ratio (it would be "
                             "stretched); give the frame's own inputs")
    if depth_scale is not None:
        check_number(depth_scale, "depth_scale (units per metre of the written depth)", low=0, low_open=True)
    return c, r


def write_outputs(result, paths: Mapping[str, str | Path], *, color: np.ndarray, raw: np.ndarray,
                  depth_scale: float | None = None, ply_min_confidence: float = 0.0) -> None:
    """Write a completion's outputs: all of the asked-for files, or none.

    Args:
        result: the frame's :class:`depthfill.Completion`.
        paths: {kind: path} with kinds from :data:`WRITERS`: "depth" (the completed depth, in the format of the
            suffix), "normals" (16-bit normal PNG, the paper's OpenGL-frame encoding), "boundaries"
            (probabilities as 16-bit PNG, 65535 = 1), "weight" (occlusion weight PNG, 1000 x W), "confidence"
            (16-bit PNG, 65535 = 1), "panel" (picture: color | raw | completed | normals | confidence), "ply"
            (binary point cloud with colour, normals, confidence), "json" (the record: timings, solver, hole
            fraction).
        color: (H, W, 3) uint8 RGB, the frame's input color (resampled to the output size where it differs).
        raw: (H, W) float32 metres, 0 = missing: the frame's raw depth (its hole fraction goes to the record).
        depth_scale: units per metre of an integer depth file (PNG/TIFF/PGM); None = 1000; float formats hold
            metres.
        ply_min_confidence: drop PLY points whose confidence is below it (0 = keep every point).

    Raises:
        InputError, before anything is written, for an unknown kind or an output the method does not produce
        (normals of a baseline, ...); and for a write that fails. Every file is first written under a temporary
        name beside its path (:func:`depthfill.io.atomic.temporary_path`), in the order of ``paths``, then all are
        renamed into place: when a write fails, the temporaries go and the files already at those paths (an
        earlier run's) are left as they were; when a rename fails (rare: the folder changed meanwhile), the files
        of this set renamed already are removed, so the frame is incomplete (an earlier run's files of the kinds
        not yet renamed stay) and a folder run's resume does it again.
    """
    _check_kinds(paths)
    check_number(ply_min_confidence, "ply_min_confidence", low=0, high=1, allow_none=True)  # > 1 drops every point
    color, raw = _check_write_inputs(result, color, raw, depth_scale)
    for kind in paths:
        field = WRITERS[kind].needs
        if field is not None and getattr(result, field, None) is None:
            raise InputError(f"{kind} output: method {result.method!r} {_MISSING[field]}")
    frame = _Frame(result, color, raw, depth_scale, float(ply_min_confidence or 0.0))
    staged: list[tuple[Path, Path]] = []  # (temporary, final)
    try:
        for kind, path in paths.items():
            path = Path(path)
            make_parent(path)
            stage = temporary_path(path)
            staged.append((stage, path))
            try:
                WRITERS[kind].write(stage, frame)
            except InputError as exc:  # its message names the file the user asked for, not the temporary
                raise InputError(str(exc).replace(str(stage), str(path))) from None
        for i, (stage, path) in enumerate(staged):
            try:
                os.replace(stage, path)
            except OSError as exc:
                for done_path in (final for _, final in staged[:i]):  # no partial set of this frame
                    done_path.unlink(missing_ok=True)
                raise InputError(f"cannot write {path}: {why_not_written(exc)}") from None
    except BaseException:
        for stage, _ in staged:  # the temporaries of this call; files already in place are kept
            stage.unlink(missing_ok=True)
        raise
