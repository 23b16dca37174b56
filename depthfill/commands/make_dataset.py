"""`depthfill make-dataset`: training data from real sequences (fuse) or procedural scenes (synth)."""
from __future__ import annotations

import json
import os
from pathlib import Path

from ..errors import InputError
from ._args import parse_size


#: The networks' stride: `depthfill train` takes frames whose sides are multiples of it (or crops / resizes them).
TRAIN_MULTIPLE = 16


def _warn_untrainable_size(size: tuple[int, int]) -> None:
    """A --size whose sides are not multiples of TRAIN_MULTIPLE builds a dataset that `depthfill train` needs a
    data.crop or data.size for: said at build time, with sizes that train as they are."""
    import sys

    w, h = size
    m = TRAIN_MULTIPLE
    if w % m or h % m:
        same = [(a, a * h // w) for a in range(m, 4 * w + 1, m) if (a * h) % w == 0 and (a * h // w) % m == 0]
        near = sorted(sorted(same, key=lambda s: abs(s[0] - w))[:2]) or [(max(m, w // m * m), max(m, h // m * m))]
        print(f"[make-dataset] note: --size {w}x{h}: `depthfill train` needs sides that are multiples of {m} and will "
              f"ask for a data.crop or data.size; sizes of its aspect ratio that train as they are: "
              f"{', '.join(f'{a}x{b}' for a, b in near)} (320x240 is the docs')", file=sys.stderr)


def _parse_crop(text: str | None, rig) -> tuple[int, int, int, int] | None:
    """--crop: LEFT,TOP,WIDTH,HEIGHT, or "rig" for the common view of --rig; None = no crop."""
    if text is None:
        return None
    if text == "rig":
        if rig is None:
            raise InputError("--crop rig needs --rig (the rig whose common view it keeps)")
        from ..geometry.register import common_view_crop

        return common_view_crop(rig)
    try:
        box = tuple(int(x) for x in text.split(","))
    except ValueError:
        box = ()
    if len(box) != 4:
        raise InputError(f"--crop must be LEFT,TOP,WIDTH,HEIGHT in pixels or 'rig', got {text!r}")
    return box[0], box[1], box[2], box[3]


def _fuse_options(args) -> dict:
    """build_fused_dataset's keyword options from the flags (checked), less the frame lists."""
    import math

    size = parse_size(args.size)
    for flag, v in (("--voxel", args.voxel), ("--trunc", args.trunc), ("--depth-max", args.depth_max)):
        if not math.isfinite(v):
            raise InputError(f"{flag} must be a finite number, got {v}")
    if args.voxel <= 0 or args.voxel > 0.2:
        raise InputError(f"--voxel must be in (0, 0.2] metres, got {args.voxel}")
    if not 1 <= args.trunc <= 50:
        raise InputError(f"--trunc must be in [1, 50] voxels, got {args.trunc}")
    if args.depth_max <= 0:
        raise InputError(f"--depth-max must be > 0 metres, got {args.depth_max}")
    if args.min_frames < 1:
        raise InputError(f"--min-frames must be at least 1, got {args.min_frames}")
    if args.depth_scale is not None and not (math.isfinite(args.depth_scale) and args.depth_scale > 0):
        raise InputError(f"--depth-scale must be > 0 units per metre, got {args.depth_scale}")
    rig = None if args.rig == "none" else args.rig  # (as complete's --rig none: the images as they are)
    _warn_untrainable_size(size)
    return dict(size=size, voxel_size=args.voxel, depth_max=args.depth_max, min_frames=args.min_frames,
                save_mesh=not args.no_mesh, rig=rig, crop=_parse_crop(args.crop, rig),
                trunc_voxels=args.trunc, align_render=args.align_render, depth_scale=args.depth_scale)


def staging_dir(out) -> Path:
    """The folder a build writes into before it becomes ``out`` (a hidden sibling: same file system)."""
    out = Path(out).resolve()
    return out.parent / f".{out.name}.partial-{os.getpid()}"


def build_then_install(out, build) -> object:
    """Run ``build(folder)`` into :func:`staging_dir` and, once it has succeeded, put the folder in ``out``'s place
    (an existing ``out``, checked by :func:`prepare_out_dir`, is removed only then). On any failure or Ctrl-C the
    staging folder goes and ``out`` is as it was: a build never leaves a partial dataset, nor loses the old one."""
    import shutil

    from ..io.atomic import _alive

    out = Path(out).resolve()
    stage = staging_dir(out)
    for old in out.parent.glob(f".{out.name}.partial-*"):  # left by a killed build (SIGKILL): its process is gone
        pid = old.name.rsplit("-", 1)[-1]
        if old == stage or (pid.isdigit() and not _alive(int(pid))):
            shutil.rmtree(old, ignore_errors=True)
    stage.parent.mkdir(parents=True, exist_ok=True)
    try:
        result = build(stage)
        if out.is_dir():
            if any(out.iterdir()):
                shutil.rmtree(out)
            else:
                out.rmdir()
        os.replace(stage, out)
    except BaseException:
        shutil.rmtree(stage, ignore_errors=True)
        raise
    return result


def _fuse_sequence(job, *, report_unexpected: bool = True) -> tuple[str, str | None, dict | None]:
    """One sequence: read -> fuse -> mesh -> render every view into its dataset folder (built aside, then put
    in place). The task of both engines; returns (sequence folder, error or None, stats). An unexpected
    exception is reported the same way (one sequence must not end the others) unless not
    ``report_unexpected`` (one sequence: its traceback is the report)."""
    from ..data.build_fused import build_fused_dataset, parse_frame_ranges
    from ..data.sequences import read_sequence
    from ..errors import SolverError

    seq_dir, out_dir, frames, val_frames, options, progress = job
    try:
        seq = read_sequence(seq_dir)
        frames_ = parse_frame_ranges(frames, len(seq))
        val = parse_frame_ranges(val_frames, len(seq)) if val_frames else []
        stats = build_then_install(out_dir, lambda folder: build_fused_dataset(
            seq, folder, frames=frames_, val_frames=val, progress=progress, **options))
        return str(seq_dir), None, stats
    except (InputError, SolverError) as exc:
        return str(seq_dir), str(exc), None
    except Exception as exc:  # noqa: BLE001 - one sequence's failure (a full disk, Open3D) must not end the others
        if not report_unexpected:
            raise
        return str(seq_dir), f"unexpected {type(exc).__name__}: {exc}", None


def prepare_out_dir(out, *, overwrite: bool, resume: bool = False, inputs=()) -> bool:
    """Check a dataset's output folder (nothing is deleted here): a non-empty folder is refused (InputError
    naming --overwrite and --resume) unless ``resume`` (its complete parts are kept) or ``overwrite`` and it is a
    depthfill dataset (one with a manifest.json: the build replaces it once it has succeeded, see
    :func:`build_then_install`; any other folder's files are never deleted); a folder holding one of the
    ``inputs`` is refused. Returns whether the folder existed before."""
    from ..io.atomic import check_output_folder

    out = check_output_folder(out, what="the output folder")
    for src in inputs:
        src = Path(src).resolve()
        if src == out.resolve() or out.resolve() in src.parents:
            raise InputError(f"{src} lies inside the output folder {out}: the build would replace its own input; "
                             "choose an output folder outside it")
    existed = out.is_dir()
    if existed and any(out.iterdir()) and not resume:
        is_dataset = is_depthfill_dataset(out)
        if not overwrite:
            raise InputError(f"{out} is not empty{' (a depthfill dataset)' if is_dataset else ''}: --overwrite "
                             "replaces it" + (", --resume keeps what is complete in it" if _resumable(out) else "")
                             + "; or choose another folder")
        if not is_dataset:
            raise InputError(f"{out} holds files but is not a depthfill dataset (no manifest.json of one): "
                             "--overwrite only replaces datasets; choose another folder")
        foreign = sorted(p.name for p in out.iterdir() if p.name not in DATASET_ENTRIES)
        if foreign:
            raise InputError(f"{out} is a depthfill dataset but also holds {', '.join(foreign[:5])}"
                             f"{' ...' if len(foreign) > 5 else ''}, which --overwrite would delete with it: move "
                             "them out first, or choose another folder")
    return existed


#: What a dataset folder holds (depthfill.data.format): --overwrite deletes a folder holding only these.
DATASET_ENTRIES = frozenset({"color", "raw", "depth", "normals", "boundary", "mask", "manifest.json", "stats.json",
                             "build.json", "mesh.ply"})


def is_depthfill_dataset(folder: Path) -> bool:
    """Whether ``folder`` has a depthfill dataset's manifest.json (one that parses, with its format name), not
    just a file of that name."""
    from ..data.format import FORMAT_NAME

    try:
        return json.loads((Path(folder) / "manifest.json").read_text()).get("format") == FORMAT_NAME
    except (OSError, ValueError, AttributeError):
        return False


def _complete(out: Path, options: dict | None = None) -> bool:
    """Whether ``out`` holds a finished fuse build (its manifest and stats are written last); with ``options``
    (build_fused_dataset's, as --resume would use them), one built with the same: InputError naming those that
    differ (a resumed multi-sequence build would mix datasets of two settings)."""
    done = (out / "manifest.json").is_file() and (out / "stats.json").is_file()
    if not done or options is None:
        return done
    try:
        extra = json.loads((out / "manifest.json").read_text()).get("options", {})
    except (OSError, ValueError):
        return done
    now = {"size": list(options["size"]), "voxel_size": options["voxel_size"], "depth_max": options["depth_max"],
           "trunc_voxels": options["trunc_voxels"], "min_frames": options["min_frames"],
           "align_render": bool(options["align_render"]),
           "crop": list(options["crop"]) if options["crop"] is not None else None}
    differ = [f"{k} {extra[k]} (now {v})" for k, v in now.items() if k in extra and extra[k] != v]
    if differ:
        raise InputError(f"{out} was built with other settings: {', '.join(differ)}; --resume keeps only builds of "
                         "the same settings: give those, or --overwrite to build it again")
    return True


def _resumable(out: Path, *, synth: bool = False) -> bool:
    """Whether --resume can continue ``out``: a synth build's folder (build.json), or (``synth`` False) a
    multi-sequence fuse folder (no manifest of its own)."""
    from ..data.build_synth import BUILD_RECORD

    return (out / BUILD_RECORD).is_file() or (not synth and not (out / "manifest.json").is_file())


def _cleanup_failed(out, existed: bool) -> None:
    """Remove the output folder of a failed build when this run created it (nothing of it is usable)."""
    import shutil

    if not existed and Path(out).is_dir():
        shutil.rmtree(out, ignore_errors=True)


def _require_open3d() -> None:
    """MissingDependency (one line, naming the render extra) before any folder is made or a worker started."""
    from ..render.raycast import _o3d

    _o3d()


def _run_fuse(args) -> int:
    import sys

    _require_open3d()
    options = _fuse_options(args)
    seqs = [Path(d) for d in args.sequence_dir]
    if args.workers < 1:
        raise InputError(f"--workers must be >= 1, got {args.workers}")
    if len(seqs) == 1 and args.engine == "local":  # one sequence, here: as always, errors end the command
        out = Path(args.out_dir)
        if args.resume and _complete(out, options):
            print(f"[make-dataset] {out} is complete already (its manifest and stats are there): nothing to do; "
                  "--overwrite builds it again", file=sys.stderr)
            return 0
        prepare_out_dir(out, overwrite=args.overwrite, inputs=seqs)
        name, err, stats = _fuse_sequence((seqs[0], out, args.frames, args.val_frames, options, not args.quiet),
                                          report_unexpected=False)
        if err:
            raise InputError(err)
        print(json.dumps(stats, indent=1))
        return 0
    # several sequences (or a cluster): one task per sequence, each into OUT_DIR/<sequence folder name>
    if args.engine == "ray":  # before any folder changes
        from ..engines import check_ray

        check_ray(args.address)
    names = [s.resolve().name for s in seqs]
    if len(set(names)) != len(names):
        raise InputError(f"sequence folders must have distinct names (they name the outputs): {names}")
    outs = [Path(args.out_dir) / n for n in names] if len(seqs) > 1 else [Path(args.out_dir)]
    prepare_out_dir(args.out_dir, overwrite=False, resume=True, inputs=seqs)  # the parent: inputs not inside
    bars = not args.quiet and args.engine == "local" and args.workers == 1  # (one process: its bars stay readable)
    jobs = [(s, o, args.frames, args.val_frames, options, bars) for s, o in zip(seqs, outs)
            if not (args.resume and _complete(o, options))]
    for job in jobs:  # each sequence's own folder (the parent holds the others): builds go aside and are put in
        # place whole (build_then_install), so a folder there that is not a complete build is not one of this
        # command's: refused unless empty, replaced only by --overwrite and only when it is a dataset
        prepare_out_dir(job[1], overwrite=args.overwrite)
    skipped = len(seqs) - len(jobs)
    from ..engines import map_jobs

    report, failed = {}, 0
    for i, ok, res in map_jobs(_fuse_sequence, jobs, engine=args.engine, workers=args.workers,
                               address=args.address):
        name, err, stats = res if ok else (str(jobs[i][0]), f"{res} ({type(res).__name__})", None)
        if err:
            failed += 1
            print(f"[make-dataset] {name}: error: {err}", file=sys.stderr)
        else:
            print(f"[make-dataset] {name}: done ({len(report) + 1} of {len(jobs)})", file=sys.stderr)
        report[name] = stats if stats is not None else {"error": err}
    print(json.dumps(report, indent=1))
    print(f"[make-dataset] {len(seqs)} sequence(s): {len(jobs) - failed} done, {skipped} skipped (already done), "
          f"{failed} failed; outputs in {args.out_dir}", file=sys.stderr)
    return 1 if failed else 0


def _run_synth(args) -> int:
    import sys

    from ..data.build_synth import build_synth_dataset
    from ..data.sensor import SENSOR_PRESETS

    _require_open3d()
    size = parse_size(args.size)
    if args.scenes <= 0 or args.views_per_scene <= 0:
        raise InputError("--scenes and --views-per-scene must be positive")
    if args.sensor not in SENSOR_PRESETS:
        raise InputError(f"--sensor must be one of {', '.join(sorted(SENSOR_PRESETS))}, got {args.sensor!r}")
    if args.workers <= 0:
        raise InputError(f"--workers must be positive, got {args.workers}")
    if not 0 <= args.val_scenes < args.scenes:
        raise InputError(f"--val-scenes must be in [0, --scenes), got {args.val_scenes}")
    if args.seed < 0:
        raise InputError(f"--seed must be >= 0, got {args.seed}")
    if args.resume and args.overwrite:
        raise InputError("--resume continues a build, --overwrite starts it over: give one of them")
    out = Path(args.out_dir)
    if args.resume and out.is_dir() and any(out.iterdir()) and not _resumable(out, synth=True):
        raise InputError(f"{out} holds files of no interrupted synth build (no build.json): --resume continues "
                         "one; choose another folder")
    if args.engine == "ray":  # before any folder changes
        from ..engines import check_ray

        check_ray(args.address)
    existed = prepare_out_dir(out, overwrite=args.overwrite, resume=args.resume)

    def build(folder, resume):
        return build_synth_dataset(folder, n_scenes=args.scenes, views_per_scene=args.views_per_scene,
                                   seed=args.seed, size=size, sensor=args.sensor, workers=args.workers,
                                   val_scenes=args.val_scenes, resume=resume, progress=not args.quiet,
                                   engine=args.engine, address=args.address,
                                   photo_textures=args.photo_textures.split(",") if args.photo_textures else None,
                                   photo_fraction=args.photo_fraction, photo_patches=args.photo_patches)

    if existed and any(out.iterdir()) and not args.resume:  # --overwrite: the old dataset stays until the new one is done
        stats = build_then_install(out, lambda folder: build(folder, False))
    else:  # a new folder (or --resume): built in place, so that an interrupted build can be resumed
        try:
            stats = build(out, args.resume)
        except (KeyboardInterrupt, SystemExit):  # Ctrl-C, or a signal a cluster sends (Ray turns SIGTERM into
            # SystemExit): the finished scenes are kept for --resume
            print(f"[make-dataset] interrupted: the scenes finished so far are kept in {out}; the same command with "
                  "--resume continues the build", file=sys.stderr)
            raise
        except BaseException:
            if not args.resume:  # a failed new build removes the folder it created
                _cleanup_failed(out, existed)
            raise
    print(json.dumps(stats, indent=1))
    return 0


EXAMPLES = r"""examples:
  # fuse a TUM sequence into a TSDF mesh and render targets at 320x240 (needs the render extra: open3d)
  depthfill make-dataset fuse ../shared/data/tum-fr1-rpy runs/data/tum-fr1-rpy --size 320x240 --align-render
  # 7-Scenes: register depth into the color camera, hold frames 500-599 out for validation
  depthfill make-dataset fuse ../shared/data/7scenes-redkitchen runs/data/kitchen --rig 7scenes --val-frames 500-599
  # many sequences, one task each, on a Ray cluster (pip install 'depthfill[ray]'): OUT/<sequence name>/
  depthfill make-dataset fuse SEQ1 SEQ2 SEQ3 runs/data/fused --engine ray --address auto --workers 16 --resume
  # 20 procedural scenes x 10 views, reproducible
  depthfill make-dataset synth runs/data/synth --scenes 20 --views-per-scene 10 --seed 0 --val-scenes 2
  # photo-textured rooms, textures cut from two rooms' frames (keep the room you score on out)
  depthfill make-dataset synth runs/data/synth-photo --scenes 40 --views-per-scene 15 --seed 1 --size 320x240 \
      --photo-textures runs/data/tum-fr1-rpy,runs/data/tum-fr3-cabinet
"""


def register(subparsers) -> None:
    import argparse

    p = subparsers.add_parser("make-dataset", help="build training data (fused real sequences or synthetic scenes)",
                              description="Build a depth-completion dataset in depthfill's on-disk format.",
                              formatter_class=argparse.RawDescriptionHelpFormatter, epilog=EXAMPLES)
    sub = p.add_subparsers(dest="mode", metavar="MODE")
    p.set_defaults(func=lambda args: (p.print_help(), 2)[1])

    f = sub.add_parser("fuse", help="fuse a posed RGB-D sequence (7-Scenes / TUM layout) and render it back",
                       formatter_class=argparse.RawDescriptionHelpFormatter, epilog=EXAMPLES)
    f.add_argument("sequence_dir", nargs="+",
                   help="sequence folder (7-Scenes frame-NNNNNN.* files, or TUM rgb.txt/depth.txt); several: one "
                        "task each, written to OUT_DIR/<folder name>")
    f.add_argument("out_dir", help="output dataset folder")
    f.add_argument("--size", default="320x240", help="output WIDTHxHEIGHT (default 320x240)")
    f.add_argument("--voxel", type=float, default=0.01, help="TSDF voxel size in metres (default 0.01)")
    f.add_argument("--trunc", type=float, default=8.0,
                   help="TSDF truncation in voxels (default 8); smaller bleeds less past occluding contours")
    f.add_argument("--align-render", action="store_true",
                   help="shift each frame's render (<= 3 px, a small camera rotation) so that its occluding contours "
                        "line up with the frame's raw depth: corrects per-frame pose errors (default off)")
    f.add_argument("--depth-max", type=float, default=4.0, help="fuse raw depth up to this many metres (default 4)")
    f.add_argument("--depth-scale", type=float, default=None,
                   help="units per metre of the depth files (default: the layout's: 1000 for 7-Scenes' mm, 5000 "
                        "for TUM's); a median observed depth out of an RGB-D sensor's range is warned with the "
                        "likely scale")
    f.add_argument("--frames", default=None, help="frames to use: 'all' (default), '0-499', '0:600:2', '1,5,9' "
                   "(positions in the sequence's frame list, 0 = its first frame; not file numbers)")
    f.add_argument("--val-frames", default=None, help="frames of the val split (default none), same syntax; they "
                   "must be among --frames (and are fused into the mesh with the others)")
    f.add_argument("--min-frames", type=int, default=2,
                   help="keep surface seen in at least this many frames (default 2)")
    f.add_argument("--no-mesh", action="store_true", help="do not write mesh.ply")
    f.add_argument("--rig", default=None,
                   help="color/depth rig for unregistered sequences: a bundled name (7scenes) or a rig JSON from "
                        "`depthfill calibrate-rig`; outputs are then rendered in the color camera's frame ('none': "
                        "no rig, as without the flag)")
    f.add_argument("--crop", default=None,
                   help="LEFT,TOP,WIDTH,HEIGHT box of the native (color) image to keep before resizing, or 'rig' "
                        "for the rig's common view (the part the depth camera sees)")
    f.add_argument("--quiet", action="store_true", help="no progress bars")
    f.add_argument("--workers", type=int, default=1, help="sequences fused at once (default 1)")
    f.add_argument("--resume", action="store_true",
                   help="several sequences: skip those whose OUT_DIR/<name> already holds manifest.json and stats.json")
    f.add_argument("--overwrite", action="store_true",
                   help="replace an existing dataset in the output folder (default: a non-empty folder is an error)")
    _engine_flags(f)
    f.set_defaults(func=_run_fuse)

    s = sub.add_parser("synth", help="render procedural indoor scenes with a simulated depth sensor",
                       formatter_class=argparse.RawDescriptionHelpFormatter, epilog=EXAMPLES)
    s.add_argument("out_dir", help="output dataset folder")
    s.add_argument("--scenes", type=int, required=True, help="number of scenes")
    s.add_argument("--views-per-scene", type=int, required=True, help="camera views per scene")
    s.add_argument("--seed", type=int, required=True, help="master random seed (same seed, same files)")
    s.add_argument("--size", default="320x256", help="output WIDTHxHEIGHT (default 320x256)")
    s.add_argument("--sensor", default="kinect-v1", help="sensor preset: kinect-v1 (default), realsense-d4xx, structure")
    s.add_argument("--workers", type=int, default=2, help="processes (default 2)")
    s.add_argument("--val-scenes", type=int, default=0, help="the last this many scenes form the val split (default 0)")
    s.add_argument("--resume", action="store_true",
                   help="keep the scenes already complete in OUT_DIR (an interrupted run with the same arguments)")
    s.add_argument("--overwrite", action="store_true",
                   help="replace an existing dataset in OUT_DIR (default: a non-empty folder is an error)")
    s.add_argument("--photo-textures", metavar="DIR[,DIR...]", default=None,
                   help="folders of real color frames (or depthfill datasets) to cut photo textures from; never "
                        "the frames of a room a model will be scored on (default: procedural textures only)")
    s.add_argument("--photo-fraction", type=float, default=0.6,
                   help="probability that an object wears a photo texture (default 0.6)")
    s.add_argument("--photo-patches", type=int, default=256, help="number of 64x64 patches cut (default 256)")
    s.add_argument("--quiet", action="store_true", help="no progress bars")
    _engine_flags(s)
    s.set_defaults(func=_run_synth)


def _engine_flags(p) -> None:
    p.add_argument("--engine", default="local", choices=("local", "ray"),
                   help="local: --workers processes here (default); ray: --workers Ray actors, one task per "
                        "sequence/scene, on the cluster at --address (needs pip install 'depthfill[ray]')")
    p.add_argument("--address", default=None,
                   help="--engine ray: the Ray cluster to join ('auto', HOST:6379); default: a local one")
