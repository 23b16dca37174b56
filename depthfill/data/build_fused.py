"""Build a dataset from a real posed RGB-D sequence, the paper's way: fuse all depth frames (TSDF, 4 m),
extract a mesh, render it back into every view for completed depth D*, normals and boundary labels."""
from __future__ import annotations

import dataclasses
import json
import time
from pathlib import Path

import numpy as np

from .._checks import check_number
from ..errors import InputError
from ..geometry import (crop_with_intrinsics, depth_jump_mask, resize_with_intrinsics, same_aspect, scale_intrinsics,
                        shift_intrinsics)
from ..geometry.register import register_depth
from .format import intrinsics_to_dict, make_mask, write_manifest, write_sample
from .sequences import Frame, Sequence


def parse_frame_ranges(text: str | None, n: int) -> list[int]:
    """Frame indices from "0-499", "0-99,200-299", "0:600:2" (python slice: A:B[:S], B exclusive) or "all"
    (None too); checked against n. Indices are positions in the sequence's frame list (0 = its first frame), not
    the numbers in its file names. An empty range, a reversed one or one reaching past the last frame is an
    InputError."""
    if text is None or text.strip() == "all":
        return list(range(n))
    if not text.strip():
        raise InputError("empty frame range: give e.g. 0-99, 0:600:2 or all")
    out: list[int] = []
    for part in text.split(","):
        part = part.strip()
        try:
            if ":" in part:
                bounds = [int(x) if x else None for x in part.split(":")]
                if len(bounds) > 3 or (len(bounds) == 3 and bounds[2] is not None and bounds[2] <= 0):
                    raise ValueError("its step must be a positive integer")
                for bound in bounds[:2]:
                    if bound is not None and not 0 <= bound <= n:
                        raise IndexError(bound)
                got = list(range(n)[slice(*bounds)])
                if not got:
                    raise ValueError("it selects no frame")
                out.extend(got)
            elif "-" in part:
                a, b = (int(x) for x in part.split("-"))
                if b < a:
                    raise ValueError(f"{b} < {a}: write it {b}-{a}")
                out.extend(range(a, b + 1))
            else:
                out.append(int(part))
        except IndexError as exc:
            raise InputError(f"frame range {part!r} reaches past the sequence's {n} frames (0-{n - 1}; "
                             f"{exc.args[0]})") from None
        except ValueError as exc:
            why = str(exc) if str(exc) and not str(exc).startswith("invalid literal") else \
                "expected A-B, A:B[:S] or an integer"
            raise InputError(f"frame range {part!r}: {why}") from None
    bad = [i for i in out if not 0 <= i < n]
    if bad:
        raise InputError(f"frame {bad[0]} is out of range: the sequence has {n} frames (0-{n - 1})")
    return sorted(set(out))


def _near_depth_edges(depth: np.ndarray, *, rel_jump: float = 0.05, radius: int = 2) -> np.ndarray:
    """Valid pixels within ``radius`` px of a jump of more than ``rel_jump`` (relative) between neighbours."""
    import cv2

    k = 2 * radius + 1
    e = depth_jump_mask(depth, rel_jump=rel_jump).astype(np.uint8)
    return (cv2.dilate(e, np.ones((k, k), np.uint8)) > 0) & (depth > 0)


