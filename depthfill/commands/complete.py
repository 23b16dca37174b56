r"""`depthfill complete`: complete one RGB-D frame or every frame of a folder.

examples:
  # one frame (16-bit PNG in millimetres, Kinect v1 factory intrinsics), with a picture and a point cloud
  depthfill complete --color color.png --depth depth.png --camera kinect-v1 -o completed.png \
      --panel panel.png --ply cloud.ply
  # your own intrinsics (pixels of the depth image) and a TUM depth scale
  depthfill complete --color rgb.png --depth depth.png --intrinsics 525,525,319.5,239.5 --depth-scale 5000 -o out.png
  # every frame of a TUM / 7-Scenes / ScanNet / Redwood folder, 2 processes, normals and panels too
  depthfill complete --input SEQUENCE_DIR --out OUT_DIR --workers 2 --save normals,panel
  # a room the network never saw: first fit the network to the sequence's own raw depth (a few minutes)
  depthfill complete --input SEQUENCE_DIR --out OUT_DIR --adapt-sequence
  # the same on a Ray cluster (pip install 'depthfill[ray]'): 64 workers, resumable, frames retried
  depthfill complete --input SEQUENCE_DIR --out OUT_DIR --engine ray --address auto --workers 64
  # a SUN RGB-D frame (bit-rotated mm PNG) / an NYU Depth v2 raw frame (disparity PGM in the depth camera,
  # registered into the undistorted color camera by the bundled NYU rig)
  depthfill complete --color image.jpg --depth depth.png --depth-encoding sun-rgbd --intrinsics FX,FY,CX,CY -o out.png
  depthfill complete --color r.ppm --depth d.pgm --depth-encoding nyu-raw --rig nyu -o out.png
  depthfill complete --input NYU_SCENE_DIR --out OUT_DIR     # a raw NYU scene folder: nyu-raw + the nyu rig
  depthfill complete --input SUNRGBD/kv2 --out OUT_DIR      # SUN RGB-D frame folders, each with its own camera
  # on a GPU, or with 2 torch threads on an idle machine
  depthfill complete --color c.png --depth d.png --camera kinect-v1 -o out.png --device cuda
  depthfill complete --color c.png --depth d.png --camera kinect-v1 -o out.png --threads 2

The completed depth is written in the input's format and scale (mm for the sun-rgbd and nyu-raw encodings)
unless --out-scale says otherwise. A depth whose median is beyond what RGB-D sensors measure (10 m) is completed
with a warning that names the likely fix (--depth-scale, --depth-encoding). Nothing is written when anything
fails, and no input is ever overwritten.
"""
from __future__ import annotations

import argparse
import dataclasses
import os
import sys
from pathlib import Path

import numpy as np

from .._sampling import evenly_spaced
from .._threads import ENV as THREADS_ENV
from .._threads import resolve_threads
from ..errors import InputError
from ..frame_io import INVALID_DEPTH, check_outputs, frame_outputs, read_frame, write_outputs
from ..io.depth import ENCODINGS, depth_scale_warning
from ..types import ADAPT_STEPS, ADAPT_THRESHOLD_DEG, SEQUENCE_ADAPT_STEPS
from ._args import parse_size


def _parse_size(text: str | None):
    if not text:
        return None
    w, h = parse_size(text, option="--output-size", minimum=16, maximum=10 ** 6)
    from .._checks import check_fits_in_memory

    check_fits_in_memory(w, h, what=f"--output-size {text}")
    return w, h


def _depth_scale(arg: str, path: Path, default: float) -> float:
    """Units per metre of integer depth files (float files hold metres and ignore it): --depth-scale or the
    default."""
    if arg == "auto":
        return default
    try:
        v = float(arg)
    except ValueError:
        raise InputError(f"--depth-scale must be a number or 'auto', got {arg!r}") from None
    if not np.isfinite(v) or v <= 0:
        raise InputError(f"--depth-scale must be a finite positive number (units per metre), got {arg}")
    return v


def _out_scale(args, scale: float) -> float:
    """The written depth's units per metre: --out-scale, else the input's (``scale``), or mm where the input's
    encoding is not linear (the output is always linear)."""
    if args.out_scale is not None:
        return args.out_scale
    return scale if args.depth_encoding == "linear" else 1000.0


def _warn_rig(rig, pairs, scale: float, encoding: str, invalid: int | None = INVALID_DEPTH) -> None:
    """Print geometry.register.rig_alignment_warning's warning for frames as recorded (``pairs`` of color and
    depth paths; a rig that misaligns them: a registered sequence, another sensor's rig). Called once a run."""
    if rig is None:
        return
    from ..geometry.register import rig_alignment_warning

    frames = []
    for color_path, depth_path in pairs:
        if _same_size(color_path, depth_path):
            try:
                frames.append(read_frame(color_path, depth_path, depth_scale=scale, invalid_value=invalid,
                                         depth_encoding=encoding))
            except InputError:  # (said by the frame's own run)
                continue
    msg = rig_alignment_warning(rig, frames) if frames else None
    if msg:
        print(f"depthfill complete: warning: {msg}", file=sys.stderr)


def _same_size(color_path: Path, depth_path: Path) -> bool:
    """Whether the two images have one size (read from their headers)."""
    from PIL import Image

    try:
        with Image.open(color_path) as a, Image.open(depth_path) as b:
            return a.size == b.size
    except Exception:  # a format PIL does not read (EXR, NPY): not compared
        return False


def _warn_depth_scale(raw, scale: float, path: Path, encoding: str, depth_scale_arg: str = "auto") -> None:
    """Print depthfill.io.depth_scale_warning's warning (a depth no RGB-D sensor measures: a wrong
    --depth-scale or --depth-encoding, most likely) to stderr, and that a --depth-scale given for a float file
    only sets the output's units; the frame is completed all the same. Called for one frame a run (in folder
    mode the first stands for all)."""
    from ..io.depth import stores_integers

    integer = stores_integers(path)
    if depth_scale_arg != "auto" and not integer:
        print(f"depthfill complete: warning: --depth-scale applies to integer depth files; {Path(path).name} holds "
              f"float metres, read as they are (the {scale:g} sets only the written PNG's units, as --out-scale "
              "would)", file=sys.stderr)
    msg = depth_scale_warning(raw, scale=scale, path=path, encoding=encoding, integer=integer)
    if msg:
        print(f"depthfill complete: warning: {msg}", file=sys.stderr)  # the form of every CLI warning


