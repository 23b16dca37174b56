"""The benchmark runner: predict, save and score as separate steps (the Marigold habit).

Layout of a benchmark folder ``OUT``::

    OUT/METHOD/method.json      what made the predictions (method, options, dataset, split, file format)
    OUT/METHOD/pred/NAME.png    one prediction per frame: uint16 PNG, 4000 per metre (the original's format),
                                or NAME.npy (float32 metres) with ``fmt="npy"``
    OUT/METHOD/normals/NAME.png the method's normals, when it predicts them (ours, net: with a normal head):
                                16-bit PNG of depthfill.io.write_normals_png (the dataset's format)
    OUT/METHOD/timings.csv      wall and CPU seconds of the method on each frame, input pixels (appended as
                                frames are predicted; CPU time is the robust number on a shared machine)
    OUT/METHOD/per_frame.csv    the score step: one row per frame and pixel subset
    OUT/METHOD/summary.json     the score step: metrics pooled over all frames (both protocols), timing,
                                normal metrics when normals were saved
    OUT/METHOD/normals_per_frame.csv  the score step: normal metrics per frame and pixel subset
    OUT/METHOD/estimation.csv   the score step of the depth-estimation setting: the alignment pixel and scale

``predict`` skips frames whose prediction file exists (resumable; files are written atomically), and refuses
to mix predictions made with other settings in one folder. ``score`` reads only the saved predictions and
the dataset; it never runs a method.

Methods are named by a *spec*: ``BASE`` or ``BASE:key=value:key=value``, where BASE is

- ``ours``: the full method, :func:`depthfill.pipeline.complete` (``checkpoint=PATH``, default the bundled
  network); ``ours:occlusion_weighting=false`` is the no-boundary-weighting ablation;
- a baseline of :mod:`depthfill.baselines` (smooth, bilateral, fast_bilateral, tgv, garcia, pde);
- ``net``: any depthfill checkpoint, ``net:ckpt=PATH``, completed according to its inputs and heads
  (:mod:`depthfill.eval.networks`: normals -> the solve, derivatives -> the solve with derivatives, depth ->
  used directly); options ``representation=auto|N|DD|N+DD|D``, ``occlusion_weighting=false``,
  ``boundary_ckpt=PATH`` (boundary weights from another network), ``device=``, and the solve's options;
- ``fcn``: the FCN depth->depth baseline, a ``net`` with depth input and a depth head (``ckpt=``, default
  ``runs/train/fcn_depth/model.pt``, trained by ``depthfill train configs/train/ablation/fcn_depth.yaml``);
- ``oracle``: our pipeline fed the dataset's true normals and boundaries: an upper bound, not a result;

and the other keys are keyword options of that method. Four keys belong to the runner: ``keep=N`` feeds the
method only N random raw pixels of each frame (the sparse-depth experiment; the pixels are drawn from the
frame's name and ``seed``, so every method gets the same ones), ``seed=S``, ``name=LABEL`` (the folder and
table name, in place of the one made from the options, e.g. for long checkpoint paths) and
``estimation=true``, the paper's depth-estimation setting (Table 4): the method gets no raw depth; methods
that solve (ours, net with normals or derivatives, oracle) fix the centre pixel at 3 m
(``anchor_depth=3.0``, and no bound on the observed range, ``bound_margin=None``, unless the spec sets
them), baselines get that single pixel as their raw depth, a color->depth network is used as is; at the
score step every prediction is scaled to match the truth at one random pixel of the frame (drawn from the
frame's name and ``seed``, so the same pixel for every method). Values ``true``/``false`` become booleans,
numbers become int/float.

Scoring uses the dataset's raw depth for the subsets, also for ``keep=N`` and ``estimation``: "observed" /
"unobserved" are the pixels the *sensor* saw / missed, so the evaluated pixel sets are the same for every
method and setting. Normal metrics (mean / median angle, % under 11.25 / 22.5 / 30 degrees) are scored
against the dataset's normals on the same subsets, for methods that saved normals.
"""
from __future__ import annotations

import csv
import dataclasses
import json
import math
import re
import time
import zlib
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from ..errors import InputError
from ..io.atomic import atomic_open, write_text
from .metrics import (NORMAL_THRESHOLDS_DEG, ORIGINAL_DELTA_THRESHOLDS, SUBSETS, DepthMetricsAccumulator,
                      NormalMetricsAccumulator, subset_mask)
from .networks import MethodOutput

DEPTH_SCALE = 4000.0
"""Stored units per metre of the prediction PNGs (the original's files)."""