def render_offset_to_raw(rendered: np.ndarray, raw: np.ndarray, *, max_shift: float = 3.0, step: float = 0.5,
                         tolerance: float = 0.03) -> tuple[float, float, float, float]:
    """The image shift (dx, dy) that best lines a rendered depth up with the raw depth of the same view.

    Args:
        rendered: (H, W) float32 metres, 0 = no surface (the mesh rendered with the frame's pose).
        raw: (H, W) float32 metres, 0 = missing (the sensor's depth in the same camera).
        max_shift, step: the shifts tried, pixels: every (dx, dy) on the grid -max_shift..max_shift.
        tolerance: relative depth difference under which a pixel agrees.

    Returns:
        (dx, dy, agree_before, agree_after): the shift, in pixels (+x right, +y down), that maximises the
        fraction of raw pixels near raw depth edges where the shifted render (bilinear, so that a half-pixel
        misfit mixes the two sides of an edge and disagrees) agrees, and that fraction
        before and after. Where the raw depth has no edges, (0, 0, nan, nan). Rendering with
        ``shift_intrinsics(K, dx, dy)`` gives the shifted render (a small camera rotation: it corrects
        pose errors of the frame, which show most at occluding contours).
    """
    import cv2

    rendered = np.asarray(rendered, np.float32)
    raw = np.asarray(raw, np.float32)
    near = _near_depth_edges(raw)
    if near.sum() < 50:
        return 0.0, 0.0, float("nan"), float("nan")
    H, W = raw.shape
    ref = raw[near]

    def agree(dx, dy):
        d = rendered if dx == 0 and dy == 0 else cv2.warpAffine(
            rendered, np.float32([[1, 0, dx], [0, 1, dy]]), (W, H), flags=cv2.INTER_LINEAR)
        v = d[near]
        return float(((v > 0) & (np.abs(v - ref) < tolerance * ref)).mean())

    grid = np.arange(-max_shift, max_shift + 1e-9, step)
    before = agree(0.0, 0.0)
    best = (before, 0.0, 0.0)
    for dy in grid:
        for dx in grid:
            if dx == 0 and dy == 0:
                continue   # scored above
            a = agree(float(dx), float(dy))
            if a > best[0] + 1e-12 or (a == best[0] and abs(dx) + abs(dy) < abs(best[1]) + abs(best[2])):
                best = (a, float(dx), float(dy))
    return best[1], best[2], before, best[0]