def seven_scenes_camera(intrinsics) -> bool:
    """True when ``intrinsics`` (pixels, of the image size they state; unsized = 640x480) are 7-Scenes' own Kinect
    v1 (``CAMERA_PRESETS["kinect-v1"]`` fitted to that size by :func:`depthfill.geometry.fit_intrinsics`; focal
    lengths to 1%, the principal point to 1% of the image), the camera whose color and depth are not registered.
    Frames of other sensors in the 7-Scenes layout (e.g. TUM's, registered by their driver) carry their own
    ``camera-intrinsics.txt``."""
    from ..geometry import fit_intrinsics
    from ..io import CAMERA_PRESETS
    from ..types import as_intrinsics

    K = as_intrinsics(intrinsics)
    w, h = K.width or 640, K.height or 480
    try:
        ref = fit_intrinsics(CAMERA_PRESETS["kinect-v1"], w, h)
    except InputError:  # another aspect ratio: another camera
        return False
    return (abs(K.fx - ref.fx) <= 0.01 * ref.fx and abs(K.fy - ref.fy) <= 0.01 * ref.fy
            and abs(K.cx - ref.cx) <= 0.01 * w and abs(K.cy - ref.cy) <= 0.01 * h)


#: The most scene-adaptation steps a frame takes (--adapt): 1000 are ~70 s a frame on one bf16 core.
MAX_ADAPT_STEPS = 1000


def _check_flags(args) -> None:
    """Numeric flags, before anything is read or computed."""
    if args.out_scale is not None and not (np.isfinite(args.out_scale) and args.out_scale > 0):
        raise InputError(f"--out-scale must be a finite positive number (units per metre), got {args.out_scale}")
    for flag, value in (("--max-range", args.max_range), ("--anchor-depth", args.anchor_depth)):
        if value is not None and not (np.isfinite(value) and value > 0):
            raise InputError(f"{flag} must be a finite positive number of metres, got {value}")
    if args.limit < 0:
        raise InputError(f"--limit must be >= 0 (0 = all frames), got {args.limit}")
    if getattr(args, "retries", 3) < 0:  # (Ray reads -1 as: for ever)
        raise InputError(f"--retries must be >= 0 (times a frame is retried after its worker died), got {args.retries}")
    if args.workers is not None and args.workers < 1:
        raise InputError(f"--workers must be >= 1, got {args.workers}")
    if args.adapt_sequence < 0:
        raise InputError(f"--adapt-sequence must be >= 1 steps, got {args.adapt_sequence}")
    if args.adapt_sequence and not args.input:
        raise InputError("--adapt-sequence fits the network to a sequence: use it with --input DIR (--adapt adapts "
                         "a single frame)")
    if args.adapt_sequence and args.method != "ours":
        raise InputError(f"--adapt-sequence adapts the network of --method ours, not {args.method!r}")
    if not 0 <= args.adapt <= MAX_ADAPT_STEPS:
        raise InputError(f"--adapt takes 0 to {MAX_ADAPT_STEPS} steps a frame ({ADAPT_STEPS} by default, ~0.07 s a "
                         f"step), got "
                         f"{args.adapt}; to fit the network longer, fit it to the whole sequence (--adapt-sequence)")
    if not (np.isfinite(args.ply_min_confidence) and 0 <= args.ply_min_confidence <= 1):
        raise InputError("--ply-min-confidence must lie in [0, 1] (0 = keep every point), got "
                         f"{args.ply_min_confidence}")
    single = {"-o": args.output, "--normals": args.normals, "--boundaries": args.boundaries, "--weight": args.weight,
              "--confidence": args.confidence, "--panel": args.panel, "--ply": args.ply, "--json": args.json}
    if args.input:
        given = [flag for flag, v in single.items() if v]
        if given:
            raise InputError(f"{', '.join(given)} name one frame's outputs; with --input each frame's go to --out: "
                             "choose them with --save (e.g. --save panel,ply,json)")
        wanted = set(args.save)
    else:
        given = [flag for flag, v in (("--save", args.save), ("--overwrite", args.overwrite),
                                      ("--workers", args.workers is not None), ("--limit", args.limit),
                                      ("--quiet", args.quiet), ("--engine ray", args.engine == "ray"),
                                      ("--address", args.address)) if v]
        if given:
            verb = "applies" if len(given) == 1 else "apply"
            raise InputError(f"{', '.join(given)} {verb} to --input folders; one frame's outputs are named by -o, "
                             "--panel, --ply, --json, --normals, --boundaries, --weight, --confidence")
        wanted = {k for k in ("normals", "boundaries", "weight") if single[f"--{k}"]}
    missing = sorted(wanted & {"normals", "boundaries", "weight"})
    if missing and args.method != "ours":
        raise InputError(f"--method {args.method} predicts no normals, boundaries or occlusion weights: it cannot "
                         f"write {', '.join(missing)}")
    if args.workers is None:
        args.workers = min(2, os.cpu_count() or 1)
    from ..core import check_options

    check_options(_options(args))  # the library's own checks of every option, now (cli names the flag)


def _intrinsics(args, width: int, height: int, default=None, rig=None):
    """The intrinsics the flags give (or ``default``, the folder layout's), fitted to a width x height depth;
    ``rig``: the --rig already loaded (``_rig(args)``), so that its file is read once."""
    from ..geometry import fit_intrinsics
    from ._args import flag_intrinsics

    K = flag_intrinsics(args, width=width, height=height, also=(("--rig", getattr(args, "rig", None)),))
    if getattr(args, "rig", None):
        K = (rig if rig is not None else _rig(args)).color  # the depth is registered into the color camera
    elif K is None and default is not None:
        K = default
    elif K is None:
        raise InputError("no camera intrinsics for this depth: give --camera NAME (e.g. kinect-v1), --intrinsics "
                         "fx,fy,cx,cy or --intrinsics-json K.json")
    return fit_intrinsics(K, width, height, what="the depth image")  # a preset's, rescaled for a resized image


def _rig(args):
    """The --rig as a Rig (None without one)."""
    if not getattr(args, "rig", None):
        return None
    from ..geometry.register import load_rig

    return load_rig(args.rig)


def _loads_network(args) -> bool:
    """Whether the command loads a network here: ours always (the bundled one without --model), fcn only for
    a --model of its own (complete() loads the bundled FCN itself)."""
    from ..pipeline import Method

    return args.method == Method.OURS or (args.method == Method.FCN and bool(args.model))


def _reads_network_file(args) -> bool:
    """Whether the run reads a network checkpoint: "ours" always, "fcn" (its bundled network or --model)."""
    return _loads_network(args) or args.method == "fcn"


def _runtime(args) -> str:
    """--runtime for the folder workers (core.network_runtime: torch where they adapt or run the FCN)."""
    from ..core import network_runtime

    return network_runtime(args.runtime, method=args.method, adapt=args.adapt)


def _hole_scale(args) -> float:
    from ..pipeline import HOLE_TANGENT_SCALE

    return HOLE_TANGENT_SCALE if args.hole_tangent_scale is None else args.hole_tangent_scale


def _options(args) -> dict:
    return dict(method=args.method, output_size=_parse_size(args.output_size),
                occlusion_weighting=not args.no_occlusion_weight, preserve_observed=args.preserve_observed,
                max_range=args.max_range, anchor_depth=args.anchor_depth, adapt=args.adapt,
                adapt_threshold=args.adapt_threshold, hole_tangent_scale=_hole_scale(args),
                hole_reliability=args.hole_reliability, border_band=args.border_band)


