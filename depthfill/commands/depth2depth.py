r"""`depthfill depth2depth`: a drop-in for the original release's solver binary, with its file formats.

    depthfill depth2depth IN.png OUT.png -xres W -yres H -fx FX -fy FY -cx CX -cy CY \
        -inertia_weight 1000 -smoothness_weight 0.001 -tangent_weight 1 \
        -input_normals N.h5 -input_tangent_weight W.png

Like the original: depth PNGs hold 4000 x metres; the input depth is resampled to -xres/-yres with its
nearest-neighbour rule, the tangent-weight image (1000 x W) bilinearly (corner-aligned, R2Grid::Resample);
the HDF5 normals must match the solve's resolution (the -input_nx/-input_ny/-input_nz PNGs are resampled nearest,
as the depth);
rows are read bottom-up, so its -cy is OpenCV's H - 1 - cy; the output is clamped to [0, 65535] and
truncated. Unlike the original it exits with status 0 on success (the original always exits 255), and
-inertia_weight defaults to 1000 (the original's 0 pins one random pixel instead of the raw depth); a
tangent-weight PNG value above 1000 is read as 1 (the original takes value / 1000 unclipped); -cx 0 / -cy 0
are taken as given (the original, as far as its outputs tell, reads 0 as unset: W / 2, H / 2; leave the flag
out for that).
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from .._checks import input_file
from ..errors import InputError

EXAMPLES = """examples:
  # the original's reference frame (bundled with the package): its inputs, the solver record as JSON
  R=$(python -c "from depthfill.samples import SAMPLES; print(SAMPLES / 'd2d-reference')")
  depthfill depth2depth $R/input-depth.png out/d2d.png -xres 256 -yres 144 -fx 185 -fy 185 -cx 128 -cy 72 \\
      -inertia_weight 1000 -smoothness_weight 0.001 -tangent_weight 1 \\
      -input_normals $R/normals.h5 -input_tangent_weight $R/occlusion-weight.png -v
  # the Smooth baseline (no normals): only the data and smoothness terms
  depthfill depth2depth $R/input-depth.png out/d2d-smooth.png
"""


def d2d_nearest_resample(image: np.ndarray, width: int, height: int) -> np.ndarray:
    """depth2depth's ResampleImage: source index int(i * scale + 0.5), clamped (rows bottom-up)."""
    H, W = image.shape
    if (W, H) == (width, height):
        return image
    ix = np.minimum((np.arange(width) * (W / width) + 0.5).astype(int), W - 1)
    # rows are indexed bottom-up in the original: j counts from the bottom row
    j = np.arange(height)
    iy_up = np.minimum((j * (H / height) + 0.5).astype(int), H - 1)
    rows = (H - 1 - iy_up)[::-1]
    return image[rows][:, ix]


def d2d_bilinear_resample(image: np.ndarray, width: int, height: int) -> np.ndarray:
    """R2Grid::Resample: bilinear on corner-aligned grids, new sample i at old coordinate i (W - 1) / (width - 1)
    (the last one exactly W - 1), and likewise for rows (symmetric, so the original's bottom-up rows change
    nothing). An image of the solve's size is returned as it is."""
    H, W = image.shape
    if (W, H) == (width, height):
        return image

    def axis(n_old: int, n_new: int):
        x = np.arange(n_new, dtype=np.float64) * ((n_old - 1) / (n_new - 1) if n_new > 1 else 0.0)
        x[-1] = n_old - 1
        i1 = np.minimum(x.astype(int), n_old - 1)
        i2 = np.minimum(i1 + 1, n_old - 1)
        return i1, i2, x - i1

    y1, y2, dy = axis(H, height)
    x1, x2, dx = axis(W, width)
    img = np.asarray(image, np.float64)
    rows = img[y1] * (1.0 - dy)[:, None] + img[y2] * dy[:, None]
    return (rows[:, x1] * (1.0 - dx) + rows[:, x2] * dx).astype(np.float32)


def _d2d_png_normals(paths, width: int, height: int) -> np.ndarray:
    """The original's -input_nx / -input_ny / -input_nz: three 16-bit PNGs holding (value - 32768) / 32768 of each
    component in its own camera frame (x right, y up, z towards the camera), each resampled to the solve's size
    by its nearest-neighbour rule; returned as (H, W, 3) OpenCV-frame normals (x, -y, -z)."""
    from ..io.depth import read_raw_uint16

    comps = []
    for flag, path in zip(("-input_nx", "-input_ny", "-input_nz"), paths):
        v = read_raw_uint16(input_file(path))
        if v.dtype.itemsize == 1:
            raise InputError(f"{flag} {path}: 8-bit image; the original's normal PNGs are 16-bit")
        comps.append(d2d_nearest_resample((v.astype(np.float64) - 32768.0) / 32768.0, width, height))
    nx, ny, nz = comps
    return np.stack([nx, -ny, -nz], axis=-1).astype(np.float32)


