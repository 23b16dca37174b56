"""The benchmark's methods: a spec string (``BASE[:key=value]...``) -> :class:`MethodSpec` -> a loaded callable.

See :mod:`depthfill.eval.runner` for the spec syntax and what each base runs. Every method that solves goes
through :func:`depthfill.pipeline.complete_from_cues` (via :func:`depthfill.pipeline.complete` or
:class:`depthfill.eval.networks.NetworkMethod`).
"""
from __future__ import annotations

import dataclasses
import enum
import re
from pathlib import Path
from typing import Callable

import numpy as np

from ..errors import InputError
from ..pipeline import FCN_CHECKPOINT, anchored, complete, load_predictor
from ..types import Cues
from .networks import MethodOutput, Representation


class Base(enum.StrEnum):
    """The method bases that are not baselines (the baselines are named by depthfill.baselines.BASELINES)."""

    OURS = "ours"
    """The full method, :func:`depthfill.pipeline.complete`."""
    NET = "net"
    """Any depthfill checkpoint, completed according to its heads (depthfill.eval.networks)."""
    FCN = "fcn"
    """The FCN depth->depth baseline: a ``net`` with depth input and a depth head (default: the bundled one)."""
    ORACLE = "oracle"
    """Our pipeline fed the dataset's *true* normals and boundary labels instead of the network's: an upper bound
    of the method (what a perfect network would give), not a result of it. The true normals come from the same
    mesh as the ground-truth depth, so this row says nothing about how good the trained network is."""
    FILES = "files"
    """Predictions made elsewhere (your own method): ``files:dir=PATH`` reads one file per frame, PATH/NAME.npy
    (float metres, or integers in ``scale=`` units per metre), .png / .pgm / .tif (16-bit, ``scale=`` units per
    metre, default 4000: the benchmark's own files), or .exr / .pfm (float metres); see
    :func:`read_prediction_file`."""


RUNNER_KEYS = ("keep", "seed", "name", "estimation")
OURS, NET, FCN, ORACLE, FILES = Base.OURS, Base.NET, Base.FCN, Base.ORACLE, Base.FILES
FILES_OPTIONS = ("dir", "scale")
PATH_OPTIONS = ("dir", "ckpt", "checkpoint", "model", "boundary_ckpt")
"""Options that name files or folders: kept as text (not read as numbers or booleans)."""
FILES_SUFFIXES = (".npy", ".png", ".pgm", ".tif", ".tiff", ".exr", ".pfm")
FILES_DEFAULT_SCALE = 4000.0
"""Units per metre of integer prediction files read by ``files:`` without ``scale=`` (the benchmark's own
PNGs and the original release's)."""
UNIT_RATIO_RANGE = (0.85, 1.15)
"""A prediction whose median ratio to the sensor's raw depth on the observed pixels lies outside this range is
in another unit or scale (a millimetre file read as metres is 1000x, one read at 4000 per metre 0.25x, a TUM
file at 5000 per metre read at 4000 1.25x); a completion keeps the observed depth within a few percent."""
FCN_TRAIN_COMMAND = "depthfill train configs/train/ablation/fcn_depth.yaml"
"""How the bundled FCN (depthfill/assets/models/fcn_depth.pt, :data:`depthfill.pipeline.FCN_CHECKPOINT`) is
trained."""
ESTIMATION_ANCHOR_M = 3.0
"""Depth (m) at which the depth-estimation setting fixes the centre pixel in the solve (the paper's 3 m)."""


def method_names() -> tuple[str, ...]:
    """The method bases a spec may name: "ours", the baselines, "fcn", "net", "oracle" and "files"."""
    from ..baselines import BASELINES

    return (Base.OURS, *BASELINES, Base.FCN, Base.NET, Base.ORACLE, Base.FILES)


def _parse_value(text: str):
    low = text.strip().lower()
    if low in ("true", "yes", "on"):
        return True
    if low in ("false", "no", "off"):
        return False
    if low in ("none", "null"):
        return None
    for cast in (int, float):
        try:
            return cast(text)
        except ValueError:
            pass
    return text