ADAPTED_MODEL_NAME = "adapted-model.pt"
#: A folder run's settings, in its --out folder: a later run into the same folder (a resume) must match them.
RUN_SETTINGS_NAME = "depthfill-run.json"


def _model_digest(args) -> str | None:
    """sha256 of the network file the run loads (--model, a bundled network's name, or the bundled default);
    None for a baseline, or a file that is not there (its error comes later)."""
    if not _reads_network_file(args):
        return None
    import hashlib

    from ..model.bundled import resolve_checkpoint
    from ..pipeline import FCN_CHECKPOINT

    try:
        path = FCN_CHECKPOINT if args.method == "fcn" and not args.model else resolve_checkpoint(args.model)
    except InputError:
        return None
    return hashlib.sha256(Path(path).read_bytes()).hexdigest() if Path(path).is_file() else None


def _run_settings(args, K, layout, device: str) -> dict:
    """What a folder run's outputs depend on besides each frame's files (JSON-serialisable): the input folder, the
    method and its options, the network (its file's sha256) and where and how it runs, the camera, how depth is
    read and written (units per metre, resolved), which PLY points are kept."""
    from .._version import __version__

    model = None
    if _reads_network_file(args):
        path = Path(args.model) if args.model else None
        model = str(path.resolve()) if path is not None and path.exists() else args.model  # None: the bundled one
    scale = _depth_scale(args.depth_scale, Path(), layout.depth_scale)
    return {"input": str(Path(args.input).resolve()),
            "options": {k: (list(v) if isinstance(v, tuple) else v) for k, v in _options(args).items()},
            "model": model, "model_sha256": _model_digest(args), "adapt_sequence": args.adapt_sequence,
            "runtime": _runtime(args) if _loads_network(args) else None, "device": device,
            "intrinsics": dataclasses.asdict(K) if K is not None else "per frame",
            "depth_scale": scale, "depth_encoding": args.depth_encoding, "rig": args.rig,
            "rig_record": _rig(args).to_dict() if args.rig else None,  # what the rig file holds (edited: refused)
            "resize": bool(args.resize),
            "out_scale": _out_scale(args, scale),
            "out_ext": args.out_ext, "ply_min_confidence": args.ply_min_confidence,
            "depthfill_version": __version__}


#: Recorded in depthfill-run.json but not compared on a resume: a newer depthfill resumes an older one's run.
UNCOMPARED_SETTINGS = ("depthfill_version", "frames")


def _read_run_record(out_dir: Path, *, overwrite: bool) -> dict | None:
    """The run recorded in ``out_dir`` (depthfill-run.json), None when there is none, or when it cannot be read
    and ``overwrite`` (which replaces it); InputError for an unreadable one otherwise."""
    import json

    path = out_dir / RUN_SETTINGS_NAME
    if not path.is_file():
        return None
    try:
        old = json.loads(path.read_text())
    except (OSError, ValueError):
        old = None
    if not isinstance(old, dict):
        if overwrite:
            return None
        raise InputError(f"{path} is unreadable: remove it, or --overwrite to redo every frame")
    return old


def _settings_diff(old: dict | None, settings: dict) -> list[str] | None:
    """The settings of the recorded run ``old`` that differ from ``settings`` (names; options as
    ``options.NAME``), [] when they all agree, None when no run is recorded. What an older record lacks (a key,
    an option) is not compared, and its forms of the same values are taken as such: depth_scale "auto" or a
    number as text, out_scale null (the input's)."""
    if old is None:
        return None
    old = dict(old)
    if old.get("depth_scale") == "auto":
        old["depth_scale"] = settings["depth_scale"]
    elif isinstance(old.get("depth_scale"), str):
        try:
            old["depth_scale"] = float(old["depth_scale"])
        except ValueError:
            pass
    if "out_scale" in old and old["out_scale"] is None:
        old["out_scale"] = settings["out_scale"]
    keys = set(settings) & set(old) - {"options", *UNCOMPARED_SETTINGS}
    if "rig_record" in old:  # the rig's content decides, not the path it was named by
        keys.discard("rig")
    old_options = old.get("options") or {}
    return sorted({k for k in keys if old[k] != settings[k]}
                  | {f"options.{k}" for k in settings["options"]
                     if k in old_options and old_options[k] != settings["options"][k]})


def _recorded_inputs(old: dict | None) -> dict:
    """{frame: fingerprint of its input files} of the frames the recorded run ``old`` finished."""
    frames = (old or {}).get("frames")
    return frames if isinstance(frames, dict) else {}


def _input_fingerprint(fr) -> list:
    """The size and modification time (ns) of a frame's color and depth files: a frame whose inputs were
    replaced or edited after it was completed is told from one completed from them."""
    out = []
    for path in (fr.color, fr.depth):
        try:
            st = Path(path).stat()
            out += [st.st_size, st.st_mtime_ns]
        except OSError:
            out += [None, None]
    return out


def _write_run_settings(out_dir: Path, settings: dict, frames: dict) -> None:
    """depthfill-run.json: the run's settings and ``frames``, {name: input fingerprint} of the frames done."""
    import json

    from ..io.atomic import write_text

    write_text(out_dir / RUN_SETTINGS_NAME, json.dumps({**settings, "frames": frames}, indent=1, sort_keys=True)
               + "\n")


def _all_outputs(out_dir: Path, name: str) -> list[Path]:
    """Every file a folder run may write for frame ``name`` (any --save kind, any --out-ext): frame_outputs'
    names."""
    from ..frame_io import SAVE_SUFFIXES

    return sorted({p for ext in OUT_EXTS for p in frame_outputs(out_dir / name, list(SAVE_SUFFIXES), ext).values()})


#: --out-ext choices: the formats of a folder run's completed depth.
OUT_EXTS = (".png", ".exr", ".pfm", ".npy")