def _d2d_derivatives(path: str, width: int, height: int) -> np.ndarray:
    """The original's 8-channel -input_derivatives HDF5 in depthfill's OFFSETS8 convention (H, W, 8)."""
    import h5py

    from ..solve import OFFSETS8

    input_file(path)
    try:
        with h5py.File(path, "r") as f:
            if "result" not in f:
                raise InputError(f"{path}: no dataset 'result' (has {list(f.keys())})")
            data = np.asarray(f["result"], dtype=np.float64)
    except InputError:
        raise
    except Exception as exc:
        raise InputError(f"{path}: unreadable HDF5 ({exc})") from None
    if data.shape != (8, height, width):
        raise InputError(f"{path}: derivatives must be (8, {height}, {width}), got {data.shape}")
    # depth2depth's direction i has (sx, sy) with y up; in image rows that is (dv, du) = (-sy, sx).
    d2d_dirs = [(-1, 1), (0, 1), (1, 1), (-1, 0), (1, 0), (-1, -1), (0, -1), (1, -1)]
    out = np.full((height, width, 8), np.nan)
    for i, (sx, sy) in enumerate(d2d_dirs):
        k = OFFSETS8.index((-sy, sx))
        g = data[i].copy()
        g[(g < -20) | (g > 20)] = np.nan
        g[:, -1] = np.nan  # the original's loop stops one column short
        out[..., k] = g
    return out


# the original's flags that change nothing in its default (CSparse) solve, and those depthfill does not implement
NO_OP_FLAGS = {"csparse": "the original's default solver, which depthfill's solvers match",
               "debug": "the original writes debug .pfm files into the working folder; depthfill writes none",
               "minimum_depth": "the original's depth bounds apply to its Ceres path only",
               "maximum_depth": "the original's depth bounds apply to its Ceres path only",
               "true_depth": "the original reads it only for its debug output",
               "output_plot": "the original's plot (which makes it exit with 255) is not drawn"}
QUIET_NO_OP_FLAGS = ("csparse", "minimum_depth", "maximum_depth", "true_depth")  # the original's run does no more
UNSUPPORTED_FLAGS = {
    "ceres": "a non-linear solve with depth bounds", "splm": "a non-linear solve",
    "normalize_tangent_vectors": "normalised tangents make the energy non-linear",
    "gravity": "the gravity direction of terms depthfill does not have",
    "input_du": "single derivative PNGs (use -input_duv / -input_derivatives, the HDF5 of the DD representation)",
    "input_dv": "single derivative PNGs (use -input_duv / -input_derivatives, the HDF5 of the DD representation)",
    "input_inertia_depth": "a second data-term depth", "input_inertia_weight": "a per-pixel data weight",
    "input_xsmoothness_weight": "per-pixel smoothness weights", "input_ysmoothness_weight": "per-pixel smoothness "
    "weights", "input_normal_weight": "the normal term", "input_derivative_weight": "a per-pixel derivative weight",
    "input_range_weight": "the range term"}
NONZERO_UNSUPPORTED = {"normal_weight": "the normal term (off at the original's default 0)",
                       "range_weight": "the non-linear range term (off at the original's default 0)"}


def _check_original_flags(args) -> list[str]:
    """InputError for a flag of the original that depthfill does not implement; the notes to print for those
    that change nothing here."""
    for flag, why in UNSUPPORTED_FLAGS.items():
        if getattr(args, flag, None) not in (None, False):
            raise InputError(f"-{flag} is a flag of the original depth2depth that depthfill does not implement "
                             f"({why}); leave it out")
    for flag, why in NONZERO_UNSUPPORTED.items():
        value = getattr(args, flag, None)
        if value not in (None, 0, 0.0):
            raise InputError(f"-{flag} {value:g}: depthfill does not implement {why}; leave it out or pass 0")
    return [f"-{flag} changes nothing here: {why}" for flag, why in NO_OP_FLAGS.items()
            if flag not in QUIET_NO_OP_FLAGS and getattr(args, flag, None) not in (None, False)]


