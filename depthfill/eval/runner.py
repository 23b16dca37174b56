"""The benchmark runner: predict, save and score as separate steps (the Marigold habit).

The parts: :mod:`~depthfill.eval.methods` (specs -> callables), :mod:`~depthfill.eval.dataset` (the frames),
:mod:`~depthfill.eval.predict`, :mod:`~depthfill.eval.score`, then :mod:`~depthfill.eval.tables` and
:mod:`~depthfill.eval.plots`; this module runs them in order and re-exports their names.

Layout of a benchmark folder ``OUT``::

    OUT/METHOD/method.json      what made the predictions (method, options, dataset, split, file format, the
                                dataset's fingerprint: BenchmarkSet.fingerprint)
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
    OUT/summary.md, .csv        every method scored in OUT on the same frames of the same data
    OUT/paper_TABLE.md, .csv    with ``paper=``: the paper's numbers beside those methods'
    OUT/plots/, OUT/panels/     pictures (``plots``, ``panels``)
    OUT/runs.jsonl              one line per run: step, methods, frames, wall time

Metrics of a subset without pixels are NaN in memory and null in summary.json. ``predict`` with ``overwrite``
first removes the method's earlier predictions and scores (no frame of another run stays behind).

``predict`` skips frames whose prediction file exists (resumable; files are written atomically), and refuses
to mix predictions made with other settings in one folder, or with a dataset rebuilt or edited at the same
path since (both steps compare the fingerprint). Negative predicted depths are saved as 0 (missing) in both
formats, as the original's uint16 files have them. ``score`` reads only the saved predictions and the dataset;
it never runs a method.

Methods are named by a *spec*: ``BASE`` or ``BASE:key=value:key=value``, where BASE is

- ``ours``: the full method, :func:`depthfill.pipeline.complete` (``checkpoint=PATH``, default the bundled
  network); ``ours:occlusion_weighting=false`` is the no-boundary-weighting ablation;
- a baseline of :mod:`depthfill.baselines` (smooth, bilateral, fast_bilateral, tgv, garcia, pde);
- ``net``: any depthfill checkpoint, ``net:ckpt=PATH``, completed according to its inputs and heads
  (:mod:`depthfill.eval.networks`: normals -> the solve, derivatives -> the solve with derivatives, depth ->
  used directly); options ``representation=auto|N|DD|N+DD|D``, ``occlusion_weighting=false``,
  ``boundary_ckpt=PATH`` (boundary weights from another network), ``device=``, and the solve's options;
- ``fcn``: the FCN depth->depth baseline, a ``net`` with depth input and a depth head (``ckpt=``, default
  the bundled network ``depthfill/assets/models/fcn_depth.pt``, the one ``depthfill complete --method fcn``
  uses; ``depthfill train configs/train/ablation/fcn_depth.yaml`` trains another);
- ``oracle``: our pipeline fed the dataset's true normals and boundaries: an upper bound, not a result;
- ``files``: predictions made elsewhere, ``files:dir=PATH[:scale=UNITS_PER_METRE]``, one file per frame
  (:func:`depthfill.eval.methods.read_prediction_file`; refused when its median ratio to the raw depth says
  another unit); read again on every predict step and not timed;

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

import dataclasses
import json
import time
from pathlib import Path
from typing import Callable, Sequence

from ..errors import InputError
from . import plots as plot_files
from . import tables
from .dataset import BenchmarkSet, _as_set
from .methods import (ESTIMATION_ANCHOR_M, FCN, FCN_CHECKPOINT, FCN_TRAIN_COMMAND, NET, ORACLE, OURS, RUNNER_KEYS,
                      Base, Method, MethodSpec, as_spec, check_available, load_method, load_network_method,
                      method_names, oracle_cues)
from .predict import DEPTH_SCALE, FORMATS, PredictReport, method_dir, predict, prediction_path, sparsify_raw
from .score import (PROTOCOL_NOTE, alignment_pixel, alignment_scale, load_summary, normal_columns,
                    per_frame_columns, read_timings, score)

__all__ = ["ESTIMATION_ANCHOR_M", "FCN", "FCN_CHECKPOINT", "FCN_TRAIN_COMMAND", "NET", "ORACLE", "OURS",
           "RUNNER_KEYS", "Base", "Method", "MethodSpec", "as_spec", "check_available", "load_method",
           "load_network_method", "method_names", "oracle_cues", "BenchmarkSet", "DEPTH_SCALE", "FORMATS",
           "PredictReport", "method_dir", "predict", "prediction_path", "sparsify_raw", "PROTOCOL_NOTE",
           "alignment_pixel", "alignment_scale", "load_summary", "normal_columns", "per_frame_columns",
           "read_timings", "score", "STEPS", "run_benchmark", "expand_sparse", "parse_counts"]

STEPS = ("predict", "score", "all")


def _earlier_summaries(out: Path, ds, *, skip: set, log=None) -> dict[str, dict]:
    """The other methods' OUT/*/summary.json scored on the same frames of the same data (their frames digest
    equal to this run's), by label: a benchmark built up over several invocations keeps every row of its
    summary tables; a method scored on other frames or an older dataset is left out of them."""
    from .score import frames_digest, read_summary

    digest, found, other, renetted = frames_digest(ds), {}, [], []
    for path in sorted(Path(out).glob("*/summary.json")):
        try:
            s = read_summary(path)
        except (OSError, ValueError, AttributeError):
            continue
        method = s.get("method") if isinstance(s, dict) else None
        label = method.get("label") if isinstance(method, dict) else None
        if not label or label in skip:
            continue
        if s.get("frames_digest") != digest:
            other.append(label)
        elif _network_changed(path.parent):
            renetted.append(label)
        else:
            found[label] = s
    if other and log is not None:
        log(f"[benchmark] not in the tables: {', '.join(other)}, scored in {out} on other frames, other data or "
            "another ground truth (or by an older depthfill); score them again (--step score) to list them")
    if renetted and log is not None:
        log(f"[benchmark] not in the tables: {', '.join(renetted)}, whose network file changed since its predictions "
            "were made (retrained in place?); predict it again with --overwrite to list it")
    return found


def _network_changed(mdir: Path) -> bool:
    """Whether the network file a method folder's predictions were made with (method.json's network_sha256) is
    another one now (rewritten, or gone)."""
    import json

    from .predict import _network_sha256

    try:
        record = json.loads((mdir / "method.json").read_text())
        made_with = record.get("network_sha256")
        if not made_with:
            return False
        return _network_sha256(as_spec(record["method"]["spec"])) != made_with
    except (OSError, ValueError, KeyError, TypeError, InputError):
        return True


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
    if step not in STEPS:
        raise InputError(f"step must be one of {STEPS}, got {step!r}")
    if fmt not in FORMATS:
        raise InputError(f"format must be one of {FORMATS}, got {fmt!r}")
    if paper is not None and paper not in tables.PAPER_TABLES:
        raise InputError(f"paper must be one of {', '.join(tables.PAPER_TABLES)}, got {paper!r}")
    if isinstance(methods, str):  # "smooth,pde", as the command line takes them
        methods = [m.strip() for m in methods.split(",") if m.strip()]
    specs = [as_spec(m) for m in methods]
    if not specs:
        raise InputError("no methods given")
    labels = [s.label for s in specs]
    if len(set(labels)) != len(labels):
        raise InputError(f"methods repeat: {', '.join(labels)}")
    if isinstance(panels, bool) or not isinstance(panels, int) or panels < 0:
        raise InputError(f"panels must be a whole number >= 0, got {panels!r}")
    if step in ("predict", "all"):
        for spec in specs:
            check_available(spec, out=out)
    say = log or (lambda _msg: None)
    t0 = time.perf_counter()
    ds = _as_set(dataset, split, frames)
    out = Path(out)
    if out.resolve().is_relative_to(ds.root):
        raise InputError(f"--out {out} is inside the dataset {ds.root}: the benchmark's files would be mixed with "
                         "its frames; write them elsewhere")
    if step == "score" and not out.is_dir():
        raise InputError(f"{out}: no benchmark folder to score (run the predict step first)")
    if frames is not None and int(frames) > len(ds):
        say(f"[benchmark] split {ds.split!r} of {ds.root} has {len(ds)} frames: all of them are evaluated, not "
            f"{frames}")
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
        earlier = _earlier_summaries(out, ds, skip=set(summaries), log=say)
        if earlier:
            say(f"[benchmark] summary.md / summary.csv also list {', '.join(earlier)}, scored earlier in {out} on "
                "the same frames")
        every = [summaries[s.label] for s in specs] + list(earlier.values())  # the tables and plots show them all
        files += tables.write_summary_tables(out, every)
        if paper is not None:
            files.append(tables.write_paper_comparison(out / f"paper_{paper}.md", paper, every))
        if plots:
            if plot_files.have_matplotlib():
                files += plot_files.plot_benchmark(out, every)
            else:
                say("[benchmark] matplotlib is not installed (pip install 'depthfill[bench]'): no plots")
        if panels:
            files += plot_files.write_panels(out, ds, specs, n=int(panels))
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