def _adapt_to_folder(args, frames, K, rig, invalid, layout, out_dir: Path, device: str) -> Path | None:
    """--adapt-sequence: the network fitted to the folder's frames (at most SEQUENCE_ADAPT_MAX_FRAMES, evenly
    spaced), saved as OUT/adapted-model.pt for the workers; an adapted model already there is reused (the run
    is resumable) unless --overwrite. None when the network already agrees with the sequence's depth (a room it
    knows, --adapt-threshold): then it is not adapted."""
    from ..core import SEQUENCE_ADAPT_MAX_FRAMES

    path = out_dir / ADAPTED_MODEL_NAME
    if path.exists() and not args.overwrite:
        print(f"[complete] using the network already adapted to this sequence: {path} (--overwrite adapts again)")
        return path
    from ..completer import Completer
    from ..model.checkpoint import save_model

    picked = evenly_spaced(len(frames), SEQUENCE_ADAPT_MAX_FRAMES)
    pairs = []
    for i in picked:
        fr = frames[int(i)]
        try:
            pairs.append(read_frame(fr.color, fr.depth, invalid_value=invalid, rig=rig, resize=args.resize,
                                    depth_scale=_depth_scale(args.depth_scale, fr.depth, layout.depth_scale),
                                    depth_encoding=args.depth_encoding))
        except InputError:  # reported with the frame's own job
            continue
    print(f"[complete] adapting the network to {len(pairs)} frames of the sequence ({args.adapt_sequence} steps)")
    completer = Completer(K, model=args.model, device=device, threads=resolve_threads(args.threads),
                          max_range=args.max_range)
    completer.adapt_to_sequence(pairs, steps=args.adapt_sequence, threshold=args.adapt_threshold, progress=True)
    if not completer.adapted_to_sequence:
        print(f"[complete] the network already agrees with this sequence's depth (median "
              f"{completer.sequence_disagreement:.1f} deg from its normals, --adapt-threshold "
              f"{args.adapt_threshold:g}): a room it knows, not adapted")
        return None
    print(f"[complete] adapted (the network was {completer.sequence_disagreement:.1f} deg from the sequence's "
          f"normals); saved as {path}")
    p = completer.predictor
    meta = dict(p.meta, adapted_to=str(Path(args.input).resolve()), adapt_steps=args.adapt_sequence,
                adapt_frames=len(pairs), adapted_from=str(args.model or "bundled"))
    save_model(path, p.model, p.config, meta=meta)
    return path


def _raw_used(raw: np.ndarray, max_range: float | None) -> np.ndarray:
    """The raw depth (H, W) metres as the solve used it: beyond ``max_range`` missing (0), so that the panel's raw
    tile and the JSON's hole fraction describe the input that was completed."""
    return raw if max_range is None else np.where(raw > max_range, 0, raw).astype(raw.dtype)


def _single_outputs(args) -> dict[str, Path]:
    """Output paths of one frame, from the flags."""
    named = {"depth": args.output, "normals": args.normals, "boundaries": args.boundaries, "weight": args.weight,
             "confidence": args.confidence, "panel": args.panel, "ply": args.ply, "json": args.json}
    return {k: Path(v) for k, v in named.items() if v}


def _single_runtime(args) -> str:
    """--runtime for one frame: "auto" becomes ONNX Runtime wherever it can run the network (choose_runtime's
    one_frame: a fresh process pays more for importing torch than bf16 saves on one frame); torch where the
    network trains (--adapt) or has no graph (the FCN)."""
    from ..core import network_runtime

    runtime = network_runtime(args.runtime, method=args.method, adapt=args.adapt)
    if runtime != "auto" or not _loads_network(args):
        return runtime
    from ..model.ort import choose_runtime

    return choose_runtime("auto", device=args.device, checkpoint=args.model, one_frame=True)[0]


def run_single(args) -> int:
    from ..pipeline import complete
    from ..solve import compiled_kernels

    # One frame: loading the compiled solve kernels (~0.3 s) costs more than they save (~30 ms at 640x480).
    compiled_kernels(False)

    color_path, depth_path = Path(args.color), Path(args.depth)
    if not args.output:
        raise InputError("-o/--output is required with --color/--depth")
    outputs = _single_outputs(args)
    labels = {k: "-o" if k == "depth" else f"--{k}" for k in outputs}
    for flag, path in (("--color", color_path), ("--depth", depth_path)):
        if not path.exists():
            raise InputError(f"{flag} {path}: no such file")
    if color_path.resolve() == depth_path.resolve():
        raise InputError(f"--color and --depth name the same file ({color_path}): give the frame's color image")
    check_outputs(outputs, inputs=[color_path, depth_path], labels=labels)  # before anything is computed
    scale = _depth_scale(args.depth_scale, depth_path, 1000.0)
    rig = _rig(args)
    color, raw = read_frame(color_path, depth_path, depth_scale=scale, rig=rig, resize=args.resize,
                            depth_encoding=args.depth_encoding)
    _warn_rig(rig, [(color_path, depth_path)], scale, args.depth_encoding)
    _warn_depth_scale(raw, scale, depth_path, args.depth_encoding, args.depth_scale)
    K = _intrinsics(args, raw.shape[1], raw.shape[0], rig=rig)
    result = complete(color, raw, K, model=args.model, device=args.device, runtime=_single_runtime(args),
                      threads=args.threads, **_options(args))
    out_scale = _out_scale(args, scale)
    used = _raw_used(raw, args.max_range)
    write_outputs(result, outputs, color=color, raw=used, depth_scale=out_scale,
                  ply_min_confidence=args.ply_min_confidence)
    t = result.timings
    missing = float((used == 0).mean())
    print(f"[complete] {depth_path.name}: {100 * missing:.1f}% missing -> {outputs['depth']} "
          f"({result.depth.shape[1]}x{result.depth.shape[0]}, {t.get('total', 0) * 1e3:.0f} ms"
          + (f"; network {t['network'] * 1e3:.0f} ms ({_engine(result)})" if "network" in t else "")
          + (f", solve {t['solve'] * 1e3:.0f} ms" if "network" in t and "solve" in t else "")
          + (f"; {int(result.underconstrained.sum())} underconstrained pixels" if result.underconstrained is not None
             and result.underconstrained.any() else "") + ")")
    return 0


def _engine(result) -> str:
    """The runtime and precision the network ran in ("onnx fp32", "torch bf16"): the single-frame command
    chooses ONNX Runtime where it can and a folder run torch, and their normals differ in the last bits."""
    net = result.network or {}
    return " ".join(str(net[k]) for k in ("engine", "precision") if net.get(k)) or "network"


_WORKER: dict = {}


def _init_worker(model, threads, device="cpu", network: bool = True, runtime: str = "torch"):
    """A folder worker: its threads (kept for every frame) and, with ``network``, its network (``model``:
    a checkpoint path, None = the bundled one; ``runtime`` as --runtime), loaded once."""
    import multiprocessing
    import sys
    import warnings

    from ..errors import InputWarning
    from ..pipeline import load_predictor
    from . import cli_warnings

    if multiprocessing.parent_process() is not None:  # a pool's worker (the main process has them already)
        cli_warnings("complete")
        # the folder's camera was checked by the main process already
        warnings.filterwarnings("ignore", message="the principal point", category=InputWarning)
    _WORKER["threads"] = threads
    _WORKER["predictor"] = load_predictor(model, device=device, runtime=runtime) if network else None
    if "torch" in sys.modules:
        sys.modules["torch"].set_num_threads(threads)


