"""The benchmark runner: predict, save and score as separate steps (the Marigold habit).

Layout of a benchmark folder ``OUT``::

    OUT/METHOD/method.json      what made the predictions (method, options, dataset, split, file format)
    OUT/METHOD/pred/NAME.png    one prediction per frame: uint16 PNG, 4000 per metre (the original's format),
                                or NAME.npy (float32 metres) with ``fmt="npy"``
    OUT/METHOD/timings.csv      wall and CPU seconds of the method on each frame, input pixels (appended as
                                frames are predicted; CPU time is the robust number on a shared machine)
    OUT/METHOD/per_frame.csv    the score step: one row per frame and pixel subset
    OUT/METHOD/summary.json     the score step: metrics pooled over all frames (both protocols), timing

``predict`` skips frames whose prediction file exists (resumable; files are written atomically), and refuses
to mix predictions made with other settings in one folder. ``score`` reads only the saved predictions and
the dataset; it never runs a method.

Methods are named by a *spec*: ``BASE`` or ``BASE:key=value:key=value``, where BASE is ``ours`` (the full
method, :func:`depthfill.pipeline.complete`), a baseline of :mod:`depthfill.baselines`, or ``oracle`` (our
pipeline fed the dataset's true normals and boundaries: an upper bound, not a result), and the keys are
keyword options of that method (``ours:occlusion_weighting=false`` is the no-boundary-weighting ablation).
Two keys belong to the runner: ``keep=N`` feeds the method only N random raw pixels of each frame (the
sparse-depth experiment; the pixels are drawn from the frame's name and ``seed``, so every method gets the
same ones) and ``seed=S``. Values ``true``/``false`` become booleans, numbers become int/float.

Scoring uses the dataset's raw depth for the subsets, also for ``keep=N``: "observed" / "unobserved" are the
pixels the *sensor* saw / missed, so the evaluated pixel sets are the same for every N.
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
from .metrics import ORIGINAL_DELTA_THRESHOLDS, SUBSETS, DepthMetricsAccumulator

DEPTH_SCALE = 4000.0
"""Stored units per metre of the prediction PNGs (the original's files)."""

FORMATS = ("png", "npy")
RUNNER_KEYS = ("keep", "seed")
OURS = "ours"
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
    """The method bases a spec may name: "ours" and the baselines."""
    from ..baselines import BASELINES

    return (OURS, *BASELINES, ORACLE)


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
        base: "ours" or a baseline name (see :func:`method_names`).
        options: keyword options passed to the method (sorted tuple of (key, value) pairs).
        keep: feed only this many random raw pixels per frame (None = all raw pixels).
        seed: seed of the ``keep`` draw.
    """

    base: str
    options: tuple[tuple[str, object], ...] = ()
    keep: int | None = None
    seed: int = 0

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
        keep, seed = None, 0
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
            else:
                options[key] = value
        return cls(base, tuple(sorted(options.items())), keep, seed)

    @property
    def label(self) -> str:
        """Folder name and table row name: ``base`` then ``_key-value`` for each option."""
        parts = [self.base] + [f"{k}-{_format_value(v)}" for k, v in self.options]
        if self.keep is not None:
            parts.append(f"keep-{self.keep}")
            if self.seed:
                parts.append(f"seed-{self.seed}")
        return re.sub(r"[^A-Za-z0-9_.+-]", "_", "_".join(parts))

    @property
    def spec(self) -> str:
        """The canonical spec string (parses back to this MethodSpec)."""
        parts = [self.base] + [f"{k}={_format_value(v)}" for k, v in self.options]
        if self.keep is not None:
            parts.append(f"keep={self.keep}")
            if self.seed:
                parts.append(f"seed={self.seed}")
        return ":".join(parts)

    def to_dict(self) -> dict:
        return {"spec": self.spec, "label": self.label, "base": self.base, "options": dict(self.options),
                "keep": self.keep, "seed": self.seed}


def as_spec(method) -> MethodSpec:
    return method if isinstance(method, MethodSpec) else MethodSpec.parse(method)


Method = Callable[[np.ndarray, np.ndarray, object], np.ndarray]
"""A loaded method: (color (H, W, 3) uint8, raw (H, W) float32 m, intrinsics) -> (H, W) float32 metres.
A callable with ``wants_sample = True`` is called with ``sample=`` (the dataset sample dict) as well."""


class _OraclePredictor:
    """Stands in for the network: returns the current sample's true normals and one-hot boundary labels."""

    def __init__(self):
        self.sample = None

    def predict(self, color, depth=None):
        normals = np.asarray(self.sample["normals"], np.float32)
        labels = np.asarray(self.sample["boundary"])
        probs = np.stack([labels == k for k in (0, 1, 2)], axis=-1).astype(np.float32)
        return {"normals": normals, "boundary_probs": probs}


def load_method(method, *, predictor=None) -> Method:
    """Make the callable of a spec; "ours" loads its network once here (``predictor`` overrides that).

    Options of "ours" go to :func:`depthfill.pipeline.complete`, except ``checkpoint=PATH`` (the network to
    load, default: the bundled model) and ``device=...``.
    """
    spec = as_spec(method)
    options = dict(spec.options)
    if spec.base == OURS:
        from ..pipeline import complete, load_predictor

        checkpoint = options.pop("checkpoint", None)
        device = options.pop("device", "cpu")
        if predictor is None:
            predictor = load_predictor(checkpoint, device=str(device))

        def run_ours(color, raw, intrinsics):
            return complete(color, raw, intrinsics, method=OURS, predictor=predictor, **options).depth

        return run_ours
    if spec.base == ORACLE:
        from ..pipeline import complete

        oracle = _OraclePredictor()

        def run_oracle(color, raw, intrinsics, *, sample):
            oracle.sample = sample
            return complete(color, raw, intrinsics, method=OURS, predictor=oracle, **options).depth

        run_oracle.wants_sample = True
        return run_oracle
    from ..baselines import get_baseline

    fill = get_baseline(spec.base)

    def run_baseline(color, raw, intrinsics):
        return fill(color, raw, intrinsics, **options)

    return run_baseline


def check_available(method) -> None:
    """Fail early (InputError) when a method cannot run here: "ours" without its network file."""
    spec = as_spec(method)
    if spec.base != OURS:
        return
    from ..model.predictor import DEFAULT_CHECKPOINT

    checkpoint = dict(spec.options).get("checkpoint")
    path = Path(checkpoint) if checkpoint else DEFAULT_CHECKPOINT
    if not path.is_file():
        raise InputError(f"method {spec.label!r} needs its network {path}, which does not exist"
                         + ("" if checkpoint else " (the default model is not installed yet); pass "
                            "ours:checkpoint=PATH"))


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

    def read_truth(self, name: str) -> dict[str, np.ndarray]:
        """Only what scoring needs: {"depth": D* (H, W) float32 m, "depth_raw": (H, W) float32 m}."""
        from ..data.format import DEPTH_SCALE as DATA_SCALE, sample_paths
        from ..io import read_depth

        paths = sample_paths(self.root, name, color_ext=self.color_ext)
        return {"depth": read_depth(paths["depth"], scale=DATA_SCALE),
                "depth_raw": read_depth(paths["raw"], scale=DATA_SCALE)}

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
    tmp = path.with_name(".method.json.tmp")
    tmp.write_text(json.dumps(record, indent=1))
    tmp.replace(path)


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
            raw = sparsify_raw(sample["depth_raw"], spec.keep, name=name, seed=spec.seed)
            t0, c0 = time.perf_counter(), time.process_time()
            try:
                if getattr(fn, "wants_sample", False):
                    depth = fn(sample["color"], raw, ds.intrinsics, sample=sample)
                else:
                    depth = fn(sample["color"], raw, ds.intrinsics)
            except InputError as exc:
                raise InputError(f"{spec.label} on frame {name}: {exc}") from None
            dt, cpu = time.perf_counter() - t0, time.process_time() - c0
            depth = np.asarray(depth, dtype=np.float32)
            if depth.shape != raw.shape:
                raise InputError(f"{spec.label} on frame {name}: returned shape {depth.shape}, expected "
                                 f"{raw.shape}")
            if not np.all(np.isfinite(depth)):
                raise InputError(f"{spec.label} on frame {name}: returned {int((~np.isfinite(depth)).sum())} "
                                 "non-finite depths")
            write_depth(pred_dir / f"{name}.{fmt}", depth, scale=DEPTH_SCALE)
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


def score(dataset, out, method, *, split: str = "val", frames: int | None = None) -> dict:
    """Score the saved predictions of a method; write per_frame.csv and summary.json in OUT/LABEL/.

    Reads only OUT/LABEL/pred/ and the dataset (ground truth = the dataset's completed depth, subsets from its
    raw depth). Every frame of the split (or the first ``frames``) must have a prediction.

    Returns:
        The summary dict (also written to OUT/LABEL/summary.json): "pooled" = {subset: metrics dict} of both
        protocols, "seconds" = method time per frame (mean / median / total, from the predict step),
        "n_frames", "method", "dataset", "split", "protocol".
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
    timings = read_timings(mdir)
    acc = DepthMetricsAccumulator()
    cols = per_frame_columns(acc.thresholds)
    rows = []
    for name in ds.names:
        sample = ds.read_truth(name)
        frame = acc.add(_load_prediction(paths[name]), sample["depth"], sample["depth_raw"], name=name)
        for subset in SUBSETS:
            d = frame[subset].to_dict()
            rows.append([name, subset] + [d[c] for c in cols[2:-1]] + [timings.get(name, (float("nan"),))[0]])
    tmp = mdir / ".per_frame.csv.tmp"
    with open(tmp, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(cols)
        for r in rows:
            w.writerow([_fmt(v) for v in r])
    tmp.replace(mdir / "per_frame.csv")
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
    tmp = mdir / ".summary.json.tmp"
    tmp.write_text(json.dumps(summary, indent=1, allow_nan=True))
    tmp.replace(mdir / "summary.json")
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