def run(args) -> int:
    import sys

    from ..io import read_depth, read_normals_h5, read_occlusion_weight, write_depth
    from ..io.depth import depth_scale_warning
    from ..samples import quantize_like_depth2depth
    from ..solve import solve_depth
    from ..types import Intrinsics

    t0 = time.perf_counter()
    notes = _check_original_flags(args)
    png_normals = [args.input_nx, args.input_ny, args.input_nz]
    if any(png_normals) and not all(png_normals):
        raise InputError("-input_nx, -input_ny and -input_nz go together (one 16-bit PNG per component)")
    if all(png_normals) and args.input_normals:
        raise InputError("normals twice: -input_normals (HDF5) or -input_nx/-input_ny/-input_nz (PNGs), not both")
    out_path = Path(args.output)
    in_paths = [Path(p) for p in (args.input, args.input_normals, args.input_tangent_weight,
                                  args.input_derivatives, *png_normals) if p]
    if any(out_path.resolve() == p.resolve() for p in in_paths):
        raise InputError(f"output {out_path} is also an input; refusing to overwrite an input")
    if out_path.suffix.lower() != ".png":
        raise InputError(f"output must be a .png (depth x {args.png_depth_scale:g}), got {out_path.name}")
    from .._checks import check_fits_in_memory, check_number
    from ..io.atomic import check_output_path

    check_output_path(out_path, suffixes=(".png",), what="output")
    check_number(args.png_depth_scale, "-png_depth_scale", low=0, low_open=True)
    for flag in ("xres", "yres"):
        if getattr(args, flag) < 0:
            raise InputError(f"-{flag} must be > 0 (0 = the input's), got {getattr(args, flag)}")
    if not (np.isfinite(args.inertia_weight) and args.inertia_weight > 0):
        raise InputError(f"-inertia_weight must be > 0, got {args.inertia_weight:g} (the original binary's 0 pins one "
                         "random pixel instead of the raw depth; depthfill's default is 1000, the paper's lambda_D)")
    if args.xres and args.yres:
        check_fits_in_memory(args.xres, args.yres, what="the -xres/-yres solve")
    raw = read_depth(args.input, scale=args.png_depth_scale)
    from ..io.depth import read_raw_uint16

    if Path(args.input).suffix.lower() == ".png":
        stored = read_raw_uint16(args.input)
        if np.any(stored == 65535):
            notes.append(f"{int((stored == 65535).sum())} input pixels hold 65535, read as missing (the sensors' "
                         "invalid marker; the original reads them as 16.38 m at 4000 per metre)")
    hint = depth_scale_warning(raw, scale=args.png_depth_scale, path=args.input, flag="-png_depth_scale")
    if hint:
        notes.append(hint)
    W = args.xres or raw.shape[1]
    H = args.yres or raw.shape[0]
    check_fits_in_memory(W, H, what="the -xres/-yres solve")
    raw = d2d_nearest_resample(raw, W, H)
    if args.fx is None or args.fy is None:
        if args.input_normals or all(png_normals):
            raise InputError("-fx and -fy are required with normals (-input_normals, -input_nx/ny/nz)")
    # an unset focal length is 1 (it only matters with normals); a given one must be a positive number
    fx = 1.0 if args.fx is None else args.fx
    fy = 1.0 if args.fy is None else args.fy
    for flag, v in (("-fx", fx), ("-fy", fy)):
        if not (np.isfinite(v) and v > 0):
            raise InputError(f"{flag} must be a positive focal length in pixels, got {v:g}")
    cx = 0.5 * W if args.cx is None else args.cx
    cy_up = 0.5 * H if args.cy is None else args.cy
    for flag, v, size in (("-cx", cx, W), ("-cy", cy_up, H)):
        if not (np.isfinite(v) and -0.5 <= v <= size - 0.5):
            raise InputError(f"{flag} {v:g} lies outside the {W}x{H} solve image (0 to {size - 1}): wrong "
                             "intrinsics, or intrinsics of another resolution")
    K = Intrinsics(fx, fy, cx, H - 1 - cy_up, W, H)
    normals = weight = dd = None
    if args.input_normals:
        normals = read_normals_h5(args.input_normals)
        if normals.shape[:2] != (H, W):
            raise InputError(f"{args.input_normals}: normals are {normals.shape[1]}x{normals.shape[0]} but the "
                             f"solve runs at {W}x{H} (-xres/-yres): normals must match the resolution exactly")
    if all(png_normals):
        normals = _d2d_png_normals(png_normals, W, H)
    if args.input_tangent_weight:
        weight = np.clip(d2d_bilinear_resample(read_occlusion_weight(args.input_tangent_weight), W, H), 0, 1)
    if args.input_derivatives:
        dd = _d2d_derivatives(args.input_derivatives, W, H)
    depth, info = solve_depth(raw, normals, weight, K, data_weight=args.inertia_weight,
                              smoothness_weight=args.smoothness_weight, tangent_weight=args.tangent_weight,
                              derivative_weight=args.derivative_weight, depth_derivatives=dd,
                              backend=args.solver)
    # the original truncates depth * scale to an integer after clamping to [0, 65535]
    stored = quantize_like_depth2depth(depth, args.png_depth_scale)
    write_depth(out_path, stored, scale=args.png_depth_scale, clip=True)
    saturated = float(np.mean(depth * args.png_depth_scale >= 65535))
    if saturated > 0.5:
        notes.append(f"{100 * saturated:.0f}% of the output is at the PNG's ceiling "
                     f"({65535 / args.png_depth_scale:g} m at -png_depth_scale {args.png_depth_scale:g}): "
                     "input depth in other units?")
    for note in notes:
        print(f"depthfill depth2depth: note: {note}", file=sys.stderr)
    if args.v:
        record = info.to_dict()
        record["wall_s"] = time.perf_counter() - t0
        print(json.dumps(record, indent=2))
    return 0