def build_fused_dataset(sequence: Sequence, out_dir, *, size: tuple[int, int] = (320, 240), voxel_size: float = 0.01,
                        depth_max: float = 4.0, frames: list[int] | None = None, val_frames: list[int] | None = None,
                        fuse_frames: list[int] | None = None, min_frames: int = 2, progress: bool = True,
                        save_mesh: bool = True, rig=None, crop: tuple[int, int, int, int] | None = None,
                        trunc_voxels: float = 8.0,
                        align_render: bool = False, depth_scale: float | None = None) -> dict:
    """Fuse a sequence and write the rendered dataset.

    Args:
        sequence: from :func:`depthfill.data.sequences.read_sequence`.
        out_dir: output dataset folder (created).
        size: (width, height) of the output images, pixels.
        voxel_size: TSDF voxel edge, metres.
        trunc_voxels: TSDF truncation distance in voxels (default 8: 8 cm at 1 cm voxels). A smaller band
            bleeds less past occluding contours (the silhouettes of near objects), a larger one fills more.
        depth_scale: units per metre of the sequence's depth files, in place of its layout's (None: the
            layout's, ``sequence.depth_scale``).
        align_render: per frame, shift the render (a small camera rotation, :func:`render_offset_to_raw`)
            so that its occluding contours line up with the frame's raw depth before writing D*, normals and
            boundaries; corrects per-frame pose errors of the sequence. The shifts go to the manifest.
        depth_max: raw depth beyond this is not fused, metres (the paper: 4 m).
        frames: indices of the frames to write (default all).
        val_frames: indices that go to the "val" split (the others to "train").
        fuse_frames: indices fused into the mesh (default: ``frames``).
        min_frames: keep only surface seen in at least this many frames (2 drops single-frame outliers).
        save_mesh: also write ``mesh.ply``.
        rig: a :class:`depthfill.geometry.register.Rig` (or preset name / JSON path) for sequences whose color
            and depth images are not registered (7-Scenes: ``"7scenes"``). Fusion uses the depth camera; the
            views are then rendered from the *color* camera (its intrinsics and pose), and the raw depth is
            registered into the color camera (:func:`register_depth`), so that every output image is
            pixel-aligned with the color image. Default: the sequence is taken as registered.
        crop: (left, top, width, height) box of the (color) camera's native image kept before resizing to
            ``size``, pixels; None = the whole image. The rig's common view (the part the depth camera sees):
            :func:`depthfill.geometry.register.common_view_crop`.

    Returns:
        the stats dict also stored in the manifest: fill fraction of raw-missing pixels, median |D* - raw|
        on observed pixels (metres), mesh size, times (seconds).
    """
    from ..render.fusion import write_mesh_ply
    from ..render.raycast import MeshRaycaster

    if depth_scale is not None:
        check_number(depth_scale, "depth_scale (units per metre, --depth-scale)", low=0, low_open=True)
        sequence = dataclasses.replace(sequence, depth_scale=float(depth_scale))
    n = len(sequence)
    frames = list(range(n)) if frames is None else list(frames)
    if val_frames and set(frames) <= set(val_frames):
        from ..errors import warn_input

        warn_input(f"{sequence.root}: every frame written is a val frame: the dataset's train split is empty")
    stray = sorted(set(val_frames or []) - set(frames))
    if stray:
        raise InputError(f"{sequence.root}: {len(stray)} val frame(s) are not among the frames written (first: "
                         f"{stray[0]}): they would be left out; include them in --frames")
    fuse_idx = frames if fuse_frames is None else list(fuse_frames)
    if len(fuse_idx) < min_frames:
        raise InputError(f"{sequence.root}: {len(fuse_idx)} frame(s) to fuse, but a surface is kept only where at "
                         f"least min_frames = {min_frames} frames saw it (--min-frames): give more frames, or "
                         "--min-frames 1")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    val = set(val_frames or [])
    W, H = int(size[0]), int(size[1])
    K0, rig, crop, K_native = _cameras(sequence, rig, crop)
    if not same_aspect((W, H), (K_native.width, K_native.height)):
        from ..errors import warn_input

        warn_input(f"--size {W}x{H} has another aspect ratio than the {K_native.width}x{K_native.height} images "
                   f"(after any --crop): every view is stretched (fx {K_native.fx * W / K_native.width:.1f}, fy "
                   f"{K_native.fy * H / K_native.height:.1f}); a --crop of the output's aspect ratio keeps it")
    K = scale_intrinsics(K_native, W, H)
    tq = _tqdm(progress)

    t0 = time.perf_counter()
    mesh, trunc_voxels, n_fused = _fuse(sequence, fuse_idx, K0, voxel_size=voxel_size, depth_max=depth_max,
                               trunc_voxels=trunc_voxels, min_frames=min_frames, tq=tq)
    t_fuse = time.perf_counter() - t0
    if save_mesh:
        write_mesh_ply(out / "mesh.ply", mesh)

    t1 = time.perf_counter()
    caster = MeshRaycaster(mesh.vertices, mesh.triangles, corner_normals=mesh.corner_normals())
    samples = []
    tally = _Tally()
    for i in tq(frames, desc="render", unit="view"):
        v = _render_view(caster, sequence, i, K, (W, H), K0=K0, rig=rig, crop=crop, align_render=align_render)
        write_sample(out, v.frame.name, color=v.color, raw=v.raw, depth=v.depth, normals=v.normals,
                     boundary=v.labels)
        tally.add(v)
        samples.append({"name": v.frame.name, "split": "val" if i in val else "train", "frame": i,
                        "source_depth": str(v.frame.depth_path), "pose": np.round(v.pose, 9).tolist(),
                        "hole_fraction": round(tally.hole_frac[-1], 5),
                        "unobserved_fraction": round(float((make_mask(v.raw, v.depth) == 2).mean()), 5),
                        **({"render_shift_px": list(v.shift)} if align_render else {})})
    t_render = time.perf_counter() - t1
    stats = {"frames_written": len(frames), "frames_fused": n_fused, **tally.fill_stats(),
             "mesh_vertices": int(len(mesh.vertices)), "mesh_triangles": int(len(mesh.triangles)),
             "fuse_seconds": round(t_fuse, 2), "render_seconds": round(t_render, 2),
             "total_seconds": round(time.perf_counter() - t0, 2)}
    if align_render:
        stats.update(tally.alignment_stats([smp["render_shift_px"] for smp in samples]))
    _warn_poor_agreement(sequence, stats)
    write_manifest(out, kind="fuse", intrinsics=K, samples=samples, seeds={},
                   source={"sequence": str(sequence.root), "layout": sequence.layout,
                           "native_intrinsics": intrinsics_to_dict(K0), "depth_scale": sequence.depth_scale,
                           "rig": rig.to_dict() if rig is not None else None},
                   stats=stats, extra={"voxel_size": voxel_size, "depth_max": depth_max, "size": [W, H],
                                       "crop": list(crop) if crop is not None else None,
                                       "trunc_voxels": trunc_voxels, "min_frames": min_frames,
                                       "align_render": bool(align_render)})
    from ..io.atomic import write_text

    write_text(out / "stats.json", json.dumps(stats, indent=1))
    return stats