FORMATS = ("png", "npy")
RUNNER_KEYS = ("keep", "seed", "name", "estimation")
OURS = "ours"
NET = "net"
FCN = "fcn"
FCN_CHECKPOINT = Path("runs/train/fcn_depth/model.pt")
"""Default network of the ``fcn`` baseline (relative to the current directory, the repository root)."""
FCN_TRAIN_COMMAND = "depthfill train configs/train/ablation/fcn_depth.yaml"
ESTIMATION_ANCHOR_M = 3.0
"""Depth (m) at which the depth-estimation setting fixes the centre pixel in the solve (the paper's 3 m)."""
ORACLE = "oracle"
"""Our pipeline fed the dataset's *true* normals and boundary labels instead of the network's: an upper bound
of the method (what a perfect network would give), not a result of it. The true normals come from the same
mesh as the ground-truth depth, so this row says nothing about how good the trained network is."""

PROTOCOL_NOTE = (
    "Paper protocol (evalDepth.m): pixels pooled over all frames; rel = median |D-G|/G; rmse_median = "
    "sqrt(median (D-G)^2) (the paper's 'RMSE', a root-MEDIAN); delta_t = % of pixels with max(D/G, G/D) < t. "
    "Later protocol (Huang et al. 2019 and after): rmse = true root-mean-square error (m), mae (m), "
    "rel_mean = mean |D-G|/G. Subsets: all = G > 0; observed = G > 0 and raw > 0; unobserved = G > 0 and "
    "raw = 0 (the paper's tables).")


# --------------------------------------------------------------------------------------------- methods
def method_names() -> tuple[str, ...]:
    """The method bases a spec may name: "ours", the baselines, "fcn", "net" and "oracle"."""
    from ..baselines import BASELINES

    return (OURS, *BASELINES, FCN, NET, ORACLE)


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
        base: "ours", a baseline, "fcn", "net" or "oracle" (see :func:`method_names`).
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
            value = _parse_value(text)
            if key == "keep":
                if text.strip().lower() == "all":
                    keep = None
                    continue
                if not isinstance(value, int) or isinstance(value, bool) or value < 1:
                    raise InputError(f"method spec {spec!r}: keep must be a positive integer or 'all'")
                keep = value
            elif key == "seed":
                if not isinstance(value, int) or isinstance(value, bool):
                    raise InputError(f"method spec {spec!r}: seed must be an integer")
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
        return cls(base, tuple(sorted(options.items())), keep, seed, name, estimation)

    @property
    def _seeded(self) -> bool:
        return bool(self.seed) and (self.keep is not None or self.estimation)

    @property
    def label(self) -> str:
        """Folder name and table row name: ``name`` or ``base`` then ``_key-value`` for each option, then
        ``_keep-N``, ``_estimation`` and ``_seed-S`` where they apply."""
        parts = [self.name] if self.name else [self.base] + [f"{k}-{_format_value(v)}" for k, v in self.options]
        if self.keep is not None:
            parts.append(f"keep-{self.keep}")
        if self.estimation:
            parts.append("estimation")
        if self._seeded:
            parts.append(f"seed-{self.seed}")
        return re.sub(r"[^A-Za-z0-9_.+-]", "_", "_".join(parts))

    @property
    def spec(self) -> str:
        """The canonical spec string (parses back to this MethodSpec)."""
        parts = [self.base] + [f"{k}={_format_value(v)}" for k, v in self.options]
        if self.keep is not None:
            parts.append(f"keep={self.keep}")
        if self.estimation:
            parts.append("estimation=true")
        if self._seeded:
            parts.append(f"seed={self.seed}")
        if self.name:
            parts.append(f"name={self.name}")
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

class _OraclePredictor:
    """Stands in for the network: returns the current sample's true normals and one-hot boundary labels."""

    def __init__(self):
        self.sample = None

    def predict(self, color, depth=None):
        normals = np.asarray(self.sample["normals"], np.float32)
        labels = np.asarray(self.sample["boundary"])
        probs = np.stack([labels == k for k in (0, 1, 2)], axis=-1).astype(np.float32)
        return {"normals": normals, "boundary_probs": probs}