def _format_value(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    return str(value)


@dataclasses.dataclass(frozen=True)
class MethodSpec:
    """A method with its options and input transform, as named on the command line.

    Attributes:
        base: "ours", a baseline, "fcn", "net", "oracle" or "files" (see :func:`method_names`).
        options: keyword options passed to the method (sorted tuple of (key, value) pairs).
        keep: feed only this many random raw pixels per frame (None = all raw pixels).
        seed: seed of the ``keep`` draw and of the estimation setting's alignment pixel.
        name: folder / table name replacing the one made from base and options (None = made from them).
        estimation: the depth-estimation setting (no raw depth in, scale-aligned at one pixel for scoring).
    """

    base: str
    options: tuple[tuple[str, object], ...] = ()
    keep: int | None = None
    seed: int = 0
    name: str | None = None
    estimation: bool = False

    @classmethod
    def parse(cls, spec: str) -> "MethodSpec":
        """Parse ``BASE[:key=value]...``; InputError for an unknown base (listing the valid ones)."""
        if not isinstance(spec, str) or not spec.strip():
            raise InputError(f"method spec must be a non-empty string, got {spec!r}")
        parts = spec.strip().split(":")
        base = parts[0].strip()
        valid = method_names()
        if base not in valid:
            raise InputError(f"unknown method {base!r}; valid methods: {', '.join(valid)} "
                             "(options as METHOD:key=value, e.g. ours:occlusion_weighting=false)")
        options: dict[str, object] = {}
        keep, seed, name, estimation = None, 0, None, False
        for part in parts[1:]:
            if "=" not in part:
                raise InputError(f"method spec {spec!r}: option {part!r} is not key=value")
            key, _, text = part.partition("=")
            key = key.strip()
            if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", key):
                raise InputError(f"method spec {spec!r}: bad option name {key!r}")
            value = text.strip() if key in PATH_OPTIONS else _parse_value(text)  # (dir=001 is a folder)
            if key == "keep":
                if text.strip().lower() == "all":
                    keep = None
                    continue
                if not isinstance(value, int) or isinstance(value, bool) or value < 1:
                    raise InputError(f"method spec {spec!r}: keep must be a positive integer or 'all'")
                keep = value
            elif key == "seed":
                if not isinstance(value, int) or isinstance(value, bool) or value < 0:
                    raise InputError(f"method spec {spec!r}: seed must be a whole number >= 0")
                seed = value
            elif key == "name":
                name = text.strip()
                if not re.fullmatch(r"[A-Za-z0-9_.+-]+", name):
                    raise InputError(f"method spec {spec!r}: name must use only letters, digits and _ . + -")
            elif key == "estimation":
                if not isinstance(value, bool):
                    raise InputError(f"method spec {spec!r}: estimation must be true or false")
                estimation = value
            else:
                options[key] = value
        if base in (NET,) and "ckpt" not in options:
            raise InputError(f"method spec {spec!r}: net needs its checkpoint, net:ckpt=PATH")
        if base == FILES and keep is not None:
            raise InputError(f"method spec {spec!r}: keep= feeds a method N raw pixels; files were made elsewhere "
                             "(make them from N pixels yourself and name the run, e.g. name=mine_keep-200)")
        if base == FILES and "dir" not in options:
            raise InputError(f"method spec {spec!r}: files needs the folder of your predictions, files:dir=PATH "
                             "(one file per frame, named as the dataset's frames)")
        return cls(base, tuple(sorted(options.items())), keep, seed, name, estimation)

    @property
    def _seeded(self) -> bool:
        return bool(self.seed) and (self.keep is not None or self.estimation)

    def _settings(self) -> list[tuple[str, str]]:
        """The settings after the options, as (key, value), where they apply: keep, estimation, seed."""
        out = [("keep", str(self.keep))] if self.keep is not None else []
        if self.estimation:
            out.append(("estimation", "true"))
        if self._seeded:
            out.append(("seed", str(self.seed)))
        return out

    @property
    def label(self) -> str:
        """Folder name and table row name: ``name`` or ``base`` then ``_key-value`` for each option, then
        ``_keep-N``, ``_estimation`` and ``_seed-S`` where they apply."""
        parts = [self.name] if self.name else [self.base] + [f"{k}-{_format_value(v)}" for k, v in self.options]
        parts += [k if k == "estimation" else f"{k}-{v}" for k, v in self._settings()]
        return re.sub(r"[^A-Za-z0-9_.+-]", "_", "_".join(parts))

    @property
    def spec(self) -> str:
        """The canonical spec string (parses back to this MethodSpec)."""
        parts = [self.base] + [f"{k}={_format_value(v)}" for k, v in self.options]
        parts += [f"{k}={v}" for k, v in self._settings()] + ([f"name={self.name}"] if self.name else [])
        return ":".join(parts)

    def to_dict(self) -> dict:
        d = {"spec": self.spec, "label": self.label, "base": self.base, "options": dict(self.options),
             "keep": self.keep, "seed": self.seed}
        # only when set: records written before these keys existed stay equal (resume keeps working)
        if self.name:
            d["name"] = self.name
        if self.estimation:
            d["estimation"] = True
        return d


def as_spec(method) -> MethodSpec:
    return method if isinstance(method, MethodSpec) else MethodSpec.parse(method)


Method = Callable[[np.ndarray, np.ndarray, object], "np.ndarray | MethodOutput"]
"""A loaded method: (color (H, W, 3) uint8, raw (H, W) float32 m, intrinsics) -> (H, W) float32 metres, or a
:class:`depthfill.eval.networks.MethodOutput` (depth and normals). A callable with ``wants_sample = True`` is
called with ``sample=`` (the dataset sample dict) as well."""

def oracle_cues(sample: dict) -> Cues:
    """The oracle's cues: a sample's true normals ((H, W, 3), OpenCV frame) and its boundary labels (H, W) in
    {0 none, 1 occlusion, 2 crease} as one-hot probabilities (H, W, 3)."""
    normals = np.asarray(sample["normals"], np.float32)
    labels = np.asarray(sample["boundary"])
    probs = np.stack([labels == k for k in (0, 1, 2)], axis=-1).astype(np.float32)
    return Cues(normals=normals, boundary_probs=probs)


def check_prediction_units(depth: np.ndarray, raw: np.ndarray, *, where: str, scale: float | None = None,
                           min_pixels: int = 100) -> None:
    """InputError when a prediction is in another unit than the raw depth: its median ratio to the raw depth
    over the pixels where both are positive lies outside :data:`UNIT_RATIO_RANGE` (no check with fewer than
    ``min_pixels`` such pixels). ``scale``: the units per metre an integer file was read with (the message
    then names the one that fits); None for float metres.

    Args:
        depth: (H, W) predicted metres; raw: (H, W) the sensor's metres, 0 = missing.
        where: the file or frame, for the message.
    """
    m = (np.asarray(raw) > 0) & (np.asarray(depth) > 0)
    if int(m.sum()) < min_pixels:
        return
    r = float(np.median(np.asarray(depth, np.float64)[m] / np.asarray(raw, np.float64)[m]))
    lo, hi = UNIT_RATIO_RANGE
    if lo <= r <= hi:
        return
    if scale is not None:
        fix = f"read at {scale:g} units per metre; scale={scale * r:.4g} would fit (1000 = mm, 4000, 5000 = TUM)"
    else:
        fix = ("float files must hold metres" + (" (these look like millimetres: divide by 1000)"
                                                 if 500 < r < 2000 else ""))
    raise InputError(f"{where}: the prediction is {r:.4g}x the sensor's depth on the pixels it observed (median): "
                     f"another unit? {fix}")


def _prediction_path(folder: Path, name: str) -> Path:
    """FOLDER/NAME.EXT, the one file of frame ``name`` with an extension of :data:`FILES_SUFFIXES`."""
    found = [folder / f"{name}{s}" for s in FILES_SUFFIXES if (folder / f"{name}{s}").is_file()]
    if not found:
        raise InputError(f"{folder}: no prediction for frame {name} (looked for {name} with "
                         f"{' / '.join(FILES_SUFFIXES)})")
    if len(found) > 1:
        raise InputError(f"{folder}: frame {name} has {len(found)} prediction files "
                         f"({', '.join(p.name for p in found)}): keep one")
    return found[0]


def read_prediction_file(folder, name: str, *, scale: float = FILES_DEFAULT_SCALE) -> np.ndarray:
    """One frame's prediction made elsewhere: FOLDER/NAME with one of :data:`FILES_SUFFIXES` (exactly one).

    Args:
        folder: the folder of your method's predictions.
        name: the dataset frame's name (e.g. "frame-000012").
        scale: units per metre of integer files (.png / .pgm / .tif, integer .npy); float files are metres.

    Returns:
        (H, W) float32 metres, every value finite and >= 0 (0 scores as the original's missing prediction).

    Raises:
        InputError: no file or several for the frame, an unreadable file, non-finite or negative values, depths
            beyond [0.1 mm, 10 km] (read_depth's unit check).
    """
    from ..io import read_depth

    path = _prediction_path(Path(folder), name)
    if path.suffix == ".npy":
        load_finite_npy(path, nonfinite=" (NaN / inf): a completion predicts every pixel (write 0 where yours has "
                                        "none: it scores as a miss)")
    return read_depth(path, scale=scale, invalid_value=None)


def load_finite_npy(path, *, unreadable: str = "", nonfinite: str = "") -> np.ndarray:
    """A prediction .npy as stored (no pickles), InputError naming the file when it cannot be read or holds NaN / inf
    floats; ``unreadable`` / ``nonfinite`` end those messages (what to do about it)."""
    try:
        data = np.load(path, allow_pickle=False)
    except (OSError, ValueError, EOFError) as exc:
        raise InputError(f"{path}: not a readable .npy array ({exc}){unreadable}") from None
    if data.dtype.kind == "f" and not np.all(np.isfinite(data)):
        raise InputError(f"{path}: {int((~np.isfinite(data)).sum())} non-finite values{nonfinite}")
    return data


def _estimation_defaults(options: dict) -> dict:
    """The solve's options in the depth-estimation setting: the 3 m centre anchor and no bound on the range
    of the (single, made-up) observed depth; the spec's own values win."""
    out = {"anchor_depth": ESTIMATION_ANCHOR_M, "bound_margin": None}
    out.update(options)
    return out


def ours_checkpoint(spec: MethodSpec) -> Path:
    """The network file an "ours" spec loads: ``checkpoint=`` (or ``model=``, complete()'s name for it; a path or a
    bundled network's name, "compact" / "fast"), else the bundled default; InputError for both, or a folder."""
    from ..model.bundled import resolve_checkpoint

    opts = dict(spec.options)
    if "checkpoint" in opts and "model" in opts:
        raise InputError(f"method {spec.spec!r}: checkpoint= and model= name the same thing: give one")
    name = opts.get("checkpoint", opts.get("model"))
    path = resolve_checkpoint(None if name is None else str(name))
    if Path(path).is_dir():
        raise InputError(f"method {spec.label!r}: its network {path} is a folder, not a checkpoint file (a training "
                         "run's folder holds model.pt)")
    return Path(path)


def _network_checkpoint(spec: MethodSpec) -> Path:
    opts = dict(spec.options)
    if spec.base == FCN:
        return Path(str(opts.get("ckpt", FCN_CHECKPOINT)))
    return Path(str(opts["ckpt"]))


def load_network_method(spec, *, predictor=None):
    """The :class:`~depthfill.eval.networks.NetworkMethod` of a ``net:`` or ``fcn`` spec (``predictor``
    replaces the checkpoint's network, for tests). "fcn" must read depth only and have a depth head."""
    from ..model import Predictor
    from .networks import NetworkMethod, check_network

    spec = as_spec(spec)
    options = dict(spec.options)
    path = _network_checkpoint(spec)
    for key in ("ckpt",):
        options.pop(key, None)
    device = str(options.pop("device", "cpu"))
    boundary_ckpt = options.pop("boundary_ckpt", None)
    if predictor is None:
        predictor = Predictor.load(path, device=device)
    boundary_predictor = None
    if boundary_ckpt is not None:
        boundary_predictor = Predictor.load(str(boundary_ckpt), device=device)
        check_network(boundary_predictor.config, outputs=("boundaries",), what="boundary_ckpt",
                      path=boundary_ckpt)
    if spec.base == FCN:
        check_network(predictor.config, inputs=("depth",), outputs=("depth",), what="the fcn network",
                      path=path)
        options.setdefault("representation", Representation.D)
        if options["representation"] != Representation.D:
            raise InputError("fcn is the depth->depth network used directly: representation must be D")
    if spec.estimation:
        options = _estimation_defaults(options)
    representation = options.pop("representation", Representation.AUTO)
    occlusion_weighting = options.pop("occlusion_weighting", True)
    if representation == Representation.D or (representation == Representation.AUTO and not
                                 ({"normals", "derivatives"} & set(predictor.config.outputs))):
        options.pop("anchor_depth", None)      # the direct depth is used as is: no solve, no anchor
        options.pop("bound_margin", None)
    anchor = options.pop("anchor_depth", None)
    return NetworkMethod(predictor, representation=representation, occlusion_weighting=occlusion_weighting,
                         boundary_predictor=boundary_predictor, anchor_depth=anchor, **options)


def load_method(method, *, predictor=None) -> Method:
    """Make the callable of a spec; "ours", "net" and "fcn" load their network once here (``predictor``
    overrides that).

    Options of "ours" go to :func:`depthfill.pipeline.complete`, except ``checkpoint=PATH`` (the network to
    load, default: the bundled model) and ``device=...``. In the estimation setting every method gets an
    empty raw depth from :func:`predict`; see the module docstring for what each method does with it.
    """
    spec = as_spec(method)
    options = dict(spec.options)
    if spec.base == OURS:
        options.pop("checkpoint", None)
        options.pop("model", None)
        device = options.pop("device", "cpu")
        if predictor is None:
            predictor = load_predictor(str(ours_checkpoint(spec)), device=str(device))
        if spec.estimation:
            options = _estimation_defaults(options)

        def run_ours(color, raw, intrinsics):
            c = complete(color, raw, intrinsics, method=OURS, predictor=predictor, **options)
            return MethodOutput(c.depth, c.normals)

        return run_ours
    if spec.base in (NET, FCN):
        return load_network_method(spec, predictor=predictor)
    if spec.base == ORACLE:
        if spec.estimation:
            options = _estimation_defaults(options)

        def run_oracle(color, raw, intrinsics, *, sample):
            return complete(color, raw, intrinsics, method=OURS, cues=oracle_cues(sample), **options).depth

        run_oracle.wants_sample = True
        return run_oracle
    from ..baselines import get_baseline

    if spec.base == FILES:
        folder, scale = Path(str(options["dir"])), float(options.get("scale", FILES_DEFAULT_SCALE))

        def run_files(color, raw, intrinsics, *, sample):
            depth = read_prediction_file(folder, sample["name"], scale=scale)
            if depth.shape != np.shape(raw):
                raise InputError(f"{folder}: frame {sample['name']}'s prediction is {depth.shape[1]}x"
                                 f"{depth.shape[0]}, the frame {np.shape(raw)[1]}x{np.shape(raw)[0]}")
            if not spec.estimation:  # (estimated depth has its own scale: aligned at scoring)
                path = _prediction_path(folder, sample["name"])
                check_prediction_units(depth, sample["depth_raw"], where=str(path),
                                       scale=None if _holds_floats(path) else scale)
            return depth

        run_files.wants_sample = True
        run_files.external = True  # read, not run: re-read on every predict step, no timings
        return run_files
    fill = get_baseline(spec.base)
    anchor = ESTIMATION_ANCHOR_M if spec.estimation else None

    def run_baseline(color, raw, intrinsics):
        if anchor is not None:
            raw = anchored(raw, anchor)
        return fill(color, raw, intrinsics, **options)

    return run_baseline


def _holds_floats(path: Path) -> bool:
    """Whether a prediction file holds float metres (.exr / .pfm, float .npy / .tif) rather than integer units."""
    if path.suffix in (".exr", ".pfm"):
        return True
    if path.suffix == ".npy":
        return bool(np.issubdtype(np.load(path, mmap_mode="r", allow_pickle=False).dtype, np.floating))
    if path.suffix in (".tif", ".tiff"):
        import cv2

        img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
        return img is not None and bool(np.issubdtype(img.dtype, np.floating))
    return False


def _check_option_names(spec: MethodSpec) -> None:
    """InputError naming the valid options when a spec's option is not a keyword of what it runs (complete() for
    "ours" and "oracle", the baseline's fill function for a baseline); "net" and "fcn" check their own."""
    import inspect

    if spec.base in (NET, FCN) or not spec.options:
        return
    if spec.base == FILES:
        unknown = sorted(k for k, _ in spec.options if k not in FILES_OPTIONS)
        if unknown:
            raise InputError(f"method {spec.spec!r}: unknown option(s) {', '.join(unknown)}; files' options: "
                             f"{', '.join(FILES_OPTIONS)} (and keep, seed, name, estimation)")
        return
    if spec.base in (OURS, ORACLE):
        target, extra = complete, {"checkpoint", "model", "device"} if spec.base == OURS else set()
        skip = {"color", "raw_depth", "intrinsics", "method", "predictor", "cues", "model"}
    else:
        from ..baselines import get_baseline

        target, extra, skip = get_baseline(spec.base), set(), {"color", "raw", "raw_depth", "intrinsics"}
    params = inspect.signature(target).parameters
    if any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params.values()):
        return
    valid = sorted((set(params) - skip) | extra)
    unknown = sorted(k for k, _ in spec.options if k not in valid)
    if unknown:
        raise InputError(f"method {spec.spec!r}: unknown option(s) {', '.join(unknown)}; {spec.base}'s options: "
                         f"{', '.join(valid) or 'none'} (and keep, seed, name, estimation)")