#: A fused build whose rendered depth D* differs from the raw depth by more than this (median over the observed
#: pixels, metres) is warned: the real sequences here give 8-10 mm; a world-to-camera pose, another camera axis
#: convention, a mirrored pose or intrinsics of another size gave 38-350 mm (the build itself succeeds).
POOR_AGREEMENT_M = 0.025


def _warn_poor_agreement(sequence, stats: dict) -> None:
    from ..errors import warn_input

    med = stats.get("median_abs_dstar_minus_raw_m")
    if med is not None and med > POOR_AGREEMENT_M:
        warn_input(f"{sequence.root}: the rendered targets differ from the raw depth by {med * 1000:.0f} mm (median "
                   f"over the observed pixels; real sequences give about 10 mm) and fill "
                   f"{stats['fill_fraction_of_raw_missing']:.0%} of its holes: the dataset is likely wrong. Usual "
                   "causes: world-to-camera poses (camera-to-world are read), another camera axis convention "
                   "(OpenGL's y up, z back), intrinsics of another image size, another depth scale")


def _fuse(sequence: Sequence, indices: list[int], K0, *, voxel_size: float, depth_max: float, trunc_voxels: float,
          min_frames: int, tq):
    """(the TSDF mesh of the frames ``indices`` (depth camera ``K0``), the truncation it used (voxels), the frames
    fused: those without an observed depth pixel are left out, with a warning); InputError for an empty mesh."""
    from ..errors import warn_input
    from ..render.fusion import TSDFFusion

    fusion = TSDFFusion(voxel_size=voxel_size, depth_max=depth_max, trunc_voxels=trunc_voxels, block_count=40000)
    blank = []
    for i in tq(indices, desc="fuse", unit="frame"):
        depth = sequence.depth(i)
        if depth.shape != (K0.height, K0.width):
            raise InputError(f"{sequence.frames[i].depth_path}: depth is {depth.shape[1]}x{depth.shape[0]} but the "
                             f"sequence's camera is {K0.width}x{K0.height} (its first depth image): one size per "
                             "sequence")
        if not np.any((depth > 0) & (depth <= depth_max)):  # a sensor dropout, or all beyond depth_max: nothing
            blank.append(sequence.frames[i].depth_path.name)  # to fuse (the view is still rendered)
            continue
        fusion.integrate(depth, K0, sequence.frames[i].pose)
    if blank:
        warn_input(f"{len(blank)} depth frame(s) without any observed pixel within depth_max ({depth_max:g} m) were "
                   f"not fused (first: {blank[0]})")
    if fusion.n_frames == 0:
        raise InputError(f"{sequence.root}: no frame to fuse has an observed depth pixel")
    mesh = fusion.extract_mesh(min_frames=min_frames)
    if len(mesh.triangles) == 0:
        raise InputError(f"{sequence.root}: fusion produced an empty mesh: no surface was seen by {min_frames} "
                         "frames (check the poses and the depth scale)")
    return mesh, fusion.trunc_voxels, fusion.n_frames


