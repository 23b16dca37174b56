"""The benchmark's score step: read the saved predictions and the dataset, write per-frame CSVs and a summary.

It never runs a method. Layout of OUT/METHOD/ (per_frame.csv, summary.json, ...): see
:mod:`depthfill.eval.runner`.
"""
from __future__ import annotations

import csv
import json
import math
import zlib
from pathlib import Path
from typing import Sequence

import numpy as np

from ..errors import InputError
from ..io.atomic import atomic_open, json_safe, write_text
from .dataset import _as_set
from .methods import ESTIMATION_ANCHOR_M, as_spec
from .metrics import (NORMAL_THRESHOLDS_DEG, ORIGINAL_DELTA_THRESHOLDS, SUBSETS, DepthMetricsAccumulator,
                      NormalMetricsAccumulator, subset_mask)
from .predict import _load_prediction, check_same_dataset, method_dir

PROTOCOL_NOTE = (
    "Paper protocol (evalDepth.m): pixels pooled over all frames; rel = median |D-G|/G; rmse_median = "
    "sqrt(median (D-G)^2) (the paper's 'RMSE', a root-MEDIAN); delta_t = % of pixels with max(D/G, G/D) < t. "
    "Later protocol (Huang et al. 2019 and after, who report it on the 'all' subset): rmse = true "
    "root-mean-square error (m), mae (m), rel_mean = mean |D-G|/G. Subsets: all = G > 0; observed = G > 0 "
    "and raw > 0; unobserved = G > 0 and raw = 0 (the paper's tables).")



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
    fmt, paths, with_normals = _saved_predictions(mdir, spec, ds)
    (mdir / "summary.json").unlink(missing_ok=True)  # a score that fails leaves no earlier summary looking current
    normal_dir = mdir / "normals"
    timings = read_timings(mdir)
    acc = DepthMetricsAccumulator()
    nacc = {s: NormalMetricsAccumulator() for s in SUBSETS}
    cols = per_frame_columns(acc.thresholds)
    rows, normal_rows, est_rows = [], [], []
    for name in ds.names:
        sample = ds.read_truth(name, normals=with_normals)
        pred = _load_prediction(paths[name])
        if pred.shape != sample["depth"].shape:
            raise InputError(f"{paths[name]}: the prediction is {pred.shape[1]}x{pred.shape[0]}, frame {name} "
                             f"{sample['depth'].shape[1]}x{sample['depth'].shape[0]}")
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
    summary = _summary(spec, ds, fmt, acc, timings)
    if with_normals:
        summary["normals"] = {s: nacc[s].result().to_dict() for s in SUBSETS}
    if spec.estimation:
        summary["estimation"] = _estimation_summary(spec, est_rows)
    write_text(mdir / "summary.json", json.dumps(json_safe(summary), indent=1))  # NaN (no pixels) as null
    return summary


def frames_digest(ds) -> str:
    """A sha256 of the evaluated frames' names, the dataset's fingerprint and the size and time of their ground
    truth files (D*, normals): two methods' summaries with the same digest were scored on the same frames of the
    same data against the same truth (a D* rebuilt or edited leaves the earlier scores out of the tables)."""
    import hashlib

    from ..data.format import sample_paths

    truth = []
    for name in ds.names:
        paths = sample_paths(ds.root, name, color_ext=ds.color_ext)
        for kind in ("depth", "normals"):
            try:
                st = paths[kind].stat()
                truth.append(f"{name}/{kind}:{st.st_size}:{st.st_mtime_ns}")
            except (KeyError, FileNotFoundError):
                truth.append(f"{name}/{kind}:missing")
    text = ds.fingerprint() + "\n" + "\n".join(ds.names) + "\n" + ";".join(truth)
    return hashlib.sha256(text.encode()).hexdigest()


def _saved_predictions(mdir: Path, spec, ds) -> tuple[str, dict[str, Path], bool]:
    """(file format, {frame: prediction path}, whether normals were saved) of a method's predict step;
    InputError when it was not run on this dataset and split, or left frames out."""
    rec_path = mdir / "method.json"
    if not rec_path.is_file():
        raise InputError(f"{mdir}: no predictions of {spec.label} (run the predict step first)")
    record = json.loads(rec_path.read_text())
    fmt = record.get("format", "png")
    if record.get("dataset") != str(ds.root) or record.get("split") != ds.split:
        raise InputError(f"{mdir}: predictions were made on {record.get('dataset')} [{record.get('split')}], "
                         f"not {ds.root} [{ds.split}]")
    check_same_dataset(mdir, record, ds)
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
    return fmt, paths, with_normals


def _summary(spec, ds, fmt: str, acc: DepthMetricsAccumulator, timings: dict) -> dict:
    """summary.json without the normal and estimation parts: pooled metrics and the predict step's timing."""
    secs = np.array([timings[n][0] for n in ds.names if n in timings], dtype=np.float64)
    pix = np.array([timings[n][1] for n in ds.names if n in timings], dtype=np.float64)
    cpu = np.array([timings[n][2] for n in ds.names if n in timings], dtype=np.float64)
    cpu = cpu[np.isfinite(cpu)]
    summary = {
        "method": spec.to_dict(),
        "dataset": str(ds.root),
        "split": ds.split,
        "n_frames": len(ds),
        "frames_digest": frames_digest(ds),  # which frames, and on which data (OUT/summary.md joins only equal ones)
        # frames that give each subset pixels (a frame without holes gives "unobserved" none; all count in n_frames)
        "frames_with_pixels": {s: sum(1 for _, f in acc.per_frame if s in f and f[s].n_pixels > 0)
                               for s in SUBSETS},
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
    return summary


def _estimation_summary(spec, est_rows: list) -> dict:
    """The "estimation" part of summary.json: the alignment's scales (the rows of estimation.csv)."""
    scales = np.array([r[-1] for r in est_rows], np.float64)
    ok = scales[np.isfinite(scales)]
    return {
        "anchor_depth_m": ESTIMATION_ANCHOR_M, "pixel_seed": spec.seed,
        "frames_unaligned": int(scales.size - ok.size),
        "scale_median": float(np.median(ok)) if ok.size else None,
        "note": "no raw depth in; each prediction scaled by truth / prediction at one random pixel with "
                "ground truth per frame (the same pixel for every method with this seed); subsets from "
                "the sensor's raw depth"}


def load_summary(out, method) -> dict:
    """The summary.json written by :func:`score` for a method (InputError if it was not scored)."""
    path = method_dir(out, method) / "summary.json"
    if not path.is_file():
        raise InputError(f"{path.parent}: not scored yet (run the score step)")
    return read_summary(path)


def read_summary(path) -> dict:
    """A summary.json as :func:`score` returned it: the metrics its JSON holds as null (a subset without
    pixels) are NaN again."""
    summary = json.loads(Path(path).read_text())
    for part in ("pooled", "normals"):
        block = summary.get(part)
        if isinstance(block, dict):
            summary[part] = {k: ({m: (float("nan") if v is None else v) for m, v in d.items()}
                                 if isinstance(d, dict) else d) for k, d in block.items()}
    return summary