def check_available(method, *, out=None) -> None:
    """Fail early (InputError) when a method cannot run here: "ours", "net" or "fcn" given a network file
    that does not exist (the message of "fcn" names the command that trains one; without ``ckpt=`` it uses the
    bundled FCN), or a network without the heads the method needs; "files" given a folder that is not there, or
    that lies in its own folder of the benchmark ``out`` (which the predict step rewrites)."""
    spec = as_spec(method)
    _check_option_names(spec)
    if spec.base == FILES:
        opts = dict(spec.options)
        folder = Path(str(opts["dir"]))
        if not folder.is_dir():
            raise InputError(f"method {spec.label!r}: its folder of predictions {folder} does not exist")
        if out is not None:
            mdir = (Path(out) / spec.label).resolve()  # (predict.method_dir; not imported: predict imports this)
            if folder.resolve() == mdir or folder.resolve().is_relative_to(mdir):
                raise InputError(f"method {spec.label!r}: dir={folder} is inside its own benchmark folder {mdir}, "
                                 "which the predict step rewrites: copy the files elsewhere first")
        scale = opts.get("scale", FILES_DEFAULT_SCALE)
        if isinstance(scale, bool) or not isinstance(scale, (int, float)) or not (np.isfinite(scale) and scale > 0):
            raise InputError(f"method {spec.label!r}: scale must be the units per metre of integer files "
                             f"(finite > 0; 1000 = mm), got {scale!r}")
        return
    if spec.base == OURS:
        ours_checkpoint(spec)  # (a missing file, a folder, both names: one line)
        return
    if spec.base not in (NET, FCN):
        return
    from ..model import ModelConfig
    from ..model.checkpoint import read_checkpoint
    from .networks import check_network, resolve_representation

    opts = dict(spec.options)
    path = _network_checkpoint(spec)
    if not path.is_file():
        if spec.base == FCN:
            raise InputError(f"method {spec.label!r} needs the FCN depth->depth network {path}, which does not "
                             f"exist: train one with `{FCN_TRAIN_COMMAND}`, or leave ckpt= out for the bundled "
                             f"{FCN_CHECKPOINT.name}")
        raise InputError(f"method {spec.label!r} needs its network {path}, which does not exist")
    config = ModelConfig.from_dict(read_checkpoint(path)["config"])
    if spec.base == FCN:
        check_network(config, inputs=("depth",), outputs=("depth",), what="the fcn network", path=path)
    else:
        resolve_representation(config.outputs, str(opts.get("representation", "auto")))
    if opts.get("boundary_ckpt") is not None:
        bpath = Path(str(opts["boundary_ckpt"]))
        if not bpath.is_file():
            raise InputError(f"method {spec.label!r} needs its boundary network {bpath}, which does not exist")
        check_network(ModelConfig.from_dict(read_checkpoint(bpath)["config"]), outputs=("boundaries",),
                      what="boundary_ckpt", path=bpath)