@dataclasses.dataclass(frozen=True)
class _View:
    """One frame of the dataset, every image at the output size in the (color) camera: the frame's color and raw
    depth, and the mesh rendered with its pose (``depth`` D*, ``normals``, boundary ``labels``)."""

    frame: Frame
    pose: np.ndarray
    color: np.ndarray
    raw: np.ndarray
    depth: np.ndarray
    normals: np.ndarray
    labels: np.ndarray
    shift: tuple[float, float] = (0.0, 0.0)
    agreement: tuple[float, float] | None = None


def _render_view(caster, sequence: Sequence, i: int, K, size: tuple[int, int], *, K0, rig, crop,
                 align_render: bool) -> _View:
    """Frame ``i`` read (its depth registered into the color camera with a rig, both images cropped and resized
    to ``size`` with the camera ``K``) and the mesh rendered in its view (shifted to the raw depth's occluding
    contours with ``align_render``)."""
    from ..render.boundaries import boundary_labels

    fr = sequence.frames[i]
    raw_full = sequence.depth(i)
    pose = fr.pose
    if rig is not None:
        raw_full = register_depth(raw_full, rig)
        pose = rig.color_pose(fr.pose)
        Kc = rig.color
    else:
        Kc = K0
    color_full = sequence.color(i)
    Kc.check_image(color_full.shape, name=f"color of frame {i}")
    if crop is not None:
        raw_full, _ = crop_with_intrinsics(raw_full, Kc, crop)
        color_full, Kc = crop_with_intrinsics(color_full, Kc, crop)
    raw, _ = resize_with_intrinsics(raw_full, Kc, size, interpolation="nearest")
    color, _ = resize_with_intrinsics(color_full, Kc, size, interpolation="area")
    view = caster.render(K, pose)
    shift, agreement = (0.0, 0.0), None
    if align_render:
        dx, dy, a0, a1 = render_offset_to_raw(view.depth, raw)
        if dx or dy:
            view = caster.render(shift_intrinsics(K, dx, dy), pose)
        shift, agreement = (dx, dy), (a0, a1)
    return _View(frame=fr, pose=pose, color=color, raw=raw, depth=view.depth, normals=view.normals,
                 labels=boundary_labels(view.depth, view.normals, K), shift=shift, agreement=agreement)


class _Tally:
    """How well the renders fill and match the raw depth, view by view."""

    def __init__(self) -> None:
        self.n_missing = self.n_filled = 0
        self.abs_err: list[np.ndarray] = []
        self.hole_frac: list[float] = []
        self.agreement: list[tuple[float, float]] = []

    def add(self, v: _View) -> None:
        missing = v.raw == 0
        self.n_missing += int(missing.sum())
        self.n_filled += int((missing & (v.depth > 0)).sum())
        obs = (v.raw > 0) & (v.depth > 0)
        self.abs_err.append(np.abs(v.depth[obs] - v.raw[obs]).astype(np.float32))
        self.hole_frac.append(float(missing.mean()))
        if v.agreement is not None:
            self.agreement.append(v.agreement)

    def fill_stats(self) -> dict:
        """Mean raw-missing fraction, the fraction of it the render fills, |D* - raw| on observed pixels (m)."""
        err = np.concatenate(self.abs_err) if self.abs_err else np.zeros(0)
        return {"raw_missing_fraction_mean": float(np.mean(self.hole_frac)),
                "fill_fraction_of_raw_missing": self.n_filled / max(self.n_missing, 1),
                "median_abs_dstar_minus_raw_m": float(np.median(err)) if err.size else None,
                "mean_abs_dstar_minus_raw_m": float(np.mean(err)) if err.size else None,
                "p90_abs_dstar_minus_raw_m": float(np.percentile(err, 90)) if err.size else None}

    def alignment_stats(self, shifts: list) -> dict:
        """The render shifts (pixels) and the edge agreement before / after them (medians)."""
        sh = np.array(shifts, np.float64).reshape(-1, 2)
        ag = np.array(self.agreement, np.float64).reshape(-1, 2)
        return {"render_shift_px_median": np.median(sh, 0).tolist() if len(sh) else None,
                "render_shift_px_abs_max": float(np.abs(sh).max()) if len(sh) else None,
                "edge_agreement_before_after": np.nanmedian(ag, 0).tolist() if len(ag) else None}