def register(sub) -> None:
    p = sub.add_parser("depth2depth", help="drop-in for the original depth2depth solver binary",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter,
                       prefix_chars="-", epilog=EXAMPLES)
    p.add_argument("input", help="raw depth PNG (uint16, 4000 x metres, 0 = missing)")
    p.add_argument("output", help="completed depth PNG (same encoding)")
    for name in ("xres", "yres"):
        p.add_argument(f"-{name}", type=int, default=0, help="solve resolution (default: the input's)")
    helps = {"fx": "focal length in pixels (required with -input_normals)",
             "fy": "focal length in pixels (required with -input_normals)",
             "cx": "principal point, pixels from the left column (default W / 2, as the original)",
             "cy": "principal point, pixels from the BOTTOM row: depth2depth's convention, OpenCV's H - 1 - cy "
                   "(default H / 2, as the original)"}
    for name in ("fx", "fy", "cx", "cy"):
        p.add_argument(f"-{name}", type=float, default=None, help=helps[name])
    p.add_argument("-inertia_weight", type=float, default=1000.0, help="data weight lambda_D (default 1000)")
    p.add_argument("-smoothness_weight", type=float, default=0.001, help="lambda_S (default 0.001)")
    p.add_argument("-tangent_weight", type=float, default=1.0, help="lambda_N (default 1)")
    p.add_argument("-derivative_weight", "-duv_weight", dest="derivative_weight", type=float, default=1.0,
                   help="depth-derivative weight (default 1; -duv_weight is the original's name)")
    p.add_argument("-input_normals", help="normals HDF5 (dataset 'result', (3, H, W), network channel order)")
    p.add_argument("-input_tangent_weight", help="occlusion weight PNG (uint16, 1000 x W)")
    for c in ("x", "y", "z"):
        p.add_argument(f"-input_n{c}", help=f"normals' {c} component as the original's 16-bit PNG ((value - 32768) "
                                            "/ 32768, its frame: x right, y up, z towards the camera); all three "
                                            "together, in place of -input_normals")
    p.add_argument("-input_derivatives", "-input_duv", dest="input_derivatives",
                   help="8-channel depth-derivative HDF5 (the DD representation)")
    p.add_argument("-png_depth_scale", type=float, default=4000.0, help="PNG units per metre (default 4000)")
    p.add_argument("-solver", default="auto", choices=("auto", "schur", "cholmod", "superlu", "spsolve"),
                   help="linear solver (default auto; see depthfill.solve.backends)")
    p.add_argument("-v", action="store_true", help="print the solver record as JSON")
    original = p.add_argument_group("the original's other flags", "accepted and without effect here: "
                                    + ", ".join(f"-{f}" for f in NO_OP_FLAGS) + "; refused with the reason: "
                                    + ", ".join(f"-{f}" for f in UNSUPPORTED_FLAGS) + ", and "
                                    + " / ".join(f"-{f}" for f in NONZERO_UNSUPPORTED) + " other than 0")
    for flag in ("csparse", "debug", "ceres", "splm", "normalize_tangent_vectors"):
        original.add_argument(f"-{flag}", action="store_true", help=argparse.SUPPRESS)
    for flag in ("minimum_depth", "maximum_depth", "normal_weight", "range_weight"):
        original.add_argument(f"-{flag}", type=float, default=None, help=argparse.SUPPRESS)
    for flag in ("true_depth", "output_plot", "input_du", "input_dv", "input_inertia_depth", "input_inertia_weight",
                 "input_xsmoothness_weight", "input_ysmoothness_weight", "input_normal_weight",
                 "input_derivative_weight", "input_range_weight"):
        original.add_argument(f"-{flag}", default=None, help=argparse.SUPPRESS)
    original.add_argument("-gravity", nargs=3, type=float, default=None, help=argparse.SUPPRESS)
    p.set_defaults(func=run)