@dataclasses.dataclass(frozen=True)
class FrameJob:
    """One frame of a folder run; picklable (it is sent to the worker processes).

    Attributes:
        name: the frame's name (its outputs' stem).
        color_path, depth_path: the input files.
        scale: depth units per metre of the input; invalid: the integer depth value that also means "missing"
            (None = 0 only).
        intrinsics: the folder's Intrinsics (of the first frame's size; other sizes are an error).
        options: complete()'s keyword options.
        outputs: {output kind: path} (see :func:`frame_outputs`).
        resize: resample the color to the depth's size where they differ.
        out_scale: depth units per metre of the written depth.
        rig: the Rig registering depth into the color camera, or None.
        min_confidence: the PLY's confidence threshold (None = every pixel).
        encoding: the depth files' encoding (read_frame's ``depth_encoding``).
        own_intrinsics: ``intrinsics`` is this frame's own camera (a folder of frames from many cameras, SUN RGB-D):
            taken at the frame's size instead of being checked against the folder's first frame.
    """

    name: str
    color_path: Path
    depth_path: Path
    scale: float | None
    invalid: int | None
    intrinsics: object
    options: dict
    outputs: dict
    resize: bool
    out_scale: float | None
    rig: object = None
    min_confidence: float | None = None
    encoding: str = "linear"
    own_intrinsics: bool = False  # the frame's own camera (SUN RGB-D): ``intrinsics`` is taken at the frame's size


def _do_frame(job: FrameJob):
    """Complete one folder frame in this worker: (name, error message or None, seconds)."""
    from ..errors import SolverError
    from ..pipeline import complete

    K = job.intrinsics
    try:
        color, raw = read_frame(job.color_path, job.depth_path, depth_scale=job.scale, invalid_value=job.invalid,
                                rig=job.rig, resize=job.resize, depth_encoding=job.encoding)
        if job.own_intrinsics:
            K = K.with_size(raw.shape[1], raw.shape[0]) if not (K.width and K.height) else K
        if (K.width, K.height) != (raw.shape[1], raw.shape[0]):  # another size than the first frame's: rescaled
            from ..geometry import fit_intrinsics  # where the aspect is the same, as for one frame; else refused

            K = fit_intrinsics(K, raw.shape[1], raw.shape[0],
                               what=f"{job.depth_path.name} (the folder's first frame: {K.width}x{K.height})")
        result = complete(color, raw, K, predictor=_WORKER.get("predictor"), threads=_WORKER.get("threads"),
                          **job.options)
        write_outputs(result, job.outputs, color=color, raw=_raw_used(raw, job.options.get("max_range")),
                      depth_scale=job.out_scale, ply_min_confidence=job.min_confidence or 0.0)
        return job.name, None, result.timings.get("total", 0.0)
    except (InputError, SolverError) as exc:
        return job.name, str(exc), 0.0
    except Exception as exc:  # one frame's unexpected failure must not end the run: report it, go on
        return job.name, f"unexpected {type(exc).__name__}: {exc}", 0.0


def _do_frame_once(job_t0):
    """:func:`_do_frame` for a job that may run twice (its worker died after writing it and it is retried):
    outputs already written during this run (modified after ``t0``, time.time_ns) are kept, not redone."""
    job, t0 = job_t0
    try:
        if all(p.stat().st_mtime_ns >= t0 for p in job.outputs.values()):
            return job.name, None, 0.0
    except OSError:  # not all written yet
        pass
    return _do_frame(job)


def _run_jobs(jobs, args, device, network, threads: int, finished: list, done: list) -> list[tuple[str, str]]:
    """The frames as jobs of ``--workers`` workers (local processes, or Ray actors with --engine ray; the network
    loaded once per worker, ``threads`` torch threads each): returns the failures (name, reason), each also printed
    when it happens; ``finished[0]`` counts the frames finished (for the interrupt message), ``done`` gets the
    names of those completed. A frame whose worker dies is run again on a new one (--retries times); a worker
    that cannot start stops the run (InputError)."""
    import time

    from tqdm import tqdm

    from ..engines import WorkerDied, WorkerStartError, map_jobs

    t0 = time.time_ns()
    failures = []
    results = map_jobs(_do_frame_once, [(job, t0) for job in jobs], engine=getattr(args, "engine", "local"),
                       workers=min(args.workers, len(jobs)), initializer=_init_worker,
                       initargs=(args.model, threads, device, network, _runtime(args)),
                       address=getattr(args, "address", None), retries=getattr(args, "retries", 3))
    bar = tqdm(results, total=len(jobs), unit="frame", disable=True if args.quiet else None)  # (None: off a TTY)
    for i, ok, value in bar:
        finished[0] += 1
        if ok:
            name, err, _ = value
        elif isinstance(value, WorkerStartError):
            results.close()  # stops the workers
            raise InputError(f"a worker could not start: {value}")
        elif isinstance(value, WorkerDied):
            name, err = jobs[i].name, f"{value} (out of memory? see --workers, --threads)"
        else:
            name, err = jobs[i].name, f"unexpected {type(value).__name__}: {value}"
        if err:
            failures.append((name, err))
            bar.write(f"[complete] {name}: error: {err}", file=sys.stderr)
        else:
            done.append(name)
    return failures


def _check_unique_names(root: Path, frames) -> None:
    """InputError when two frames of a folder would write the same output names (SUN RGB-D's a__b/f and
    a/b__f, a listing that names one timestamp twice)."""
    seen: dict[str, object] = {}
    for fr in frames:
        if fr.name in seen:
            raise InputError(f"{root}: two frames are both named {fr.name!r} ({seen[fr.name]} and {fr.depth}); their "
                             "outputs would overwrite each other: rename one, or complete them separately")
        seen[fr.name] = fr.depth


def _check_out_holds_no_input(out_dir: Path, frames) -> None:
    """InputError when --out is a folder the inputs are read from (e.g. a Redwood sequence's depth/): the
    outputs would be mixed into it and read as inputs by the next run."""
    out = out_dir.resolve()
    for fr in frames:
        for path in (fr.color, fr.depth):  # the folder it is listed in (a symlink's), and its target's
            if out in (Path(path).absolute().parent.resolve(), Path(path).resolve().parent):
                raise InputError(f"--out {out_dir} holds input files ({Path(path).name}): the outputs would be mixed "
                                 "with them; write them to a folder of their own")


def _lock_out(out_dir: Path, lock) -> None:
    """Take --out's folder lock into the ExitStack ``lock`` (once: where the folder exists already, before its run
    record is read, so that a run finishing meanwhile is seen)."""
    if getattr(lock, "held", False) or not out_dir.is_dir():
        return
    from ..io.atomic import folder_lock

    lock.enter_context(folder_lock(out_dir, what="depthfill complete --input"))
    lock.held = True


def run_folder(args) -> int:
    """`complete --input`: one run writes into an --out at a time (its lock held throughout)."""
    import contextlib

    with contextlib.ExitStack() as lock:
        return _run_folder(args, lock)