def _estimation_defaults(options: dict) -> dict:
    """The solve's options in the depth-estimation setting: the 3 m centre anchor and no bound on the range
    of the (single, made-up) observed depth; the spec's own values win."""
    out = {"anchor_depth": ESTIMATION_ANCHOR_M, "bound_margin": None}
    out.update(options)
    return out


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
        options.setdefault("representation", "D")
        if options["representation"] != "D":
            raise InputError("fcn is the depth->depth network used directly: representation must be D")
    if spec.estimation:
        options = _estimation_defaults(options)
    representation = options.pop("representation", "auto")
    occlusion_weighting = options.pop("occlusion_weighting", True)
    if representation == "D" or (representation == "auto" and not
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
        from ..pipeline import complete, load_predictor

        checkpoint = options.pop("checkpoint", None)
        device = options.pop("device", "cpu")
        if predictor is None:
            predictor = load_predictor(checkpoint, device=str(device))
        if spec.estimation:
            options = _estimation_defaults(options)

        def run_ours(color, raw, intrinsics):
            c = complete(color, raw, intrinsics, method=OURS, predictor=predictor, **options)
            return MethodOutput(c.depth, c.normals)

        return run_ours
    if spec.base in (NET, FCN):
        return load_network_method(spec, predictor=predictor)
    if spec.base == ORACLE:
        from ..pipeline import complete

        oracle = _OraclePredictor()
        if spec.estimation:
            options = _estimation_defaults(options)

        def run_oracle(color, raw, intrinsics, *, sample):
            oracle.sample = sample
            return complete(color, raw, intrinsics, method=OURS, predictor=oracle, **options).depth

        run_oracle.wants_sample = True
        return run_oracle
    from ..baselines import get_baseline
    from ..pipeline import anchored

    fill = get_baseline(spec.base)
    anchor = ESTIMATION_ANCHOR_M if spec.estimation else None

    def run_baseline(color, raw, intrinsics):
        if anchor is not None:
            raw = anchored(raw, anchor)
        return fill(color, raw, intrinsics, **options)

    return run_baseline


def check_available(method) -> None:
    """Fail early (InputError) when a method cannot run here: "ours", "net" or "fcn" without its network
    file (the message of "fcn" names the command that trains it), or a network without the heads the
    method needs."""
    spec = as_spec(method)
    if spec.base == OURS:
        from ..model.predictor import DEFAULT_CHECKPOINT

        checkpoint = dict(spec.options).get("checkpoint")
        path = Path(checkpoint) if checkpoint else DEFAULT_CHECKPOINT
        if not path.is_file():
            raise InputError(f"method {spec.label!r} needs its network {path}, which does not exist"
                             + ("" if checkpoint else " (the default model is not installed yet); pass "
                                "ours:checkpoint=PATH"))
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
                             f"exist: train it with `{FCN_TRAIN_COMMAND}` (writes {FCN_CHECKPOINT}), or pass "
                             "fcn:ckpt=PATH")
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


def sparsify_raw(raw: np.ndarray, keep: int | None, *, name: str, seed: int = 0) -> np.ndarray:
    """Keep ``keep`` random observed pixels of ``raw`` (all of them when there are fewer, or keep=None).

    Args:
        raw: (H, W) float metres, 0 = missing.
        keep: number of pixels to keep; None = all.
        name: the frame's name; with ``seed`` it seeds the draw, so the same frame always gets the same pixels.

    Returns:
        (H, W) float32 metres, 0 = missing.
    """
    raw = np.asarray(raw, dtype=np.float32)
    if keep is None:
        return raw
    idx = np.flatnonzero(raw > 0)
    if keep >= idx.size:
        return raw
    rng = np.random.default_rng([int(seed), zlib.crc32(name.encode("utf-8"))])
    chosen = rng.choice(idx, size=int(keep), replace=False)
    out = np.zeros_like(raw)
    out.flat[chosen] = raw.flat[chosen]
    return out


