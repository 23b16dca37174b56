"""The benchmark's predict step: run a method over a split and save one prediction per frame (resumable).

Layout of OUT/METHOD/ (method.json, pred/, normals/, timings.csv): see :mod:`depthfill.eval.runner`.
"""
from __future__ import annotations

import csv
import dataclasses
import json
import time
import zlib
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..io.atomic import write_text
from .dataset import BenchmarkSet, _as_set
from .methods import Method, MethodSpec, as_spec, load_method
from .networks import MethodOutput

DEPTH_SCALE = 4000.0
"""Stored units per metre of the prediction PNGs (the original's files)."""
FORMATS = ("png", "npy")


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


def method_dir(out, method) -> Path:
    return Path(out) / as_spec(method).label


def prediction_path(out, method, name: str, fmt: str = "png") -> Path:
    return method_dir(out, method) / "pred" / f"{name}.{fmt}"


def _network_sha256(spec: MethodSpec, predictor=None) -> str | None:
    """The sha256 of the checkpoint file a network method ("ours", "net", "fcn") loads (the bundled one by
    default), so that a resume never keeps predictions of another network behind the same spec (a new bundled
    model); None for the other methods, a predictor given in memory, or a checkpoint that is not a file."""
    import hashlib

    from .methods import FCN, NET, OURS, _network_checkpoint, ours_checkpoint

    if predictor is not None or spec.base not in (OURS, NET, FCN):
        return None
    if spec.base == OURS:
        path = ours_checkpoint(spec)
    else:
        path = _network_checkpoint(spec)
    return hashlib.sha256(path.read_bytes()).hexdigest() if path.is_file() else None


def _record(spec: MethodSpec, ds: BenchmarkSet, fmt: str, predictor=None) -> dict:
    from .._version import __version__

    return {"method": spec.to_dict(), "dataset": str(ds.root), "split": ds.split, "format": fmt,
            "depth_scale": DEPTH_SCALE if fmt == "png" else 1.0, "depthfill_version": __version__,
            "dataset_fingerprint": ds.fingerprint(), "network_sha256": _network_sha256(spec, predictor)}


_RECORD_KEYS = ("method", "dataset", "split", "format")


def check_same_dataset(mdir: Path, old: dict, ds: BenchmarkSet, fingerprint: str | None = None) -> None:
    """InputError when the predictions recorded in ``old`` (a method.json) were made on the dataset at
    ``ds.root`` as it was before a rebuild or an edit (``fingerprint``: its :meth:`BenchmarkSet.fingerprint` now,
    computed when not given; records written before fingerprints were kept are not checked)."""
    fp = old.get("dataset_fingerprint")
    if fp is not None and fp != (fingerprint or ds.fingerprint()):
        raise InputError(f"{mdir}: its predictions were made on {ds.root} before it changed (its manifest or its "
                         "frames' color / raw files were rewritten since): predict again (overwrite, "
                         "--overwrite) or use another --out")


def _check_or_write_record(mdir: Path, record: dict, ds: BenchmarkSet, *, overwrite: bool) -> None:
    path = mdir / "method.json"
    if path.is_file() and not overwrite:
        old = json.loads(path.read_text())
        diff = [k for k in _RECORD_KEYS if old.get(k) != record[k]]
        if old.get("network_sha256") and record.get("network_sha256") and \
                old["network_sha256"] != record["network_sha256"]:  # (records before it: not compared)
            diff.append("network_sha256")  # the checkpoint file: another network
        if diff:
            was = {k: old.get(k) for k in diff}
            now = {k: record.get(k) for k in diff}
            raise InputError(f"{mdir} holds predictions made with other settings ({', '.join(diff)} differ: {was} "
                             f"then, {now} now); use another --out, or --overwrite (overwrite=True) to predict again")
        check_same_dataset(mdir, old, ds, record["dataset_fingerprint"])
        return
    if overwrite:
        clear_method_outputs(mdir)
    mdir.mkdir(parents=True, exist_ok=True)
    write_text(path, json.dumps(record, indent=1))


