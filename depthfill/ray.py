"""depthfill on Ray Data: complete the depth of every row of a ``ray.data.Dataset`` inside your own pipeline.

    import ray, depthfill.ray
    ds = ray.data.from_items([{"color": c, "depth": d, "intrinsics": [fx, fy, cx, cy]} for c, d in frames])
    out = depthfill.ray.complete_dataset(ds, workers=8)        # lazy, like any map_batches
    for row in out.iter_rows(): row["completed_depth"]         # (H, W) float32 metres

Needs the optional extra: ``pip install 'depthfill[ray]'``. For folders of images use the command
``depthfill complete --input DIR --out OUT --engine ray`` instead (resumable, atomic files).
"""
from __future__ import annotations

import numpy as np

from .engines import require_ray

#: The columns :func:`complete_dataset` adds.
OUTPUT_COLUMNS = ("completed_depth", "confidence", "error")


class DepthCompleter:
    """The ``map_batches`` callable: one per Ray actor, the network loaded once in ``__init__``.

    A batch is a dict of numpy arrays (``batch_format="numpy"``): ``color`` (B, H, W, 3) uint8 RGB,
    ``depth`` (B, H, W) float32 metres (0 = missing; integer units with the ``depth_scale`` option) and
    ``intrinsics`` (B, 4) fx, fy, cx, cy in pixels of the depth image (or the ``intrinsics=`` given to
    :func:`complete_dataset` for every row). It is returned with ``completed_depth`` (B, H, W) float32 metres,
    ``confidence`` (B, H, W) float32 in [0, 1] and ``error`` (B,) text ("" or the row's InputError) added.
    Rows of different sizes come as object arrays and are completed one by one the same way.
    """

    def __init__(self, *, model=None, method: str = "ours", intrinsics=None, threads: int = 1,
                 device: str = "cpu", options: dict | None = None) -> None:
        import torch

        torch.set_num_threads(int(threads))
        from .pipeline import FCN_CHECKPOINT, METHODS_NETWORK, load_predictor

        self.method, self.threads, self.options = method, int(threads), dict(options or {})
        self.intrinsics = intrinsics
        self.predictor = None  # loaded once per actor for the methods with a network (the FCN's too)
        if method in METHODS_NETWORK:
            self.predictor = load_predictor(model, device=device)
        elif method == "fcn":
            self.predictor = load_predictor(FCN_CHECKPOINT if model is None else model, device=device)

    def _K(self, row_k, height: int, width: int):
        from .geometry import fit_intrinsics
        from .types import Intrinsics

        if row_k is None:  # rescaled when stated for another resolution of the same aspect, as complete() does
            return fit_intrinsics(self.intrinsics, width, height)
        from .errors import InputError

        k = np.asarray(row_k, np.float64).reshape(-1)
        if k.size != 4:
            raise InputError(f"a row's intrinsics must be fx, fy, cx, cy (4 numbers), got {k.size}")
        return Intrinsics(*(float(v) for v in k), width, height)

    def __call__(self, batch: dict) -> dict:
        from .errors import InputError
        from .pipeline import complete

        if "color" not in batch or "depth" not in batch:
            raise InputError(f"complete_dataset: rows need 'color' and 'depth' columns, got {sorted(batch)}")
        ks = batch.get("intrinsics")
        if ks is None and self.intrinsics is None:
            raise InputError("complete_dataset: give intrinsics= or an 'intrinsics' column (fx, fy, cx, cy)")
        depths, confs, errors = [], [], []
        for j in range(len(batch["depth"])):
            color = np.asarray(batch["color"][j])
            raw = np.asarray(batch["depth"][j])  # its own dtype: integer units need depth_scale, as in complete()
            try:
                K = self._K(None if ks is None else ks[j], raw.shape[0], raw.shape[1])
                res = complete(color, raw, K, method=self.method, predictor=self.predictor, threads=self.threads,
                               **self.options)
            except InputError as exc:  # this row's bad input: said in its "error" column, the others go on
                errors.append(str(exc))
                depths.append(np.zeros(raw.shape[:2], np.float32))
                confs.append(np.zeros(raw.shape[:2], np.float32))
                continue
            errors.append("")
            depths.append(res.depth.astype(np.float32))
            confs.append(np.zeros_like(depths[-1]) if res.confidence is None else res.confidence.astype(np.float32))
        out = dict(batch)
        out["error"] = np.array(errors, dtype=object)
        if len({d.shape for d in depths}) <= 1:
            out["completed_depth"], out["confidence"] = np.stack(depths), np.stack(confs)
        else:  # ragged: one object per row
            out["completed_depth"] = np.array(depths + [None], dtype=object)[:-1]
            out["confidence"] = np.array(confs + [None], dtype=object)[:-1]
        return out


def complete_dataset(ds, *, model=None, method: str = "ours", intrinsics=None, workers: int = 2,
                     batch_size: int = 4, threads: int = 1, device: str = "cpu", num_gpus: float = 0,
                     **options):
    """``ds.map_batches`` with a pool of ``workers`` DepthCompleter actors: every row gets its completed depth.

    Args:
        ds: a ``ray.data.Dataset`` whose rows have ``color`` (H, W, 3) uint8 RGB, ``depth`` (H, W) float32
            metres (0 = missing; or integer sensor units with ``depth_scale=``) and, unless ``intrinsics`` is
            given, ``intrinsics`` (4,) fx, fy, cx, cy.
        model: network checkpoint (default: the bundled model); method: "ours" or a baseline name.
        intrinsics: an Intrinsics (or fx, fy, cx, cy) for every row, when the rows carry none.
        workers: actors (each loads the network once and takes 1 CPU, ``threads`` torch threads).
        batch_size: rows per call; device, num_gpus: where the network runs (num_gpus per actor).
        options: any keyword option of :func:`depthfill.complete` (output_size, preserve_observed, depth_scale,
            ...), checked here (InputError / TypeError before anything runs).

    Returns:
        the lazy Dataset with ``completed_depth``, ``confidence`` and ``error`` columns added: a row whose input
        is bad (no observed depth, a grey image, ...) gets its InputError's message in ``error`` and zeros (=
        missing) as its completed depth; the other rows are completed all the same. Every other row has
        ``error`` "". Rows may come back
        in another order (Ray Data's default): key them by an id column, or set
        ``ray.data.DataContext.get_current().execution_options.preserve_order = True`` first.
    """
    ray = require_ray("depthfill.ray.complete_dataset")
    from ._inputs import to_intrinsics
    from .completer import frame_options
    from .io.intrinsics import CAMERA_PRESETS

    if intrinsics is not None:  # any form complete() takes, a preset's name included; checked here, not per row
        intrinsics = to_intrinsics(intrinsics, presets=CAMERA_PRESETS)
    if model is not None:  # a missing checkpoint: said here, not as every actor's failure to start
        from .model.bundled import resolve_checkpoint

        resolve_checkpoint(model)
    rest = {k: v for k, v in options.items() if k != "depth_scale"}  # (complete()'s own keyword beside them)
    frame_options({"method": method, **rest}, depth_scale=options.get("depth_scale"), who="complete_dataset")
    return ds.map_batches(DepthCompleter, batch_format="numpy", batch_size=int(batch_size),
                          compute=ray.data.ActorPoolStrategy(size=int(workers)), num_cpus=1, num_gpus=num_gpus,
                          fn_constructor_kwargs=dict(model=model, method=method, intrinsics=intrinsics,
                                                     threads=threads, device=device, options=options))
