"""The training loop: RMSprop (as the original), step decay, bf16 autocast on the CPU, CSV logs, periodic
validation, checkpoints and exact resume.

Output folder (``out``, default runs/train/<name>)::

    config.yaml   the resolved config          train.csv  step, lr, losses, images/s, elapsed
    val.csv       validation metrics per step  last.pt    training state (model fp32 + optimizer), for --resume
    best.pt       fp16 model with the best validation median angle (all pixels)
    model.pt      fp16 model at the end        summary.json  iterations, wall time, final metrics
"""
from __future__ import annotations

import csv
import json
import math
import os
import random
import time
from pathlib import Path

import numpy as np
import torch
import yaml

from ..errors import InputError
from ..io.atomic import atomic_open, temporary_output, write_text
from ..model import ModelConfig, Predictor, bf16_supported, build_model, save_model
from ..model.checkpoint import read_checkpoint
from ..solve import OFFSETS8
from . import distributed
from .data import BatchSampler, FramePool, open_source
from .evaluate import evaluate_predictor
from .losses import MultiTaskLoss

TRAIN_FORMAT = "depthfill-train-1"


def seed_everything(seed: int) -> None:
    random.seed(seed)
    np.random.seed(seed % 2 ** 32)
    torch.manual_seed(seed)


def make_optimizer(params, o: dict) -> torch.optim.Optimizer:
    name = o["name"].lower()
    if name == "rmsprop":
        return torch.optim.RMSprop(params, lr=o["lr"], alpha=o["alpha"], eps=o["eps"], momentum=o["momentum"],
                                   weight_decay=o["weight_decay"])
    if name == "adam":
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
    """Copy every weight of the checkpoint whose name and shape match; returns the names left as initialised."""
    state = read_checkpoint(path)["state_dict"]
    own = model.state_dict()
    loaded = {k: v.to(own[k].dtype) for k, v in state.items() if k in own and own[k].shape == v.shape}
    own.update(loaded)
    model.load_state_dict(own)
    return sorted(set(own) - set(loaded))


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


def _flatten(d: dict, prefix: str = "") -> dict:
    out = {}
    for k, v in d.items():
        if isinstance(v, dict):
            out.update(_flatten(v, f"{prefix}{k}_"))
        else:
            out[f"{prefix}{k}"] = v
    return out


def validate(model: torch.nn.Module, mconfig: ModelConfig, frames, *, bf16: bool, max_frames=None,
             device: str | torch.device = "cpu") -> dict:
    """Metrics of the model on validation frames, through the same Predictor as inference."""
    was_training = model.training
    pred = Predictor(model, mconfig, device=device, precision="bf16" if bf16 else "fp32")
    res = evaluate_predictor(pred, frames, max_frames=max_frames)
    model.train(was_training)
    return res