# --------------------------------------------------------------------------------------------- dataset
@dataclasses.dataclass(frozen=True)
class BenchmarkSet:
    """The frames of one split of a depthfill dataset folder (see depthfill.data.format).

    Attributes:
        root: dataset folder (absolute).
        split: "train", "val" or "test".
        names: the evaluated frames, in manifest order (the first ``frames`` of the split when limited).
        intrinsics: the camera of every frame.
        color_ext: the color files' extension.
    """

    root: Path
    split: str
    names: tuple[str, ...]
    intrinsics: object
    color_ext: str

    @classmethod
    def open(cls, root, *, split: str = "val", frames: int | None = None) -> "BenchmarkSet":
        from ..data.format import read_manifest
        from ..types import as_intrinsics

        root = Path(root).resolve()
        manifest = read_manifest(root)
        names = [s["name"] for s in manifest.get("samples", []) if s.get("split") == split]
        if not names:
            have = sorted({s.get("split") for s in manifest.get("samples", [])} - {None})
            raise InputError(f"{root}: no frames in split {split!r} (splits: {', '.join(have) or 'none'})")
        if frames is not None:
            if int(frames) < 1:
                raise InputError(f"frames must be >= 1, got {frames}")
            names = names[:int(frames)]
        return cls(root, split, tuple(names), as_intrinsics(manifest["intrinsics"]),
                   manifest.get("color_ext", "jpg"))

    def read(self, name: str) -> dict[str, np.ndarray]:
        """One sample as depthfill.data.format.read_sample returns it."""
        from ..data.format import read_sample

        return read_sample(self.root, name, color_ext=self.color_ext)

    def read_truth(self, name: str, *, normals: bool = False) -> dict[str, np.ndarray]:
        """Only what scoring needs: {"depth": D* (H, W) float32 m, "depth_raw": (H, W) float32 m} and, with
        ``normals``, "normals": (H, W, 3) float32 OpenCV frame, 0 = invalid."""
        from ..data.format import DEPTH_SCALE as DATA_SCALE, sample_paths
        from ..io import read_depth

        paths = sample_paths(self.root, name, color_ext=self.color_ext)
        out = {"depth": read_depth(paths["depth"], scale=DATA_SCALE),
               "depth_raw": read_depth(paths["raw"], scale=DATA_SCALE)}
        if normals:
            from ..io import read_normals_png

            out["normals"] = read_normals_png(paths["normals"], frame="opengl")
        return out

    def __len__(self) -> int:
        return len(self.names)


def _as_set(dataset, split: str, frames: int | None) -> BenchmarkSet:
    return dataset if isinstance(dataset, BenchmarkSet) else BenchmarkSet.open(dataset, split=split, frames=frames)


# --------------------------------------------------------------------------------------------- predict
def method_dir(out, method) -> Path:
    return Path(out) / as_spec(method).label


def prediction_path(out, method, name: str, fmt: str = "png") -> Path:
    return method_dir(out, method) / "pred" / f"{name}.{fmt}"


def _record(spec: MethodSpec, ds: BenchmarkSet, fmt: str) -> dict:
    from .. import __version__

    return {"method": spec.to_dict(), "dataset": str(ds.root), "split": ds.split, "format": fmt,
            "depth_scale": DEPTH_SCALE if fmt == "png" else 1.0, "depthfill_version": __version__}


_RECORD_KEYS = ("method", "dataset", "split", "format")


def _check_or_write_record(mdir: Path, record: dict, *, overwrite: bool) -> None:
    path = mdir / "method.json"
    if path.is_file() and not overwrite:
        old = json.loads(path.read_text())
        diff = [k for k in _RECORD_KEYS if old.get(k) != record[k]]
        if diff:
            raise InputError(f"{mdir} holds predictions made with other settings ({', '.join(diff)} differ: "
                             f"{ {k: old.get(k) for k in diff} }); use another --out, or overwrite")
        return
    mdir.mkdir(parents=True, exist_ok=True)
    write_text(path, json.dumps(record, indent=1))


@dataclasses.dataclass(frozen=True)
class PredictReport:
    """What one predict step did.

    Attributes:
        label: the method's folder name.
        predicted: frames predicted now; skipped: frames whose prediction already existed.
        seconds: wall time spent in the method on the frames predicted now (s).
    """

    label: str
    predicted: int
    skipped: int
    seconds: float


def _load_prediction(path: Path) -> np.ndarray:
    from ..io import read_depth

    return read_depth(path, scale=DEPTH_SCALE if path.suffix == ".png" else None)