def _run_folder(args, lock) -> int:
    from ..data.folders import detect_layout

    from ..io.atomic import remove_stale_temporaries

    root, out_dir = Path(args.input), Path(args.out)
    if out_dir.resolve() == root.resolve():
        raise InputError("--out must differ from --input (inputs are never overwritten)")
    from ..io.atomic import check_output_folder

    check_output_folder(out_dir, what="--out")
    _lock_out(out_dir, lock)
    if args.out_ext == ".exr":
        from ..io.depth import check_exr_writer

        check_exr_writer()
    layout = detect_layout(root, args.layout)
    _layout_defaults(args, layout)
    if layout.unpaired:
        names = ", ".join(layout.unpaired[:5]) + (f" and {len(layout.unpaired) - 5} more" if len(layout.unpaired) > 5
                                                  else "")
        print(f"[complete] note: {len(layout.unpaired)} file(s) of {root} have no partner (layout {layout.layout}) "
              f"and are not completed: {names}", file=sys.stderr)
    frames = list(layout.frames)[: args.limit or None]
    _check_unique_names(root, layout.frames)
    _check_out_holds_no_input(out_dir, layout.frames)
    rig = _rig(args)  # read once; the jobs carry the Rig itself
    invalid = layout.invalid_value if layout.invalid_value is not None else INVALID_DEPTH
    # the first frame that reads fixes the size (and the intrinsics); unreadable ones are reported, not fatal
    failures, unreadable = [], set()
    first_raw = None
    for fr in frames:
        try:
            first_scale = _depth_scale(args.depth_scale, fr.depth, layout.depth_scale)
            _, first_raw = read_frame(fr.color, fr.depth, invalid_value=invalid, rig=rig, resize=args.resize,
                                      depth_scale=first_scale, depth_encoding=args.depth_encoding)
            _warn_depth_scale(first_raw, first_scale, fr.depth, args.depth_encoding,  # the first frame stands
                              args.depth_scale)  # for all
            every = layout.frames  # (not only the --limit ones: a few frames from all of the sequence)
            _warn_rig(rig, [(f.color, f.depth) for f in (every[int(i)] for i in evenly_spaced(len(every), 5))],
                      first_scale, args.depth_encoding, invalid)
            break
        except InputError as exc:
            failures.append((fr.name, str(exc)))
            unreadable.add(fr.name)
    if first_raw is None:
        for name, err in failures:
            print(f"[complete] {name}: error: {err}", file=sys.stderr)
        raise InputError(f"{root}: none of the {len(frames)} frames could be read (reasons above)")
    # frames with their own cameras (SUN RGB-D) keep them unless the flags give one camera for all
    own = all(fr.intrinsics is not None for fr in frames) and not (
        args.intrinsics or args.intrinsics_json or args.camera or args.rig)
    if own and args.adapt_sequence:
        raise InputError(f"--adapt-sequence fits the network to one room's sequence; {root} holds frames of many "
                         f"cameras (layout {layout.layout}): complete them without it, or adapt per frame (--adapt)")
    K = None if own else _intrinsics(args, first_raw.shape[1], first_raw.shape[0], layout.intrinsics, rig=rig)
    if K is not None:  # said here once for the folder (worker processes leave it to this one)
        from ..geometry import warn_unlikely_inputs

        warn_unlikely_inputs(first_raw, K)
    if layout.layout == "7scenes" and not args.rig and seven_scenes_camera(K):
        print("[complete] note: 7-Scenes color and depth images are not registered (up to ~30 px apart at the "
              "border); pass --rig 7scenes to register the depth into the color camera", file=sys.stderr)
    options = _options(args)
    network = _loads_network(args)
    device = _device(args)  # (--device cuda without a GPU, --engine ray without Ray: refused before the folder
    settings = _run_settings(args, K, layout, device)
    record = _read_run_record(out_dir, overwrite=args.overwrite)
    diff = _settings_diff(record, settings)
    if diff and not args.overwrite:
        raise InputError(f"--out {out_dir} holds frames completed with other settings ({', '.join(diff)} "
                         "differ): use another --out, or --overwrite to redo them all")
    recorded = _recorded_inputs(record)
    # a record that lists its finished frames (this version's) vouches for those alone; an older one for every
    # frame whose outputs are there
    listed = isinstance((record or {}).get("frames"), dict)
    jobs, skipped, earlier, changed = [], 0, [], []
    stamps = {}  # each frame's input files as they are before it is completed (what its outputs were made from)
    for fr in frames:
        if fr.name in unreadable:
            continue
        outputs = frame_outputs(out_dir / fr.name, args.save, args.out_ext)
        earlier += [p for p in outputs.values() if p.exists()]
        stamps[fr.name] = _input_fingerprint(fr)
        if not args.overwrite and all(p.exists() for p in outputs.values()):
            if (fr.name in recorded and recorded[fr.name] == stamps[fr.name]) or (not listed and
                                                                                 fr.name not in recorded):
                skipped += 1
                continue
            changed.append(fr.name)  # inputs replaced or edited since, or not recorded as finished: done again
        scale = _depth_scale(args.depth_scale, fr.depth, layout.depth_scale)
        jobs.append(FrameJob(fr.name, fr.color, fr.depth, scale, invalid, fr.intrinsics if own else K, options,
                             outputs, args.resize, _out_scale(args, scale), rig, args.ply_min_confidence,
                             args.depth_encoding, own_intrinsics=own))
    if getattr(args, "engine", "local") == "ray":  # changes)
        from ..engines import check_ray

        check_ray(getattr(args, "address", None))
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"--out {out_dir}: cannot create the folder ({exc.strerror})") from None
    _lock_out(out_dir, lock)  # (now that the folder exists, if it did not before)
    remove_stale_temporaries(out_dir)  # left by a run killed with SIGKILL
    if earlier and not args.overwrite and not (out_dir / RUN_SETTINGS_NAME).is_file():
        raise InputError(f"--out {out_dir} holds files with this run's output names that no depthfill run recorded "
                         f"({len(earlier)}, e.g. {earlier[0].name}; a run records its settings in "
                         f"{RUN_SETTINGS_NAME}): give another --out, or --overwrite to redo those frames")
    if args.overwrite:  # redone, not kept: an interrupted run then resumes without mixing settings
        # every kind of output of the frames to redo, and with other settings every frame's (a resume would take
        # those made before as done under the new record)
        # (no run recorded: only the files this run writes; others named alike are not known to be ours)
        outputs_of = ((lambda name: _all_outputs(out_dir, name)) if diff is not None else
                      (lambda name: list(frame_outputs(out_dir / name, args.save, args.out_ext).values())))
        stale = {fr.name: found for fr in (layout.frames if diff else frames)
                 if (found := [p for p in outputs_of(fr.name) if p.exists()])}
        for p in (p for paths in stale.values() for p in paths):
            p.unlink(missing_ok=True)
        if stale:
            print(f"[complete] --overwrite: removed the earlier outputs of {len(stale)} frame(s) "
                  f"({sum(map(len, stale.values()))} files)")
        # the record keeps the frames it vouched for that were not cleared (same settings, outside --limit)
        cleared = set(stale) | {fr.name for fr in frames}
        recorded = {} if diff or diff is None else {k: v for k, v in recorded.items() if k not in cleared}
    if changed:
        print(f"[complete] {len(changed)} frame(s) whose input files changed since they were completed, or that the "
              f"run record does not list as finished, are completed again (e.g. {changed[0]})", file=sys.stderr)
    # a changed frame stays recorded as changed until it is done again (a failed redo is not "done")
    done_inputs = {**recorded, **{name: "changed since completed" for name in changed}}
    _write_run_settings(out_dir, settings, done_inputs)
    print(f"[complete] {root}: layout {layout.layout}, {len(frames)} frames, {skipped} already done, "
          f"{len(jobs)} to do, {args.workers} worker(s)")
    if args.adapt_sequence and jobs:
        adapted = _adapt_to_folder(args, [fr for fr in frames if fr.name not in unreadable], K, rig, invalid,
                                   layout, out_dir, device)
        if adapted is not None:
            from ..pipeline import BORDER_BAND_ADAPTED

            args.model = str(adapted)  # the workers load the adapted network
            if args.border_band is None:
                jobs = [dataclasses.replace(j, options=dict(j.options, border_band=BORDER_BAND_ADAPTED))
                        for j in jobs]
    # threads per worker: in this process (one local worker) as for a single frame (measured unless given); per
    # worker process --threads or $DEPTHFILL_THREADS as given (checked here, not in each worker), else 1 (the
    # workers share the cores)
    if jobs:  # (none: every frame done already, or unreadable) the same jobs and worker function on local
        # processes or Ray actors
        here = getattr(args, "engine", "local") == "local" and (args.workers <= 1 or len(jobs) <= 1)
        worker_threads = resolve_threads(args.threads) if here or args.threads or os.environ.get(THREADS_ENV) else 1
        finished = [0]
        done: list[str] = []
        try:
            failures += _run_jobs(jobs, args, device, network, worker_threads, finished, done)
        except (KeyboardInterrupt, SystemExit) as exc:  # Ctrl-C, or SIGTERM (cli: SystemExit 143)
            again = ("the same command without --overwrite resumes" if args.overwrite
                     else "the same command resumes")
            how = "interrupted" if isinstance(exc, KeyboardInterrupt) else "stopped"
            print(f"\n[complete] {how}: {finished[0]} of {len(jobs)} frames finished in this run, {skipped} "
                  f"before it; {again} (finished frames are skipped)", file=sys.stderr)
            raise
        finally:  # the workers have stopped: what a killed one left half-written goes, the finished are recorded
            remove_stale_temporaries(out_dir)
            done_inputs.update({name: stamps[name] for name in done})
            _write_run_settings(out_dir, settings, done_inputs)
    for name, err in failures:
        if name in unreadable:  # (the others were said as they happened)
            print(f"[complete] {name}: error: {err}", file=sys.stderr)
    if failures:
        print(f"[complete] failed: {', '.join(name for name, _ in failures[:10])}"
              + (f" and {len(failures) - 10} more" if len(failures) > 10 else ""), file=sys.stderr)
    n_done = len(jobs) - (len(failures) - len(unreadable))
    limited = len(layout.frames) - len(frames)
    print(f"[complete] {len(frames)} frame(s): {n_done} done, {skipped} skipped (already done), "
          f"{len(failures)} failed; outputs in {out_dir}"
          + (f" ({limited} more in {root} left out by --limit)" if limited else ""))
    return 1 if failures else 0


