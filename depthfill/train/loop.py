"""The training loop: RMSprop (as the original), step decay, bf16 autocast on the CPU, CSV logs, periodic
validation, checkpoints and exact resume.

Output folder (``out``, default runs/train/<name>)::

    config.yaml   the resolved config          train.csv  step, lr, losses, images/s, elapsed
    val.csv       validation metrics per step  last.pt    training state (model fp32 + optimizer), for --resume
    best.pt       fp16 model with the best validation median angle (all pixels)
    model.pt      fp16 model at the end        summary.json  iterations, wall time, final metrics
    model.onnx    model.pt as an ONNX graph (color-only networks, where the onnx package is installed), for
                  runtime="auto" / "onnx" (depthfill.model.ort)
    data.json     the sha256 of each dataset source's manifest.json (--resume refuses a dataset changed since)
"""
from __future__ import annotations

import csv
import dataclasses
import json
import math
import os
import random
import shutil
import sys
import time
from pathlib import Path

import numpy as np
import torch
import yaml

from ..errors import InputError
from ..io.atomic import atomic_open, json_safe, temporary_output, write_text
from ..model import ModelConfig, Predictor, build_model, save_model
from ..model.predictor import use_bf16
from ..model.checkpoint import model_from_checkpoint, read_checkpoint
from ..solve import OFFSETS8
from . import distributed
from .data import BatchSampler, FramePool, open_source
from .losses import MultiTaskLoss

TRAIN_FORMAT = "depthfill-train-1"


def seed_everything(seed: int) -> None:
    random.seed(seed)
    np.random.seed(seed % 2 ** 32)
    torch.manual_seed(seed)


def make_optimizer(params, o: dict) -> torch.optim.Optimizer:
    """RMSprop (lr, alpha, eps, momentum, weight_decay) or Adam (lr, eps, weight_decay; its betas are torch's:
    optim.alpha and optim.momentum are RMSprop's, and a value other than their defaults is warned)."""
    name = o["name"].lower()
    if name == "rmsprop":
        return torch.optim.RMSprop(params, lr=o["lr"], alpha=o["alpha"], eps=o["eps"], momentum=o["momentum"],
                                   weight_decay=o["weight_decay"])
    if name == "adam":
        if o.get("alpha", 0.99) != 0.99 or o.get("momentum", 0.0) != 0.0:
            print("[train] warning: optim.alpha and optim.momentum are RMSprop's and do nothing with optim.name "
                  "adam", file=sys.stderr)
        return torch.optim.Adam(params, lr=o["lr"], eps=o["eps"], weight_decay=o["weight_decay"])
    raise InputError(f"optim.name must be rmsprop or adam, got {o['name']!r}")