def predict(dataset, method, out, *, split: str = "val", frames: int | None = None, fmt: str = "png",
            overwrite: bool = False, progress: bool = True, predictor=None,
            loaded: Method | None = None) -> PredictReport:
    """Run a method over a dataset split and save one prediction per frame (resumable).

    Args:
        dataset: dataset folder (or a BenchmarkSet).
        method: a spec string or MethodSpec (see the module docstring).
        out: benchmark folder; predictions go to OUT/LABEL/pred/.
        split, frames: which frames (the first ``frames`` of ``split``; None = all).
        fmt: "png" (uint16, 4000 per metre, the original's format; 0.25 mm steps, at most 16.38 m) or "npy"
            (float32 metres).
        overwrite: predict every frame again (default: skip frames already saved).
        progress: show a tqdm progress bar.
        predictor: network for "ours" (default: loaded once from the spec's checkpoint / the bundled model).
        loaded: an already loaded method callable (skips :func:`load_method`; for tests and callers that
            reuse one).

    Returns:
        PredictReport.
    """
    from tqdm import tqdm

    from ..io import write_depth

    if fmt not in FORMATS:
        raise InputError(f"fmt must be one of {FORMATS}, got {fmt!r}")
    spec = as_spec(method)
    ds = _as_set(dataset, split, frames)
    mdir = method_dir(out, spec)
    _check_or_write_record(mdir, _record(spec, ds, fmt), overwrite=overwrite)
    pred_dir = mdir / "pred"
    pred_dir.mkdir(parents=True, exist_ok=True)
    todo = [n for n in ds.names if overwrite or not (pred_dir / f"{n}.{fmt}").is_file()]
    skipped = len(ds) - len(todo)
    if not todo:
        return PredictReport(spec.label, 0, skipped, 0.0)
    fn = loaded if loaded is not None else load_method(spec, predictor=predictor)
    timings = mdir / "timings.csv"
    new_file = not timings.is_file()
    total = 0.0
    with open(timings, "a", newline="") as tf:
        writer = csv.writer(tf)
        if new_file:
            writer.writerow(["frame", "seconds", "input_pixels", "cpu_seconds"])
        bar = tqdm(todo, desc=f"predict {spec.label}", unit="frame", disable=not progress, dynamic_ncols=True,
                   initial=skipped, total=len(ds))
        for name in bar:
            sample = ds.read(name)
            if spec.estimation:
                raw = np.zeros_like(np.asarray(sample["depth_raw"], np.float32))
            else:
                raw = sparsify_raw(sample["depth_raw"], spec.keep, name=name, seed=spec.seed)
            t0, c0 = time.perf_counter(), time.process_time()
            try:
                if getattr(fn, "wants_sample", False):
                    result = fn(sample["color"], raw, ds.intrinsics, sample=sample)
                else:
                    result = fn(sample["color"], raw, ds.intrinsics)
            except InputError as exc:
                raise InputError(f"{spec.label} on frame {name}: {exc}") from None
            dt, cpu = time.perf_counter() - t0, time.process_time() - c0
            normals = None
            if isinstance(result, MethodOutput):
                result, normals = result.depth, result.normals
            depth = np.asarray(result, dtype=np.float32)
            if depth.shape != raw.shape:
                raise InputError(f"{spec.label} on frame {name}: returned shape {depth.shape}, expected "
                                 f"{raw.shape}")
            if not np.all(np.isfinite(depth)):
                raise InputError(f"{spec.label} on frame {name}: returned {int((~np.isfinite(depth)).sum())} "
                                 "non-finite depths")
            if normals is not None:   # before the depth file: a saved depth marks the frame as done
                from ..io import write_normals_png

                normals = np.asarray(normals, np.float32)
                if normals.shape != raw.shape + (3,):
                    raise InputError(f"{spec.label} on frame {name}: returned normals of shape {normals.shape}, "
                                     f"expected {raw.shape + (3,)}")
                (mdir / "normals").mkdir(exist_ok=True)
                write_normals_png(mdir / "normals" / f"{name}.png", np.nan_to_num(normals))
            write_depth(pred_dir / f"{name}.{fmt}", depth, scale=DEPTH_SCALE, clip=True)
            writer.writerow([name, f"{dt:.6f}", int(np.count_nonzero(raw)), f"{cpu:.6f}"])
            tf.flush()
            total += dt
        bar.close()
    return PredictReport(spec.label, len(todo), skipped, total)


# --------------------------------------------------------------------------------------------- score
def read_timings(mdir: Path) -> dict[str, tuple[float, int, float]]:
    """{frame: (wall seconds, input pixels, CPU seconds)} from timings.csv (the last entry wins for a frame
    predicted twice; CPU seconds are NaN in files written before they were recorded)."""
    path = Path(mdir) / "timings.csv"
    out: dict[str, tuple[float, int]] = {}
    if path.is_file():
        with open(path, newline="") as f:
            for row in csv.DictReader(f):
                try:
                    out[row["frame"]] = (float(row["seconds"]), int(row["input_pixels"]),
                                         float(row.get("cpu_seconds") or "nan"))
                except (KeyError, TypeError, ValueError):
                    continue
    return out


def _metric_columns(thresholds: Sequence[float]) -> list[str]:
    return (["n_pixels", "rel", "rmse_median"] + [f"delta_{t:g}" for t in thresholds] +
            ["rmse", "mae", "rel_mean"])


def per_frame_columns(thresholds: Sequence[float] = ORIGINAL_DELTA_THRESHOLDS) -> list[str]:
    """Columns of per_frame.csv: frame, subset, the metrics of both protocols, seconds."""
    return ["frame", "subset"] + _metric_columns(thresholds) + ["seconds"]