def train(cfg: dict, *, out=None, resume: bool = False, quiet: bool = False, device: str = "cpu") -> dict:
    """Train a network as ``cfg`` (a dict from depthfill.train.config.load_config) says.

    Args:
        cfg: full config (defaults merged).
        out: output folder (overrides cfg["out"]; default runs/train/<name>).
        resume: continue from out/last.pt (exactly: same batches, optimizer state, lr).
        quiet: no progress bar.
        device: "cpu", "cuda[:N]" or "auto" (CUDA when torch sees a GPU); InputError for CUDA without one.

    Returns:
        the summary dict also written to out/summary.json.
    """
    t_start = time.perf_counter()
    out = Path(out or cfg.get("out") or Path("runs/train") / cfg["name"])
    out.mkdir(parents=True, exist_ok=True)
    tc, oc, dc, lc = cfg["train"], cfg["optim"], cfg["data"], cfg["loss"]
    torch.set_num_threads(int(tc["threads"]))
    seed_everything(int(cfg["seed"]))
    mconfig = ModelConfig.from_dict(cfg["model"])
    model = build_model(mconfig)
    missing = []
    if cfg.get("init_from") and not resume:
        missing = init_from_checkpoint(model, cfg["init_from"])
    from ..model.device import resolve_device

    device = resolve_device(device)
    # torchrun: this rank's device and process group (SINGLE alone); rank 0 writes every file
    dist, device = distributed.setup(device, batch_size=int(tc["batch_size"]))
    main = dist.is_main
    model = model.to(device=device, memory_format=torch.channels_last).train()
    net = distributed.wrap(model, dist, device)  # DDP under torchrun; `model` is what is saved
    opt = make_optimizer(model.parameters(), oc)
    sched = torch.optim.lr_scheduler.LambdaLR(opt, lambda s: lr_factor(s, oc))
    bf16 = bf16_supported(device) if tc["precision"] == "auto" else tc["precision"] == "bf16"

    step, best, elapsed0 = 0, math.inf, 0.0
    if resume:
        ck_path = out / "last.pt"
        if not ck_path.is_file():
            raise InputError(f"--resume: {ck_path} does not exist")
        ck = load_training_state(ck_path)
        try:
            model.load_state_dict(ck["state_dict"])
            opt.load_state_dict(ck["optimizer"])
            sched.load_state_dict(ck["scheduler"])
            step, best, elapsed0 = int(ck["step"]), float(ck.get("best", math.inf)), float(ck.get("elapsed", 0.0))
            torch.set_rng_state(ck["torch_rng"])
        except (KeyError, TypeError, ValueError, RuntimeError) as exc:
            raise InputError(f"--resume: {ck_path} does not match this config's model/optimizer "
                             f"({type(exc).__name__}: {str(exc).splitlines()[0][:200]})") from None
    if main:
        write_text(out / "config.yaml", yaml.safe_dump(cfg, sort_keys=False))

    if not dc["train"]:
        raise InputError("config data.train lists no source")
    size = tuple(dc["size"]) if dc["size"] else None
    crop = tuple(dc["crop"]) if dc["crop"] else None
    for s in (size, crop):
        if s and (s[0] % mconfig.multiple or s[1] % mconfig.multiple):
            raise InputError(f"data size/crop {s} must be multiples of {mconfig.multiple}")
    pool = FramePool([open_source(s) for s in dc["train"]], size=size, normal_target=dc["normal_target"],
                     cache=dc["cache"])
    val_frames = []
    for s in dc["val"]:
        src = open_source(s)
        val_frames += [src[i] for i in range(len(src))]
    sampler = BatchSampler(pool, batch_size=tc["batch_size"], seed=int(cfg["seed"]), inputs=mconfig.inputs,
                           flip=dc["flip"], color_jitter=dc["color_jitter"], crop=crop)
    loss_fn = MultiTaskLoss(lc["weights"], class_weights=lc["class_weights"], pixel_set=lc["pixels"],
                            offsets=OFFSETS8, unobserved_weight=lc["unobserved_weight"],
                            normal_loss=lc["normal_loss"])
    train_log = _CSV(out / "train.csv", keep_until=step if resume else None) if main else distributed.NullLog()
    val_log = _CSV(out / "val.csv", keep_until=step if resume else None) if main else distributed.NullLog()
    tb = None
    if tc.get("tensorboard") and main:
        try:
            from torch.utils.tensorboard import SummaryWriter
            tb = SummaryWriter(str(out / "tb"))
        except ImportError:
            tb = None

    def save_training_state(path: Path) -> None:
        # plain containers, numbers, strings and tensors only: loadable with weights_only=True
        with temporary_output(path) as tmp:
            torch.save({"format": TRAIN_FORMAT, "config": mconfig.to_dict(), "state_dict": model.state_dict(),
                        "optimizer": opt.state_dict(), "scheduler": sched.state_dict(), "step": step,
                        "best": best, "elapsed": elapsed0 + time.perf_counter() - t_start,
                        "torch_rng": torch.get_rng_state(), "train_config": cfg}, tmp)

    def run_validation() -> dict | None:
        nonlocal best
        if not val_frames or not main:
            return None
        t0 = time.perf_counter()
        res = validate(model, mconfig, val_frames, bf16=bf16, max_frames=dc["val_max_frames"], device=device)
        row = {"step": step, **_flatten({k: res[k] for k in ("normals", "boundaries", "depth") if k in res}),
               "val_s": round(time.perf_counter() - t0, 2)}
        val_log.write(row)
        if tb:
            for k, v in row.items():
                if k != "step" and isinstance(v, (int, float)):
                    tb.add_scalar(f"val/{k}", v, step)
        med = res["normals"]["all"]["median"]
        if "normals" in mconfig.outputs and med < best:
            best = med
            save_model(out / "best.pt", model, mconfig, meta={"step": step, "val_median_all": med,
                                                               "val_median_holes": res["normals"]["holes"]["median"]})
        return res

    bar = None
    if tc["progress"] and not quiet and main:
        from tqdm import tqdm
        bar = tqdm(total=tc["iterations"], initial=step, desc=cfg["name"], dynamic_ncols=True)
    sums, count, t_log = {}, 0, time.perf_counter()
    last_val = None
    while step < tc["iterations"]:
        batch = sampler.batch(step, part=dist.part)
        if device.type != "cpu":
            batch = {k: v.to(device, non_blocking=True) if torch.is_tensor(v) else v for k, v in batch.items()}
        x = batch["input"].contiguous(memory_format=torch.channels_last)
        with torch.autocast(device.type, dtype=torch.bfloat16, enabled=bf16):
            outputs = net(x)
        total, parts = loss_fn(outputs, batch)
        if not torch.isfinite(total):
            raise FloatingPointError(f"loss is {total.item()} at step {step}; lower optim.lr")
        opt.zero_grad(set_to_none=True)
        total.backward()
        opt.step()
        sched.step()
        step += 1
        for k, v in {"loss": total, **parts}.items():
            sums[k] = sums.get(k, 0.0) + float(v.detach())
        count += 1
        if bar:
            bar.update(1)
            bar.set_postfix(loss=f"{total.item():.4f}")
        if step % tc["log_every"] == 0 or step == tc["iterations"]:
            sums = distributed.mean_over_ranks(sums, dist)  # the global batch's losses
            now = time.perf_counter()
            row = {"step": step, "lr": opt.param_groups[0]["lr"],
                   **{k: round(v / count, 6) for k, v in sums.items()},
                   "images_per_s": round(count * tc["batch_size"] / max(now - t_log, 1e-9), 3),
                   "elapsed_s": round(elapsed0 + now - t_start, 1)}
            train_log.write(row)
            if tb:
                for k, v in row.items():
                    if k != "step":
                        tb.add_scalar(f"train/{k}", v, step)
            sums, count, t_log = {}, 0, time.perf_counter()
        if step % tc["val_every"] == 0 or step == tc["iterations"]:
            last_val = run_validation()
            if last_val and bar:
                n = last_val["normals"]
                bar.write(f"step {step}: val median {n['all']['median']:.2f} deg all, "
                          f"{n['holes']['median']:.2f} deg in holes")
            t_log = time.perf_counter()
        if main and (step % tc["ckpt_every"] == 0 or step == tc["iterations"]):
            save_training_state(out / "last.pt")
    if bar:
        bar.close()
    wall = elapsed0 + time.perf_counter() - t_start
    if main:
        save_model(out / "model.pt", model, mconfig, meta={"step": step, "name": cfg["name"], "wall_s": round(wall, 1)})
    summary = {"name": cfg["name"], "iterations": step, "wall_s": round(wall, 1), "precision": "bf16" if bf16 else "fp32",
               "train_frames": len(pool), "val_frames": len(val_frames), "init_missing": missing,
               "best_val_median_all": best, "final_val": last_val, "world_size": dist.world_size}
    if main:
        write_text(out / "summary.json", json.dumps(summary, indent=1))
    if tb:
        tb.close()
    distributed.barrier(dist)  # the other ranks end once rank 0 has written everything
    distributed.cleanup(dist)
    return summary