METHOD_OUTPUTS = ("pred", "normals", "timings.csv", "per_frame.csv", "normals_per_frame.csv", "estimation.csv",
                  "summary.json")
"""What the predict and score steps write in OUT/METHOD/ besides method.json."""


def clear_method_outputs(mdir: Path) -> None:
    """Remove a method folder's earlier predictions and scores (:data:`METHOD_OUTPUTS`, nothing else), so that
    predicting again with overwrite leaves no frame of the earlier run behind: a later resume would take
    those frames as done (made with the settings or on the data before)."""
    import shutil

    for entry in METHOD_OUTPUTS:
        path = Path(mdir) / entry
        if path.is_dir() and not path.is_symlink():
            shutil.rmtree(path)
        elif path.exists() or path.is_symlink():
            path.unlink()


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

    # a saved 65535 is the original's clip at 16.38 m, scored as that depth as evalDepth.m does
    if path.suffix == ".npy":  # the predict step's own float32 metres (clipped >= 0): any finite value scores
        # (read_depth's sensor-range check would refuse a predicted 0.05 mm or 20 km after predicting it)
        from .._checks import input_file
        from .methods import load_finite_npy

        data = load_finite_npy(input_file(path), unreadable="; predict the frame again",
                               nonfinite=", which the predict step never writes (edited since?); predict the frame "
                                         "again")
        if data.dtype.kind != "f":
            raise InputError(f"{path}: holds {data.dtype} values, not the float32 metres the predict step writes")
        return np.maximum(data.astype(np.float64), 0.0)
    return read_depth(path, scale=DEPTH_SCALE, invalid_value=None, dtype=np.float64)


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
    if fmt not in FORMATS:
        raise InputError(f"fmt must be one of {FORMATS}, got {fmt!r}")
    spec = as_spec(method)
    ds = _as_set(dataset, split, frames)
    mdir = method_dir(out, spec)
    new_folder = not mdir.exists()
    try:
        return _predict(spec, ds, mdir, fmt, overwrite=overwrite, progress=progress, predictor=predictor,
                        loaded=loaded)
    except InputError:  # (a bad option value, refused at the first frame): no empty method folder left behind
        if new_folder and mdir.is_dir() and not any((mdir / "pred").glob("*")):
            import shutil

            shutil.rmtree(mdir, ignore_errors=True)
        raise


def _predict(spec: MethodSpec, ds: BenchmarkSet, mdir: Path, fmt: str, *, overwrite: bool, progress: bool,
             predictor, loaded) -> PredictReport:
    """:func:`predict` after its argument checks."""
    from tqdm import tqdm

    from ..io import write_depth

    _check_or_write_record(mdir, _record(spec, ds, fmt, predictor), ds, overwrite=overwrite)
    pred_dir = mdir / "pred"
    pred_dir.mkdir(parents=True, exist_ok=True)
    fn = loaded if loaded is not None else load_method(spec, predictor=predictor)
    external = getattr(fn, "external", False)  # files made elsewhere: read again every time, never timed
    if external:  # all of them anew: a read that fails half way leaves no mix of the folder's old and new files
        clear_method_outputs(mdir)
        pred_dir.mkdir(parents=True, exist_ok=True)
    todo = [n for n in ds.names if overwrite or external or not (pred_dir / f"{n}.{fmt}").is_file()]
    skipped = len(ds) - len(todo)
    if not todo:
        return PredictReport(spec.label, 0, skipped, 0.0)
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
                    result = fn(sample["color"], raw, ds.intrinsics, sample={**sample, "name": name})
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
            # negative depths become 0 (missing) in both formats, as the original's uint16 files make them
            # (eval.metrics); only "png" also caps at its 16.38 m
            write_depth(pred_dir / f"{name}.{fmt}", np.maximum(depth, 0.0), scale=DEPTH_SCALE, clip=True)
            if not external:
                writer.writerow([name, f"{dt:.6f}", int(np.count_nonzero(raw)), f"{cpu:.6f}"])
                tf.flush()
                total += dt
        bar.close()
    return PredictReport(spec.label, len(todo), skipped, total)