def _fmt(v) -> str:
    if isinstance(v, float):
        return "nan" if math.isnan(v) else repr(v)
    return str(v)


def alignment_pixel(gt: np.ndarray, *, name: str, seed: int = 0) -> tuple[int, int] | None:
    """The depth-estimation setting's alignment pixel of a frame: (row, column) of one random pixel with
    ground truth (gt > 0), drawn from the frame's name and ``seed`` (the same for every method); None when
    the frame has no ground truth."""
    gt = np.asarray(gt)
    idx = np.flatnonzero(gt > 0)
    if idx.size == 0:
        return None
    # a stream of its own (the trailing 1): not the pixels sparsify_raw draws for keep=N
    rng = np.random.default_rng([int(seed), zlib.crc32(name.encode("utf-8")), 1])
    v, u = divmod(int(idx[rng.integers(idx.size)]), gt.shape[1])
    return v, u


def alignment_scale(pred: np.ndarray, gt: np.ndarray, pixel) -> float:
    """gt / pred at ``pixel``: the factor that makes the prediction match the truth there (NaN when the
    prediction is not positive there, or there is no pixel)."""
    if pixel is None:
        return float("nan")
    d = float(pred[pixel])
    return float(gt[pixel]) / d if d > 0 else float("nan")


def normal_columns(thresholds=NORMAL_THRESHOLDS_DEG) -> list[str]:
    """Columns of normals_per_frame.csv: frame, subset, n_pixels, mean_deg, median_deg, within_T..."""
    return ["frame", "subset", "n_pixels", "mean_deg", "median_deg"] + [f"within_{t:g}" for t in thresholds]


def _write_rows(path: Path, header, rows) -> None:
    with atomic_open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(header)
        for r in rows:
            w.writerow([_fmt(v) for v in r])