def _check_camera(K0, depth0, sequence) -> None:
    """The sequence's depth camera, before any fusion: InputError for a principal point outside its image or a
    focal length below a tenth / above ten times the image width (normalized intrinsics, a 4x4 identity: hours of
    fusion into GBs of voxels), the warnings of complete() for the rest (intrinsics of a 2x smaller or larger
    image, depth in other units)."""
    from ..geometry import warn_unlikely_inputs

    W, H = K0.width, K0.height
    where = f"{sequence.root}: the depth camera {K0}"
    if not K0.principal_point_inside(W, H):
        raise InputError(f"{where} has its principal point outside the {W}x{H} image: wrong intrinsics, or those "
                         "of another resolution")
    if not (0.1 * W <= K0.fx <= 10 * W and 0.1 * W <= K0.fy <= 10 * W):
        raise InputError(f"{where} has focal lengths {K0.fx:g}, {K0.fy:g} px for a {W}-px-wide image (RGB-D "
                         "cameras: about 0.8-1.2 x the width): normalized intrinsics? give them in pixels")
    if depth0.shape == (H, W):
        warn_unlikely_inputs(depth0.astype(np.float32), K0)
    from ..errors import warn_input
    from ..io.depth import depth_scale_warning

    msg = depth_scale_warning(depth0, scale=sequence.depth_scale, path=sequence.frames[0].depth_path)
    if msg:
        warn_input(msg)


def _cameras(sequence, rig, crop):
    """(the sequence's depth camera K0 with its size, the loaded Rig or None, the crop box (left, top, width,
    height) in pixels or None, the camera of the kept native view: the color camera with a rig, cropped)."""
    K0 = sequence.intrinsics
    d0 = sequence.depth(0)
    if not (K0.width and K0.height):
        K0 = K0.with_size(d0.shape[1], d0.shape[0])
    _check_camera(K0, d0, sequence)
    if rig is not None:
        from ..geometry.register import load_rig

        rig = load_rig(rig)
        if (rig.depth.width, rig.depth.height) != (K0.width, K0.height) or not np.allclose(
                rig.depth.K, K0.K, atol=1e-6):
            raise InputError(f"rig {rig.name or '(unnamed)'!r}: its depth camera {rig.depth} is not the sequence's "
                             f"{K0}")
        if rig.has_distortion:
            raise InputError(f"rig {rig.name or '(unnamed)'!r} states lens distortion, which make-dataset fuse does "
                             "not model (its fusion and renders are pinhole): give a rig without distortion")
    K_native = rig.color if rig is not None else K0
    if crop is not None:
        if isinstance(crop, str) or np.shape(crop) != (4,):
            raise InputError(f"crop must be a (left, top, width, height) box in pixels, got {crop!r} (the rig's "
                             "common view: depthfill.geometry.register.common_view_crop(rig))")
        crop = tuple(int(c) for c in crop)
        _, K_native = crop_with_intrinsics(np.zeros((K_native.height, K_native.width), np.uint8), K_native, crop)
    return K0, rig, crop, K_native


def _tqdm(enabled: bool):
    if not enabled:
        return lambda it, **kw: it
    from tqdm import tqdm

    return lambda it, **kw: tqdm(it, **kw)