def lr_factor(step: int, o: dict) -> float:
    """lr multiplier at ``step``: linear warm-up over ``warmup`` steps, then x decay_factor every decay_every."""
    f = o["decay_factor"] ** (step // max(1, int(o["decay_every"])))
    if o.get("warmup"):
        f *= min(1.0, (step + 1) / o["warmup"])
    return f


def load_training_state(path) -> dict:
    """Read a training checkpoint (``last.pt``) with ``torch.load(weights_only=True)``: tensors, plain
    containers, numbers and strings only, so a crafted file cannot run code. InputError if it is missing,
    unreadable, holds anything else, or is not a depthfill training state."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"training state {path} does not exist")
    try:
        ck = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # UnpicklingError for disallowed globals, RuntimeError/EOFError for corrupt files
        first = str(exc).strip().splitlines()[0][:200] if str(exc).strip() else type(exc).__name__
        raise InputError(f"training state {path} cannot be loaded safely (only tensors and plain data are "
                         f"accepted): {first}") from None
    if not isinstance(ck, dict) or ck.get("format") != TRAIN_FORMAT:
        raise InputError(f"{path} is not a depthfill training state (format {TRAIN_FORMAT!r})")
    return ck


def init_from_checkpoint(model: torch.nn.Module, path) -> list[str]:
    """Copy every weight of the checkpoint whose name and shape match; returns the names left as initialised.

    A convolution that reads more input channels than the checkpoint's (a color network extended with more
    inputs, e.g. "color+rawnormals") takes the checkpoint's weights for the first channels and zeros for the
    new ones, so the extended network starts out computing exactly what the checkpoint's did. A compact network
    narrower than the checkpoint's (``model.width`` smaller, all else the same) starts from the checkpoint's most
    important channels (depthfill.model.narrow.narrow_compact)."""
    if not Path(path).is_file():
        raise InputError(f"init_from: checkpoint {path} does not exist (train the run that makes it first, or set "
                         "init_from: null)")
    ckpt = read_checkpoint(path)
    state = _narrowed(ckpt, model) or ckpt["state_dict"]
    own = model.state_dict()
    loaded = {k: v.to(own[k].dtype) for k, v in state.items() if k in own and own[k].shape == v.shape}
    for k, v in state.items():
        o = own.get(k)
        if (k not in loaded and o is not None and o.ndim == 4 and v.ndim == 4 and o.shape[0] == v.shape[0]
                and o.shape[2:] == v.shape[2:] and o.shape[1] > v.shape[1]):
            w = torch.zeros_like(o)
            w[:, :v.shape[1]] = v.to(o.dtype)
            loaded[k] = w
    own.update(loaded)
    model.load_state_dict(own)
    return sorted(set(own) - set(loaded))


def _narrowed(ckpt: dict, model: torch.nn.Module) -> dict | None:
    """The checkpoint's weights narrowed to ``model``'s width when ``model`` is the same compact network but
    narrower; None otherwise."""
    cfg = getattr(model, "config", None)
    try:
        src = ModelConfig.from_dict(ckpt["config"])
    except (InputError, TypeError, KeyError, AttributeError):
        return None
    if src.arch != "compact" or not isinstance(cfg, ModelConfig) or cfg.width >= src.width \
            or dataclasses.replace(src, width=cfg.width) != cfg:
        return None
    from ..model.narrow import narrow_compact

    wide, _ = model_from_checkpoint(ckpt)
    return narrow_compact(wide.eval(), cfg.width)[0].state_dict()


def _step_of(row: dict) -> int | None:
    try:
        return int(row["step"])
    except (KeyError, TypeError, ValueError):
        return None


class _CSV:
    """A CSV log appended row by row (each row flushed and fsync'ed). On resume the rows written after the
    checkpoint, and a partial last row left by a kill, are dropped; the kept rows are rewritten atomically."""

    def __init__(self, path: Path, *, keep_until: int | None = None) -> None:
        self.path, self.fields = path, None
        if keep_until is not None and path.is_file():  # resume: drop rows written after the checkpoint
            with open(path, newline="") as fh:
                reader = csv.DictReader(fh)
                rows = [r for r in reader if None not in r and None not in r.values()]
            rows = [r for r in rows if _step_of(r) is not None and _step_of(r) <= keep_until]
            if rows:
                self.fields = list(rows[0].keys())
                with atomic_open(path, "w", newline="") as fh:
                    w = csv.DictWriter(fh, self.fields)
                    w.writeheader()
                    w.writerows(rows)
            else:
                path.unlink()
        elif path.is_file():
            path.unlink()

    def write(self, row: dict) -> None:
        new = self.fields is None
        if new:
            self.fields = list(row.keys())
        with open(self.path, "a", newline="") as fh:
            w = csv.DictWriter(fh, self.fields, extrasaction="ignore")
            if new:
                w.writeheader()
            w.writerow(row)
            fh.flush()
            os.fsync(fh.fileno())


def _flatten(d: dict, prefix: str = "", sep: str = "_") -> dict:
    """A nested dict as one level, the keys joined by ``sep`` ("a_b" for the CSV logs, "a.b" for configs)."""
    out = {}
    for k, v in d.items():
        if isinstance(v, dict):
            out.update(_flatten(v, f"{prefix}{k}{sep}", sep))
        else:
            out[f"{prefix}{k}"] = v
    return out


def validate(model: torch.nn.Module, mconfig: ModelConfig, frames, *, bf16: bool, max_frames=None,
             device: str | torch.device = "cpu") -> dict:
    """Metrics of the model on validation frames, through the same Predictor as inference."""
    from .evaluate import evaluate_predictor  # (here: `python -m depthfill.train.evaluate` imports this package)

    was_training = model.training
    pred = Predictor(model, mconfig, device=device, precision="bf16" if bf16 else "fp32")
    res = evaluate_predictor(pred, frames, max_frames=max_frames)
    model.train(was_training)
    return res


#: The files a training run writes into its folder (``overwrite`` replaces them), and its TensorBoard folder.
RUN_FILES = ("last.pt", "best.pt", "model.pt", "model.onnx", "summary.json", "train.csv", "val.csv", "config.yaml",
             "data.json")
RUN_DIRS = ("tb",)
#: Settings a resumed run may change (how it logs, validates and checkpoints, how long it runs); any other
#: difference from the run's config.yaml would not apply to the state it resumes (the optimiser's learning rate,
#: the data it samples), so it is refused.
RESUMABLE_CHANGES = ("name", "out", "train.iterations", "train.threads", "train.progress", "train.tensorboard",
                     "train.log_every", "train.val_every", "train.ckpt_every", "data.cache", "data.val_max_frames")


def output_folder(cfg: dict, out=None) -> Path:
    """Where a run writes: ``out``, else the config's ``out``, else runs/train/<name>."""
    return Path(out or cfg.get("out") or Path("runs/train") / cfg["name"])


#: The hidden folder inside a run's folder that holds the earlier run's files during an ``overwrite``
#: (:class:`_SetAside`), followed by the process id.
_ASIDE_PREFIX = ".overwritten-"


class _SetAside:
    """``overwrite``: the earlier run's files (:data:`RUN_FILES`, :data:`RUN_DIRS`) moved into a hidden folder in
    ``out`` once the new run is ready to train, so it starts clean and nothing is lost yet; :meth:`restore` puts
    them back (the new run failed or was interrupted before its first checkpoint), :meth:`discard` deletes them
    (it has one)."""

    def __init__(self, out: Path) -> None:
        self.out, self.folder = out, out / f"{_ASIDE_PREFIX}{os.getpid()}"
        self.folder.mkdir(exist_ok=True)
        self.moved = []
        for name in RUN_FILES + RUN_DIRS:
            if (out / name).exists():
                os.replace(out / name, self.folder / name)
                self.moved.append(name)
        self.done = False

    def restore(self) -> None:
        if self.done:
            return
        self.done = True
        _put_back(self.out, self.folder)

    def discard(self) -> None:
        if self.done:
            return
        self.done = True
        shutil.rmtree(self.folder, ignore_errors=True)


def _put_back(out: Path, folder: Path) -> None:
    """The run files in ``folder`` (a set-aside run) back into ``out``, replacing the new run's."""
    for name in RUN_FILES + RUN_DIRS:  # every run file in ``out`` is the new run's (the earlier ones are aside)
        p = out / name
        if p.is_dir():
            shutil.rmtree(p)
        elif p.exists():
            p.unlink()
    for p in folder.iterdir():
        os.replace(p, out / p.name)
    shutil.rmtree(folder, ignore_errors=True)


def _recover_set_aside(out: Path) -> None:
    """A set-aside folder whose process died (an ``overwrite`` killed by SIGKILL): its run goes back where the
    new run has no checkpoint yet, else it is deleted."""
    from ..io.atomic import _alive

    if not out.is_dir():
        return
    for folder in out.glob(f"{_ASIDE_PREFIX}*"):
        pid = folder.name[len(_ASIDE_PREFIX):]
        if not folder.is_dir() or not pid.isdigit() or _alive(int(pid)):
            continue
        if (out / "last.pt").is_file() or (out / "model.pt").is_file():
            shutil.rmtree(folder, ignore_errors=True)
        else:
            _put_back(out, folder)
            print(f"[train] {out}: restored the run that an interrupted --overwrite (process {pid}) had set aside",
                  file=sys.stderr)


def _foreign_files(out: Path) -> list[str]:
    """The entries of ``out`` that are not a training run's (:data:`RUN_FILES`, :data:`RUN_DIRS`, the temporary
    files of its atomic writes, the hidden folder of an ``overwrite`` in progress, and ``*.log`` files: the log a
    script sends the run's output to, e.g. benchmarks/paper_experiments.sh's train_cli.log)."""
    from ..io.atomic import TEMP_RE

    if not out.is_dir():
        return []
    return sorted(p.name for p in out.iterdir() if p.name not in RUN_FILES + RUN_DIRS and not p.name.endswith(".log")
                  and not TEMP_RE.match(p.name) and not p.name.startswith(_ASIDE_PREFIX))


def _check_out(out: Path, cfg: dict, *, resume: bool, overwrite: bool) -> dict | None:
    """The output folder's state against what is asked, before anything is written: a folder holding files that
    are not a run's is refused (without ``overwrite``, which writes the run's files beside them); a folder
    holding a run is refused without ``resume`` or ``overwrite`` (its files are replaced once the new run is
    ready to train: :class:`_SetAside`); a resume whose config differs from the run's beyond
    :data:`RESUMABLE_CHANGES` is refused; a resume of a run already at ``train.iterations`` does nothing and
    returns its summary (None otherwise: train)."""
    from ..io.atomic import check_output_folder

    check_output_folder(out, what="the training output folder")
    _recover_set_aside(out)
    foreign = _foreign_files(out)
    if foreign and not overwrite:
        shown = ", ".join(foreign[:5]) + (f" and {len(foreign) - 5} more" if len(foreign) > 5 else "")
        raise InputError(f"{out} is not empty and holds files that are not a training run's ({shown}): give "
                         "another --out (a new or empty folder), or --overwrite to write the run's files beside "
                         "them")
    ran = (out / "last.pt").is_file() or (out / "model.pt").is_file()
    if overwrite:
        return None
    if ran and not resume:
        raise InputError(f"{out} holds a training run: --resume continues it, --overwrite starts over (replacing "
                         "its files), or give another --out")
    if not resume or not (out / "config.yaml").is_file():
        return None
    try:
        old = yaml.safe_load((out / "config.yaml").read_text()) or {}
    except (OSError, yaml.YAMLError):
        return None
    # (the config through JSON: its tuples as lists, as YAML reads them back)
    a, b = _flatten(old, sep="."), _flatten(json.loads(json.dumps(cfg)), sep=".")
    diff = sorted(k for k in set(a) | set(b) if a.get(k) != b.get(k) and k not in RESUMABLE_CHANGES)
    if diff:
        raise InputError(f"--resume continues {out}'s run as it was configured, and these settings differ from its "
                         f"config.yaml: {', '.join(diff)}; train a new run (another --out, init_from: "
                         f"{out / 'last.pt'} to start from its weights) or --overwrite")
    summary = out / "summary.json"
    if summary.is_file() and (out / "model.pt").is_file():
        done = json.loads(summary.read_text())
        if int(done.get("iterations", 0)) >= int(cfg["train"]["iterations"]):
            print(f"[train] {out}: the run is complete at step {done['iterations']} (train.iterations "
                  f"{cfg['train']['iterations']}): nothing to do; raise --iterations to train further",
                  file=sys.stderr)
            return done
    return None


def train(cfg: dict, *, out=None, resume: bool = False, overwrite: bool = False, quiet: bool = False,
          device: str = "cpu") -> dict:
    """Train a network as ``cfg`` (a dict from depthfill.train.config.load_config) says.

    Args:
        cfg: full config (defaults merged).
        out: output folder (overrides cfg["out"]; default runs/train/<name>).
        resume: continue from out/last.pt (exactly: same batches, optimizer state, lr); the config may differ
            from the run's only in :data:`RESUMABLE_CHANGES` (InputError otherwise); a complete run is left as it is.
        overwrite: remove a run already in ``out`` and start over (without it, or ``resume``, a folder holding a
            run is an InputError).
        quiet: no progress bar.
        device: "cpu", "cuda[:N]" or "auto" (CUDA when torch sees a GPU); InputError for CUDA without one.

    Returns:
        the summary dict also written to out/summary.json.
    """
    t_start = time.perf_counter()
    out = output_folder(cfg, out)
    done = _check_out(out, cfg, resume=resume, overwrite=overwrite)
    if done is not None:
        return done
    from .._threads import thread_limits

    with thread_limits(int(cfg["train"]["threads"])):  # torch, OpenCV (augmentation, validation) and BLAS,
        # restored afterwards
        return _train(cfg, out, resume=resume, overwrite=overwrite, quiet=quiet, device=device, t_start=t_start)


def _train(cfg: dict, out: Path, *, resume: bool, overwrite: bool, quiet: bool, device: str,
           t_start: float) -> dict:
    """:func:`train` once the output folder is checked: everything that can fail on the config is built and
    checked (the device, the network, the optimiser, the data) before the folder is written to."""
    tc, oc, lc = cfg["train"], cfg["optim"], cfg["loss"]
    seed_everything(int(cfg["seed"]))
    mconfig = ModelConfig.from_dict(cfg["model"])
    model = build_model(mconfig)
    missing = init_from_checkpoint(model, cfg["init_from"]) if cfg.get("init_from") and not resume else []
    n_tensors = len(model.state_dict())
    if missing and len(missing) > n_tensors // 2:
        print(f"[train] warning: init_from {cfg['init_from']} gave only {n_tensors - len(missing)} of {n_tensors} "
              "weights (the others do not match this config's network in name or shape): the run starts mostly "
              "from scratch", file=sys.stderr)
    from ..model.device import resolve_device

    device = resolve_device(device)
    # torchrun: this rank's device and process group (SINGLE alone); rank 0 writes every file
    dist, device = distributed.setup(device, batch_size=int(tc["batch_size"]))
    main = dist.is_main
    model = model.to(device=device, memory_format=torch.channels_last).train()
    net = distributed.wrap(model, dist, device)  # DDP under torchrun; `model` is what is saved
    opt = make_optimizer(model.parameters(), oc)
    sched = torch.optim.lr_scheduler.LambdaLR(opt, lambda s: lr_factor(s, oc))
    bf16 = use_bf16(str(tc["precision"]), device)  # an explicit bf16 the device cannot run: InputError
    state = _State(model, mconfig, opt, sched, cfg, t_start)
    if resume:
        state.resume(out / "last.pt")
        if state.step > int(tc["iterations"]):
            raise InputError(f"--resume: {out / 'last.pt'} is at step {state.step}, beyond train.iterations "
                             f"{tc['iterations']}: give --iterations {state.step} or more, or train a new run from "
                             f"its weights (another --out, init_from: {out / 'last.pt'})")
    loss_fn = MultiTaskLoss(lc["weights"], class_weights=lc["class_weights"], pixel_set=lc["pixels"],
                            offsets=OFFSETS8, unobserved_weight=lc["unobserved_weight"],
                            normal_loss=lc["normal_loss"])
    pool, val_frames, sampler = _training_data(cfg, mconfig)
    data = data_fingerprints(cfg)
    if resume and (out / "data.json").is_file():
        try:
            before = json.loads((out / "data.json").read_text())
        except (OSError, ValueError):
            before = None
        changed = sorted(k for k in set(before or {}) | set(data) if (before or {}).get(k) != data.get(k))
        if before is not None and changed:
            raise InputError(f"--resume: the dataset(s) {', '.join(changed)} changed since {out}'s run started "
                             "(their manifest.json differs: rebuilt or edited): the run would go on with other "
                             f"frames; train a new run (another --out, init_from: {out / 'last.pt'}) or --overwrite")
    # everything is checked: the folder may change now (an earlier run's files set aside, not yet deleted)
    aside = None
    if main:
        from ..io.atomic import remove_stale_temporaries

        out.mkdir(parents=True, exist_ok=True)
        remove_stale_temporaries(out)
        if overwrite:
            aside = _SetAside(out)
    try:
        if main:
            write_text(out / "data.json", json.dumps(data, indent=1, sort_keys=True) + "\n")
        return _loop(cfg, out, state, net, model, mconfig, loss_fn, opt, sched, pool, val_frames, sampler, dist,
                     device=device, bf16=bf16, resume=resume, quiet=quiet, missing=missing, aside=aside)
    except BaseException:
        if aside is not None:
            aside.restore()
        raise


def _loop(cfg, out, state, net, model, mconfig, loss_fn, opt, sched, pool, val_frames, sampler, dist, *, device,
          bf16, resume, quiet, missing, aside) -> dict:
    """The training steps, validations and checkpoints, then model.pt and summary.json."""
    tc, oc = cfg["train"], cfg["optim"]
    main = dist.is_main
    if main:
        write_text(out / "config.yaml", yaml.safe_dump(cfg, sort_keys=False))
    logs = _Logs(out, main=main, keep_until=state.step if resume else None, tensorboard=bool(tc.get("tensorboard")))
    bar = None
    if tc["progress"] and not quiet and main:
        from tqdm import tqdm
        bar = tqdm(total=tc["iterations"], initial=state.step, desc=cfg["name"], dynamic_ncols=True)
    meter = _LossMeter()
    last_val = None
    while state.step < tc["iterations"]:
        batch = sampler.batch(state.step, part=dist.part)
        lr = opt.param_groups[0]["lr"]  # this step's (the scheduler moves it on after the step)
        total, parts = _train_step(net, loss_fn, opt, sched, batch, device=device, bf16=bf16, step=state.step)
        state.step += 1
        meter.add({"loss": total, **parts}, lr=lr)
        if bar:
            bar.update(1)
            bar.set_postfix(loss=f"{total.item():.4f}")
        final = state.step == tc["iterations"]
        if state.step % tc["log_every"] == 0 or final:
            logs.train(meter.row(state, dist, batch_size=tc["batch_size"]))
        if state.step % tc["val_every"] == 0 or final:
            t_val = time.perf_counter()
            last_val = None
            if val_frames and main:
                last_val = _validate(state, val_frames, logs, out=out, bf16=bf16, device=device,
                                     max_frames=cfg["data"]["val_max_frames"])
            if last_val and last_val.get("normals") and not quiet and main:
                n = last_val["normals"]
                line = (f"step {state.step}: val median {n['all']['median']:.2f} deg all, "
                        f"{n['holes']['median']:.2f} deg in holes")
                if bar:
                    bar.write(line)
                else:  # train.progress: false (the recipes' setting) still says how validation goes
                    print(f"[train] {line}", file=sys.stderr, flush=True)
            meter.pause(time.perf_counter() - t_val)  # validation time is not training time
        if main and (state.step % tc["ckpt_every"] == 0 or final):
            state.checkpoint(out / "last.pt")
            if aside is not None:  # the new run has its first checkpoint: the earlier run's files go
                aside.discard()
                aside = None
    if bar:
        bar.close()
    wall = state.elapsed()
    onnx_note = None
    if main and not all(bool(torch.isfinite(t).all()) for t in model.state_dict().values() if t.is_floating_point()):
        raise InputError(f"training diverged: the network's weights are not finite at step {state.step} (the loss "
                         f"stayed finite); lower optim.lr (now {oc['lr']:g}). No model.pt was written; {out}/last.pt "
                         "holds the diverged state (--overwrite starts over)")
    if main:
        save_model(out / "model.pt", model, mconfig,
                   meta={"step": state.step, "name": cfg["name"], "wall_s": round(wall, 1)})
        onnx_note = _export_onnx(out / "model.pt", mconfig)
    summary = {"name": cfg["name"], "iterations": state.step, "wall_s": round(wall, 1), "onnx": onnx_note,
               "precision": "bf16" if bf16 else "fp32", "train_frames": len(pool), "val_frames": len(val_frames),
               "init_missing": missing, "best_val_median_all": state.best,
               "best_val_criterion": best_criterion(mconfig, last_val)[0] if last_val else None, "final_val": last_val,
               "world_size": dist.world_size}
    if main:
        write_text(out / "summary.json", json.dumps(json_safe(summary), indent=1))
    logs.close()
    distributed.barrier(dist)  # the other ranks end once rank 0 has written everything
    distributed.cleanup(dist)
    return summary


def _export_onnx(checkpoint: Path, mconfig: ModelConfig) -> str:
    """model.onnx beside the final model.pt (depthfill.model.ort.export_onnx), so that runtime="auto" can run the
    trained network on ONNX Runtime; returns the file name, or why there is none (a network that reads depth,
    the ``onnx`` package not installed, an architecture the exporter cannot trace)."""
    if mconfig.inputs != "color":
        return f"not exported: the network reads {mconfig.inputs!r} (ONNX export takes color-only networks)"
    try:
        import onnx  # noqa: F401
    except ImportError:
        return "not exported: the onnx package is not installed (pip install onnx)"
    from ..model.ort import export_onnx

    try:
        return export_onnx(checkpoint).name
    except Exception as exc:  # an optional extra: the trained model.pt stands either way
        # (the paper's VGG SegNet: torch.onnx's tracing exporter cannot express its max-unpooling)
        return f"not exported: {type(exc).__name__}: {str(exc).splitlines()[0][:200]}"


@dataclasses.dataclass
class _State:
    """What a run carries from step to step: what last.pt holds (:meth:`checkpoint`) and ``--resume`` restores."""

    model: torch.nn.Module
    mconfig: ModelConfig
    opt: torch.optim.Optimizer
    sched: torch.optim.lr_scheduler.LRScheduler
    cfg: dict
    t_start: float
    step: int = 0
    best: float = math.inf
    elapsed0: float = 0.0

    def elapsed(self, now: float | None = None) -> float:
        """Seconds of training, the earlier runs of a resumed one included."""
        return self.elapsed0 + (time.perf_counter() if now is None else now) - self.t_start

    def checkpoint(self, path: Path) -> None:
        # plain containers, numbers, strings and tensors only: loadable with weights_only=True
        with temporary_output(path) as tmp:
            torch.save({"format": TRAIN_FORMAT, "config": self.mconfig.to_dict(),
                        "state_dict": self.model.state_dict(), "optimizer": self.opt.state_dict(),
                        "scheduler": self.sched.state_dict(), "step": self.step, "best": self.best,
                        "elapsed": self.elapsed(), "torch_rng": torch.get_rng_state(), "train_config": self.cfg}, tmp)

    def resume(self, path: Path) -> None:
        """Continue from the training state at ``path``; InputError if it is missing or of another model."""
        if not path.is_file():
            raise InputError(f"--resume: {path} does not exist")
        ck = load_training_state(path)
        try:
            self.model.load_state_dict(ck["state_dict"])
            self.opt.load_state_dict(ck["optimizer"])
            self.sched.load_state_dict(ck["scheduler"])
            self.step, self.best = int(ck["step"]), float(ck.get("best", math.inf))
            self.elapsed0 = float(ck.get("elapsed", 0.0))
            torch.set_rng_state(ck["torch_rng"])
        except (KeyError, TypeError, ValueError, RuntimeError) as exc:
            raise InputError(f"--resume: {path} does not match this config's model/optimizer "
                             f"({type(exc).__name__}: {str(exc).splitlines()[0][:200]})") from None


def _training_data(cfg: dict, mconfig: ModelConfig) -> tuple[FramePool, list, BatchSampler]:
    """(the training frames, the validation frames, the sampler of the training batches) as cfg["data"] says."""
    dc, tc = cfg["data"], cfg["train"]
    if not dc["train"]:
        raise InputError("config data.train lists no source")
    size = tuple(dc["size"]) if dc["size"] else None
    crop = tuple(dc["crop"]) if dc["crop"] else None
    for s in (size, crop):
        if s and (s[0] % mconfig.multiple or s[1] % mconfig.multiple):
            raise InputError(f"data size/crop {s} must be multiples of {mconfig.multiple}")
    sources = [open_source(s) for s in dc["train"]]
    _check_sizes(sources, size, crop, mconfig)
    pool = FramePool(sources, size=size, normal_target=dc["normal_target"],
                     cache=dc["cache"], raw_normals=mconfig.uses_raw_normals)
    if len(pool) < int(tc["batch_size"]):
        print(f"[train] warning: {len(pool)} training frames for a batch of {tc['batch_size']}: every batch "
              "repeats frames", file=sys.stderr)
    from .._sampling import evenly_spaced

    refs = [(src, i) for src in (open_source(s) for s in dc["val"]) for i in range(len(src))]
    # only the frames validation scores are read (data.val_max_frames of them, evenly spaced, as it picks them)
    val_frames = [refs[k][0][refs[k][1]] for k in evenly_spaced(len(refs), dc["val_max_frames"]).tolist()]
    sampler = BatchSampler(pool, batch_size=tc["batch_size"], seed=int(cfg["seed"]), inputs=mconfig.inputs,
                           flip=dc["flip"], color_jitter=dc["color_jitter"], crop=crop,
                           photometric=dc["photometric"], roll=dc["roll"], hue=dc["hue"])
    return pool, val_frames, sampler


def data_fingerprints(cfg: dict) -> dict[str, str | None]:
    """{dataset path: sha256 of its manifest.json} of every dataset source of ``cfg`` (train and val): a run keeps
    them in OUT/data.json, and ``--resume`` refuses a dataset rebuilt or edited since (its manifest changes)."""
    import hashlib

    out: dict[str, str | None] = {}
    for split in ("train", "val"):
        for spec in cfg["data"][split]:
            if spec.get("kind", "dataset") == "dataset":
                m = Path(spec["path"]) / "manifest.json"
                out[str(spec["path"])] = hashlib.sha256(m.read_bytes()).hexdigest() if m.is_file() else None
    return out


def _check_sizes(sources: list, size, crop, mconfig: ModelConfig) -> None:
    """The training sources' frame sizes against ``data.size`` / ``data.crop`` and the network, before any frame
    is loaded: sources of several sizes need a ``data.size``; the size trained at must be multiples of the
    network's; a ``data.size`` of another aspect ratio (height and width swapped) is refused; a training width
    other than ``model.native_width`` (the width validation and inference run the network at) is warned."""
    m = mconfig.multiple
    sizes: dict[tuple[int, int], list[str]] = {}
    for src in sources:
        sizes.setdefault(frame_size(src), []).append(str(getattr(src, "path", None) or type(src).__name__))
    if size is None and len(sizes) > 1:
        listed = "; ".join(f"{h}x{w} (H x W): {', '.join(names)}" for (h, w), names in sizes.items())
        raise InputError(f"the training sources have frames of several sizes ({listed}): set data.size: [H, W] "
                         "to resize them all to one")
    for (h, w), names in sizes.items():  # (a milder change, e.g. 240x320 -> 128x160, is the intrinsics' too)
        if size is not None and abs(size[1] / size[0] - w / h) > 0.1 * w / h:
            if abs(size[0] / size[1] - w / h) <= 0.1 * w / h:
                fix = f"(height and width swapped?): give data.size [{size[1]}, {size[0]}]"
            else:
                fix = (f"(W/H {w / h:.3g} stored): give a data.size of their shape, e.g. "
                       f"[{max(m, round(size[1] * h / w / m) * m)}, {size[1]}]")
            raise InputError(f"data.size {list(size)} (H, W) changes the aspect ratio of {names[0]}'s {h}x{w} "
                             f"(H x W) frames {fix}")
    h, w = tuple(size) if size is not None else next(iter(sizes))
    if size is None and crop is None and (h % m or w % m):
        raise InputError(f"the training frames are {h}x{w} (H x W), and the network needs multiples of {m}: set "
                         f"data.crop [{h // m * m}, {w // m * m}] (random crops of that size: the geometry is kept), "
                         f"or data.size (resizes them, changing the aspect ratio a little)")
    if crop is not None and (crop[0] > h or crop[1] > w):
        raise InputError(f"data.crop {list(crop)} is larger than the {h}x{w} (H x W) frames trained on")
    if w != mconfig.native_width:
        print(f"[train] warning: training at {w} px wide, but validation (best.pt) and inference run the network "
              f"at model.native_width {mconfig.native_width} px: set model.native_width: {w} unless a later stage "
              "trains at that width", file=sys.stderr)


def frame_size(source) -> tuple[int, int]:
    """(height, width) of a training source's frames as stored: a dataset's manifest intrinsics (else its first
    frame), a toy source's settings."""
    if hasattr(source, "height") and hasattr(source, "width"):
        return int(source.height), int(source.width)
    K = getattr(source, "intrinsics", None)
    if K is not None and K.width and K.height:
        return int(K.height), int(K.width)
    return tuple(int(v) for v in source[0]["color"].shape[:2])


def _train_step(net: torch.nn.Module, loss_fn: MultiTaskLoss, opt: torch.optim.Optimizer, sched, batch: dict, *,
                device: torch.device, bf16: bool, step: int) -> tuple[torch.Tensor, dict]:
    """One optimiser step on one batch: (the total loss, {head: loss}) before the step."""
    if device.type != "cpu":
        batch = {k: v.to(device, non_blocking=True) if torch.is_tensor(v) else v for k, v in batch.items()}
    x = batch["input"].contiguous(memory_format=torch.channels_last)
    with torch.autocast(device.type, dtype=torch.bfloat16, enabled=bf16):
        outputs = net(x)
    total, parts = loss_fn(outputs, batch)
    if not torch.isfinite(total):
        raise InputError(f"training diverged: the loss is {total.item()} at step {step}; lower optim.lr")
    opt.zero_grad(set_to_none=True)
    total.backward()
    opt.step()
    sched.step()
    return total, parts


class _LossMeter:
    """The losses summed between two rows of train.csv, and the clock of the images/s."""

    def __init__(self) -> None:
        self.sums: dict[str, float] = {}
        self.count = 0
        self.restart_clock()

    def restart_clock(self) -> None:
        self.t0 = time.perf_counter()
        self.lr = None

    def pause(self, seconds: float) -> None:
        """Leave ``seconds`` (a validation between two rows) out of the images/s."""
        self.t0 += seconds

    def add(self, losses: dict, *, lr: float | None = None) -> None:
        for k, v in losses.items():
            self.sums[k] = self.sums.get(k, 0.0) + float(v.detach())
        self.count += 1
        self.lr = lr

    def row(self, state: _State, dist, *, batch_size: int) -> dict:
        """The train.csv row at ``state.step`` (the mean losses of the global batch); starts the next one."""
        sums = distributed.mean_over_ranks(self.sums, dist)
        now = time.perf_counter()
        row = {"step": state.step, "lr": self.lr if self.lr is not None else state.opt.param_groups[0]["lr"],
               **{k: round(v / self.count, 6) for k, v in sums.items()},
               "images_per_s": round(self.count * batch_size / max(now - self.t0, 1e-9), 3),
               "elapsed_s": round(state.elapsed(now), 1)}
        self.sums, self.count = {}, 0
        self.restart_clock()
        return row


class _Logs:
    """train.csv, val.csv and the optional TensorBoard events; on ranks other than 0, nothing."""

    def __init__(self, out: Path, *, main: bool, keep_until: int | None, tensorboard: bool) -> None:
        self.train_csv = _CSV(out / "train.csv", keep_until=keep_until) if main else distributed.NullLog()
        self.val_csv = _CSV(out / "val.csv", keep_until=keep_until) if main else distributed.NullLog()
        self.tb = None
        if tensorboard and main:
            try:
                from torch.utils.tensorboard import SummaryWriter
                self.tb = SummaryWriter(str(out / "tb"))
            except ImportError:
                print("[train] warning: train.tensorboard is on but tensorboard is not installed (pip install "
                      "tensorboard): no events are written; train.csv and val.csv hold the same numbers",
                      file=sys.stderr)
                self.tb = None

    def train(self, row: dict) -> None:
        self.train_csv.write(row)
        if self.tb:
            for k, v in row.items():
                if k != "step":
                    self.tb.add_scalar(f"train/{k}", v, row["step"])

    def val(self, row: dict) -> None:
        self.val_csv.write(row)
        if self.tb:
            for k, v in row.items():
                if k != "step" and isinstance(v, (int, float)):
                    self.tb.add_scalar(f"val/{k}", v, row["step"])

    def close(self) -> None:
        if self.tb:
            self.tb.close()


def _validate(state: _State, val_frames, logs: _Logs, *, out: Path, bf16: bool, device, max_frames) -> dict:
    """Validation metrics at ``state.step``, logged; best.pt written when the median angle (all pixels) improved."""
    t0 = time.perf_counter()
    res = validate(state.model, state.mconfig, val_frames, bf16=bf16, max_frames=max_frames, device=device)
    row = {"step": state.step, **_flatten({k: res[k] for k in ("normals", "boundaries", "depth") if k in res}),
           "val_s": round(time.perf_counter() - t0, 2)}
    logs.val(row)
    name, value = best_criterion(state.mconfig, res)
    if value is not None and value < state.best:
        state.best = value
        meta = {"step": state.step, "criterion": name, "value": value}
        if name == BEST_NORMALS:
            meta.update(val_median_all=value, val_median_holes=res["normals"]["holes"]["median"])
        save_model(out / "best.pt", state.model, state.mconfig, meta=meta)
    return res


#: What best.pt is chosen by: the normals' median angle on all val pixels (degrees), or, for a network without a
#: normal head (the FCN), its depth's Rel on all val pixels.
BEST_NORMALS, BEST_DEPTH = "val normals median, all pixels (deg)", "val depth Rel, all pixels"


def best_criterion(mconfig: ModelConfig, res: dict) -> tuple[str, float | None]:
    """(name, value; lower is better) of a validation result for choosing best.pt; value None when the network
    has neither head or the value is not finite."""
    if "normals" in mconfig.outputs:
        name, value = BEST_NORMALS, res["normals"]["all"]["median"]
    elif "depth" in res:
        name, value = BEST_DEPTH, res["depth"]["all"]["rel"]
    else:
        return "none", None
    return name, (float(value) if value is not None and math.isfinite(value) else None)