def score(dataset, out, method, *, split: str = "val", frames: int | None = None) -> dict:
    """Score the saved predictions of a method; write per_frame.csv and summary.json in OUT/LABEL/.

    Reads only OUT/LABEL/pred/ (and OUT/LABEL/normals/ when the method saved normals) and the dataset (ground
    truth = the dataset's completed depth and normals, subsets from its raw depth). Every frame of the split
    (or the first ``frames``) must have a prediction. In the estimation setting each prediction is first
    multiplied by :func:`alignment_scale` at the frame's :func:`alignment_pixel` (frames where that fails,
    a prediction <= 0 there, are scored unscaled and counted in ``estimation.frames_unaligned``).

    Returns:
        The summary dict (also written to OUT/LABEL/summary.json): "pooled" = {subset: metrics dict} of both
        protocols, "normals" = {subset: normal metrics} (when normals were saved), "estimation" (the
        alignment, in that setting), "seconds" = method time per frame (mean / median / total, from the
        predict step), "n_frames", "method", "dataset", "split", "protocol".
    """
    spec = as_spec(method)
    ds = _as_set(dataset, split, frames)
    mdir = method_dir(out, spec)
    rec_path = mdir / "method.json"
    if not rec_path.is_file():
        raise InputError(f"{mdir}: no predictions of {spec.label} (run the predict step first)")
    record = json.loads(rec_path.read_text())
    fmt = record.get("format", "png")
    if record.get("dataset") != str(ds.root) or record.get("split") != ds.split:
        raise InputError(f"{mdir}: predictions were made on {record.get('dataset')} [{record.get('split')}], "
                         f"not {ds.root} [{ds.split}]")
    paths = {n: mdir / "pred" / f"{n}.{fmt}" for n in ds.names}
    missing = [n for n, p in paths.items() if not p.is_file()]
    if missing:
        raise InputError(f"{mdir}: {len(missing)} of {len(ds)} frames have no prediction (first: {missing[0]}); "
                         "run the predict step first")
    normal_dir = mdir / "normals"
    with_normals = normal_dir.is_dir() and any(normal_dir.iterdir())
    if with_normals:
        lacking = [n for n in ds.names if not (normal_dir / f"{n}.png").is_file()]
        if lacking:
            raise InputError(f"{normal_dir}: {len(lacking)} of {len(ds)} frames have no normals (first: "
                             f"{lacking[0]}); predict them again with overwrite")
    timings = read_timings(mdir)
    acc = DepthMetricsAccumulator()
    nacc = {s: NormalMetricsAccumulator() for s in SUBSETS}
    cols = per_frame_columns(acc.thresholds)
    rows, normal_rows, est_rows = [], [], []
    for name in ds.names:
        sample = ds.read_truth(name, normals=with_normals)
        pred = _load_prediction(paths[name])
        if spec.estimation:
            pixel = alignment_pixel(sample["depth"], name=name, seed=spec.seed)
            scale = alignment_scale(pred, sample["depth"], pixel)
            est_rows.append([name, *(pixel if pixel is not None else ("", "")),
                             float(sample["depth"][pixel]) if pixel is not None else float("nan"),
                             float(pred[pixel]) if pixel is not None else float("nan"), scale])
            if math.isfinite(scale):
                pred = pred * np.float32(scale)
        frame = acc.add(pred, sample["depth"], sample["depth_raw"], name=name)
        for subset in SUBSETS:
            d = frame[subset].to_dict()
            rows.append([name, subset] + [d[c] for c in cols[2:-1]] + [timings.get(name, (float("nan"),))[0]])
        if with_normals:
            from ..io import read_normals_png

            pn = read_normals_png(normal_dir / f"{name}.png")
            for subset in SUBSETS:
                m = subset_mask(sample["depth"], sample["depth_raw"], subset=subset)
                d = nacc[subset].add(pn, sample["normals"], m, name=name).to_dict()
                normal_rows.append([name, subset] + [d[c] for c in normal_columns()[2:]])
    _write_rows(mdir / "per_frame.csv", cols, rows)
    if with_normals:
        _write_rows(mdir / "normals_per_frame.csv", normal_columns(), normal_rows)
    if spec.estimation:
        _write_rows(mdir / "estimation.csv", ["frame", "pixel_row", "pixel_col", "truth_m", "pred_m", "scale"],
                    est_rows)
    secs = np.array([timings[n][0] for n in ds.names if n in timings], dtype=np.float64)
    pix = np.array([timings[n][1] for n in ds.names if n in timings], dtype=np.float64)
    cpu = np.array([timings[n][2] for n in ds.names if n in timings], dtype=np.float64)
    cpu = cpu[np.isfinite(cpu)]
    summary = {
        "method": spec.to_dict(),
        "dataset": str(ds.root),
        "split": ds.split,
        "n_frames": len(ds),
        "format": fmt,
        "pooled": {s: m.to_dict() for s, m in acc.summary().items()},
        "seconds": {"frames_timed": int(secs.size),
                    "mean": float(secs.mean()) if secs.size else None,
                    "median": float(np.median(secs)) if secs.size else None,
                    "total": float(secs.sum()) if secs.size else None,
                    "cpu_mean": float(cpu.mean()) if cpu.size else None,
                    "cpu_median": float(np.median(cpu)) if cpu.size else None},
        "input_pixels_mean": float(pix.mean()) if pix.size else None,
        "protocol": PROTOCOL_NOTE,
    }
    if with_normals:
        summary["normals"] = {s: nacc[s].result().to_dict() for s in SUBSETS}
    if spec.estimation:
        scales = np.array([r[-1] for r in est_rows], np.float64)
        ok = scales[np.isfinite(scales)]
        summary["estimation"] = {
            "anchor_depth_m": ESTIMATION_ANCHOR_M, "pixel_seed": spec.seed,
            "frames_unaligned": int(scales.size - ok.size),
            "scale_median": float(np.median(ok)) if ok.size else None,
            "note": "no raw depth in; each prediction scaled by truth / prediction at one random pixel with "
                    "ground truth per frame (the same pixel for every method with this seed); subsets from "
                    "the sensor's raw depth"}
    write_text(mdir / "summary.json", json.dumps(summary, indent=1, allow_nan=True))
    return summary


def load_summary(out, method) -> dict:
    """The summary.json written by :func:`score` for a method (InputError if it was not scored)."""
    path = method_dir(out, method) / "summary.json"
    if not path.is_file():
        raise InputError(f"{path.parent}: not scored yet (run the score step)")
    return json.loads(path.read_text())


# --------------------------------------------------------------------------------------------- benchmark
STEPS = ("predict", "score", "all")