def _device(args) -> str:
    """--device as a torch device name; fails clearly (InputError) for cuda without a GPU. Imports torch only
    when a network runs."""
    if not _reads_network_file(args):
        return "cpu"
    from ..model.device import resolve_device

    return str(resolve_device(args.device))


def run(args) -> int:
    _check_flags(args)
    if args.device not in ("auto", "cpu"):
        _device(args)  # before any work
    if args.input:
        if args.color or args.depth:
            raise InputError("use either --input DIR or --color/--depth, not both")
        if not args.out:
            raise InputError("--out DIR is required with --input")
        return run_folder(args)
    if not (args.color and args.depth):
        raise InputError("give --color and --depth (one frame) or --input DIR (a folder)")
    _layout_defaults(args)
    return run_single(args)


def _layout_defaults(args, layout=None) -> None:
    """The depth encoding and rig where the flags give none: the folder layout's (NYU's raw dumps: nyu-raw, the
    bundled nyu rig), else linear and none; ``--rig none`` keeps the depth camera's images as they are."""
    args.depth_encoding = args.depth_encoding or (layout.encoding if layout is not None else "linear")
    if (args.rig is None and layout is not None and layout.rig
            and not (args.intrinsics or args.intrinsics_json or args.camera)):
        args.rig = layout.rig
        print(f"[complete] layout {layout.layout}: the depth is registered into the color camera with the bundled "
              f"rig {layout.rig} (--rig none to keep the depth camera's images)", file=sys.stderr)
    if args.rig == "none":
        args.rig = None