def run_benchmark(dataset, methods: Sequence, out, *, split: str = "val", frames: int | None = None,
                  step: str = "all", fmt: str = "png", overwrite: bool = False, progress: bool = True,
                  plots: bool = True, panels: int = 0, paper: str | None = None,
                  log: Callable[[str], None] | None = print) -> dict:
    """Predict and/or score several methods, then write the combined tables and plots in OUT.

    Args:
        dataset: dataset folder; split, frames: the evaluated frames.
        methods: spec strings / MethodSpecs (all parsed before anything runs, so a bad name fails at once).
        out: benchmark folder.
        step: "predict", "score" or "all" (predict then score).
        fmt, overwrite, progress: as in :func:`predict`.
        plots: write OUT/plots/*.png (needs matplotlib, the "bench" extra; skipped with a note without it).
        panels: write OUT/panels/NAME.png (raw, each method, truth) for the first ``panels`` frames.
        paper: also write OUT/paper_<paper>.md comparing with the paper's numbers ("table2", "table3").
        log: where to print one-line notes (None = silent).

    Returns:
        {"summaries": {label: summary}, "predict": {label: PredictReport}, "wall_s": seconds, "files": [...]}.
    """
    from . import tables

    if step not in STEPS:
        raise InputError(f"step must be one of {STEPS}, got {step!r}")
    if fmt not in FORMATS:
        raise InputError(f"format must be one of {FORMATS}, got {fmt!r}")
    if paper is not None and paper not in tables.PAPER_TABLES:
        raise InputError(f"paper must be one of {', '.join(tables.PAPER_TABLES)}, got {paper!r}")
    specs = [as_spec(m) for m in methods]
    if not specs:
        raise InputError("no methods given")
    labels = [s.label for s in specs]
    if len(set(labels)) != len(labels):
        raise InputError(f"methods repeat: {', '.join(labels)}")
    if step in ("predict", "all"):
        for spec in specs:
            check_available(spec)
    say = log or (lambda _msg: None)
    t0 = time.perf_counter()
    ds = _as_set(dataset, split, frames)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    reports: dict[str, PredictReport] = {}
    if step in ("predict", "all"):
        for spec in specs:
            rep = predict(ds, spec, out, fmt=fmt, overwrite=overwrite, progress=progress)
            reports[spec.label] = rep
            say(f"[benchmark] {spec.label}: predicted {rep.predicted} frames in {rep.seconds:.1f} s"
                f" ({rep.skipped} already saved)")
    files: list[Path] = []
    summaries: dict[str, dict] = {}
    if step in ("score", "all"):
        for spec in specs:
            summaries[spec.label] = score(ds, out, spec)
            files += [method_dir(out, spec) / "per_frame.csv", method_dir(out, spec) / "summary.json"]
        files += tables.write_summary_tables(out, [summaries[s.label] for s in specs])
        if paper is not None:
            files.append(tables.write_paper_comparison(out / f"paper_{paper}.md", paper,
                                                       [summaries[s.label] for s in specs]))
        if plots:
            from . import plots as plots_mod

            if plots_mod.have_matplotlib():
                files += plots_mod.plot_benchmark(out, [summaries[s.label] for s in specs])
            else:
                say("[benchmark] matplotlib is not installed (pip install -e '.[bench]'): no plots")
        if panels:
            from . import plots as plots_mod

            files += plots_mod.write_panels(out, ds, specs, n=int(panels))
    wall = time.perf_counter() - t0
    with open(out / "runs.jsonl", "a") as f:
        f.write(json.dumps({"step": step, "methods": [s.spec for s in specs], "dataset": str(ds.root),
                            "split": ds.split, "frames": len(ds), "wall_s": round(wall, 3),
                            "predicted": {k: v.predicted for k, v in reports.items()},
                            "finished": time.strftime("%Y-%m-%dT%H:%M:%S")}) + "\n")
    return {"summaries": summaries, "predict": reports, "wall_s": wall, "files": files}


def expand_sparse(methods: Sequence, counts: Sequence) -> list[MethodSpec]:
    """The sparse-depth experiment's specs: each method with keep=N for each N of ``counts`` ("all" = None)."""
    out = []
    for m in methods:
        spec = as_spec(m)
        for n in counts:
            keep = None if (n is None or str(n).lower() == "all") else int(n)
            if keep is not None and keep < 1:
                raise InputError(f"sparse counts must be positive integers or 'all', got {n!r}")
            out.append(dataclasses.replace(spec, keep=keep))
    return out


def parse_counts(text: str) -> list:
    """"20,100,all" -> [20, 100, None]."""
    out = []
    for tok in str(text).split(","):
        tok = tok.strip()
        if not tok:
            continue
        if tok.lower() == "all":
            out.append(None)
            continue
        try:
            n = int(tok)
        except ValueError:
            raise InputError(f"--sparse: {tok!r} is not a positive integer or 'all'") from None
        if n < 1:
            raise InputError(f"--sparse: {tok!r} is not a positive integer or 'all'")
        out.append(n)
    if not out:
        raise InputError("--sparse: no counts given")
    return out