def register(sub) -> None:
    from ..baselines import BASELINES
    from ..io.intrinsics import CAMERA_PRESETS
    from ..data.folders import LAYOUTS

    p = sub.add_parser("complete", help="complete the depth of one RGB-D frame or a folder of frames",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    src = p.add_argument_group("input")
    src.add_argument("--color", help="color image (registered to the depth)")
    src.add_argument("--depth", help="raw depth image (16-bit PNG, PGM or TIFF, EXR, PFM or NPY; 0 = missing)")
    src.add_argument("--input", help="a folder: TUM, 7-Scenes, ScanNet (its own 1296x968 color: add --resize), "
                     "Open3D/Redwood, NYU Depth v2 raw, SUN RGB-D or NAME_color/NAME_depth pairs")
    src.add_argument("--layout", default="auto", choices=LAYOUTS, help="folder layout (default: auto-detect)")
    src.add_argument("--depth-scale", default="auto",
                     help="PNG units per metre: 1000, 4000, 5000 or auto (default: the layout's, else 1000; "
                          "EXR/PFM/NPY hold metres)")
    src.add_argument("--depth-encoding", default=None, choices=ENCODINGS,
                     help="how integer depth stores metres: linear (value / --depth-scale; the default, but for "
                          "NYU raw and SUN RGB-D folders: nyu-raw, sun-rgbd), sun-rgbd "
                          "(SUN RGB-D's bit-rotated mm PNGs) or nyu-raw (NYU Depth v2's raw disparity PGMs, in "
                          "the depth camera: --rig nyu registers them); the output is then linear, in mm unless "
                          "--out-scale says otherwise")
    src.add_argument("--intrinsics", help="fx,fy,cx,cy in pixels of the depth image")
    src.add_argument("--intrinsics-json", help="Open3D PinholeCameraIntrinsic JSON")
    src.add_argument("--camera", choices=sorted(CAMERA_PRESETS), help="a sensor's factory intrinsics")
    src.add_argument("--rig", help="for sensors whose color and depth are not registered: a bundled rig (7scenes; nyu, "
                                   "for NYU Depth v2's raw dumps with --depth-encoding nyu-raw: its lens distortion "
                                   "is undone in both images) or a rig JSON from `depthfill calibrate-rig`; the depth "
                                   "is registered into the color camera and everything is output in the color "
                                   "camera's frame; NYU raw folders get --rig nyu unless intrinsics are given "
                                   "or --rig none")
    src.add_argument("--resize", action="store_true",
                     help="resample color to the depth's size when they differ; with --rig and a color image wider "
                          "than the depth, register at the depth's resolution")
    out = p.add_argument_group("output")
    out.add_argument("-o", "--output", help="completed depth (one frame); same format/scale as the input")
    out.add_argument("--out", help="output folder (--input mode)")
    out.add_argument("--out-scale", type=float, default=None,
                     help="PNG units per metre of the output (default: input's)")
    out.add_argument("--out-ext", default=".png", choices=OUT_EXTS,
                     type=lambda v: v if v.startswith(".") else "." + v,
                     help="depth format in --input mode (default .png)")
    for name, what in (("normals", "predicted normals, 16-bit PNG"),
                       ("boundaries", "boundary probabilities, 16-bit PNG"),
                       ("weight", "the tangent term's weight in the solve, 16-bit PNG (1000 x W): the occlusion "
                                  "weight times the hole rules' factors"),
                       ("confidence", "confidence map, 16-bit PNG"),
                       ("panel", "picture: color | raw | completed (+ depth colour bar) | normals | confidence"),
                       ("ply", "point cloud of the completed depth: colour, normals, per-point confidence"),
                       ("json", "record: time per stage, hole fraction, solver info")):
        out.add_argument(f"--{name}", metavar="PATH", help=f"write {what}")
    out.add_argument("--save", default="", type=lambda s: [x.strip() for x in s.split(",") if x.strip()],
                     help="--input mode: extra outputs per frame, comma-separated from "
                          "normals,boundaries,weight,confidence,panel,ply,json")
    out.add_argument("--overwrite", action="store_true",
                     help="--input mode: redo every selected frame, first removing its earlier outputs (needed to "
                          "reuse an --out completed with other settings or from another input; docs/usage.md)")
    out.add_argument("--ply-min-confidence", type=float, default=0.0, metavar="C",
                     help="drop PLY points with confidence below C (0..1; underconstrained pixels have 0, so any "
                          "C > 0 drops them; default 0 = keep every point)")
    m = p.add_argument_group("method")
    m.add_argument("--method", default="ours", choices=("ours",) + tuple(BASELINES) + ("fcn",),
                   help="ours (network + global solve, default), a baseline, or fcn (depth->depth network)")
    m.add_argument("--model", help="network checkpoint, or a bundled network: compact (the default) or fast "
                                    "(0.45x the default's FLOPs; docs/model.md)")
    m.add_argument("--output-size", help="WIDTHxHEIGHT of the solve/output (default: the input's)")
    m.add_argument("--preserve-observed", action="store_true", help="keep observed depth exactly")
    m.add_argument("--max-range", type=float, help="metres: farther raw depth is dropped, output clamped")
    m.add_argument("--anchor-depth", type=float, help="metres: for depth with no observed pixel, pin the centre")
    m.add_argument("--no-occlusion-weight", action="store_true", help="B = 1 (no boundary weighting)")
    m.add_argument("--adapt", type=int, nargs="?", const=ADAPT_STEPS, default=0, metavar="STEPS",
                   help="scene adaptation: fine-tune the network on each frame's raw-depth normals first "
                        f"(STEPS Adam steps, default {ADAPT_STEPS} when given; ~1.6 s per frame on one bf16 core)")
    m.add_argument("--adapt-sequence", type=int, nargs="?", const=SEQUENCE_ADAPT_STEPS, default=0, metavar="STEPS",
                   help="--input mode: first fit the network to the whole sequence's raw depth (STEPS Adam steps "
                        f"of 4 frames, default {SEQUENCE_ADAPT_STEPS} when given: 6-11 min on one bf16 core "
                        "whatever the length), saved as OUT/adapted-model.pt and used for every frame; in rooms the "
                        "network never saw as good as --adapt or better, and cheaper from ~250 frames on")
    m.add_argument("--adapt-threshold", type=float, default=ADAPT_THRESHOLD_DEG, metavar="DEG",
                   help="--adapt / --adapt-sequence adapt only where the network's normals are on median more than "
                        "DEG degrees from the raw depth's (a room it does not know; on median 14-24 measured in rooms "
                        "it was trained on, where adapting costs, 31-39 in new rooms); 0 = always (default "
                        f"{ADAPT_THRESHOLD_DEG:g})")
    m.add_argument("--hole-tangent-scale", type=float, default=None, metavar="S",
                   help="factor on the tangent term inside holes (default 0.1, better in rooms the network never "
                        "saw; 1 = the paper's energy)")
    m.add_argument("--hole-reliability", action="store_true",
                   help="switch the tangent term off in holes whose rim normals disagree with the raw depth's")
    m.add_argument("--border-band", type=float, default=None, metavar="F",
                   help="missing pixels within F x the image width of the image's edge are filled by smoothness "
                        "alone, without the network's normals (default 0.05: 16 px at 320 wide, 0.03 with "
                        "--adapt; better in rooms the network never saw; 0 = off, the paper's energy)")
    p.add_argument("--workers", type=int, default=None,
                   help="processes in --input mode (default: 2, or 1 on a one-core machine)")
    p.add_argument("--device", default="auto", choices=("auto", "cpu", "cuda"),
                   help="where the network runs: auto = CUDA when torch sees a GPU, else CPU (default auto)")
    p.add_argument("--runtime", default="auto", choices=("auto", "torch", "onnx"),
                   help="what runs the network: auto = ONNX Runtime on CPUs without bf16 when onnxruntime is "
                        "installed (faster there, and no torch import), and for a single --color/--depth frame on "
                        "any CPU (importing torch costs more than bf16 saves on one frame), else torch (default "
                        "auto); --adapt uses torch")
    p.add_argument("--threads", type=int, default=None,
                   help="torch threads per process (default: one frame measures it, as the Python API does: every "
                        "core of a machine with up to 4 that was idle a moment ago, else 1, which keeps a busy "
                        "machine from slowing 5-17x; in --input mode each worker gets N, or 1 when not given; "
                        "$DEPTHFILL_THREADS sets the default; 0 = the default)")
    p.add_argument("--limit", type=int, default=0, help="--input mode: only the first N frames")
    p.add_argument("--quiet", action="store_true", help="--input mode: no progress bar (it is off anyway where "
                                                       "stderr is not a terminal, e.g. a log file)")
    e = p.add_argument_group("engine (--input mode)")
    e.add_argument("--engine", default="local", choices=("local", "ray"),
                   help="local: --workers processes on this machine (default); ray: --workers Ray actors, on "
                        "the cluster at --address (needs pip install 'depthfill[ray]')")
    e.add_argument("--address", default=None,
                   help="--engine ray: the Ray cluster to join ('auto', HOST:6379, ray://HOST:10001); default: "
                        "a local one with --workers CPUs")
    e.add_argument("--retries", type=int, default=3,
                   help="times a frame is run again when its worker process dies (out of memory, a crash), on "
                        "either engine; then it is reported failed and the run goes on (default 3)")
    p.set_defaults(func=run)
