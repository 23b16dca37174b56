"""Scene adaptation: fine-tune the network on a frame's (or a sequence's) own raw depth before predicting.

A color-only network trained on a few rooms is weak in a room it never saw. The frame itself carries free
supervision where the sensor saw something: the normals of the observed raw depth (and its occluding
jumps). :func:`adapt_predictor` runs a few Adam steps of the whole network on one frame's targets (BatchNorm
statistics frozen), then the adapted network predicts the holes; :func:`adapt_to_sequence` fits one copy to all
the frames of a sequence at once. :func:`raw_normal_disagreement` tells whether a network needs it (a room it
knows agrees with the raw depth). Nothing here reads the completed depth or any ground truth.

Arrays: color (H, W, 3) uint8 RGB; depth (H, W) float32 metres, 0 = missing; normals (H, W, 3) float32 unit
vectors, OpenCV camera frame (x right, y down, z forward), 0 = no target.
"""
from __future__ import annotations

import copy
import dataclasses
import time

import numpy as np
import torch
import torch.nn.functional as F

from ..errors import InputError
from ..types import ADAPT_LR, ADAPT_STEPS
from .encoding import native_size
from .losses import angular_normal_loss
from .raw_targets import RawTargets, raw_depth_targets

__all__ = ["AdaptInfo", "RawTargets", "adapt_predictor", "adapt_to_sequence", "raw_depth_targets",
           "raw_normal_disagreement"]

BOUNDARY_CLASS_WEIGHTS = (1.0, 10.0, 1.0)  # none / occlusion / crease in the adaptation's cross-entropy


def _adapt_loss(out, tn, tm, lab, em, boundary_weight: float):
    """The adaptation's loss: the angular loss against the raw-depth normals ``tn`` (B, 3, H, W) where ``tm``
    (B, H, W) is set, plus ``boundary_weight`` x the class-weighted (BOUNDARY_CLASS_WEIGHTS) cross-entropy
    of the boundary head against the raw depth's labels ``lab`` (B, H, W) int64, averaged over the pixels of
    ``em`` (B, H, W) float. ``boundary_weight`` 0 (``lab`` / ``em`` may then be None): normals only."""
    loss = angular_normal_loss(out["normals"], tn, tm)
    if boundary_weight > 0:
        cw = torch.tensor(BOUNDARY_CLASS_WEIGHTS, device=tn.device)
        ce = F.cross_entropy(out["boundaries"].float(), lab, weight=cw, reduction="none")
        loss = loss + boundary_weight * (ce * em).sum() / em.sum().clamp_min(1.0)
    return loss


@dataclasses.dataclass
class AdaptInfo:
    """What one adaptation did: ``losses`` per step (the total, before each step), ``seconds``, ``pixels``
    (normal-target pixels used), ``lrs`` (the learning rate of each step; sequence adaptation only)."""

    losses: list
    seconds: float
    pixels: int
    lrs: list = dataclasses.field(default_factory=list)


def raw_normal_disagreement(normals, raw_depth, intrinsics) -> float:
    """How far a network's normals are from the frame's raw-depth normals: the median angle in degrees over the
    pixels where the raw depth gives a normal target (:func:`raw_depth_targets` at the frame's size).

    It tells a room the network knows from one it does not: 19-24 degrees in rooms it was trained on (the raw
    normals' own noise is ~17 degrees), 30-58 in the rooms it never saw (docs/model.md).

    Args:
        normals: (H, W, 3) float32 unit normals predicted for the frame, OpenCV camera frame.
        raw_depth: (H, W) float32 metres, 0 = missing.
        intrinsics: Intrinsics or (fx, fy, cx, cy) of the frame.

    Returns:
        degrees; NaN when the raw depth gives no target (too few observed pixels).
    """
    raw = np.asarray(raw_depth, np.float32)
    n = np.asarray(normals, np.float32)
    if n.shape != raw.shape + (3,):
        raise InputError(f"normals must be (H, W, 3) = {raw.shape + (3,)}, got {n.shape}")
    t = raw_depth_targets(raw, intrinsics, raw.shape)
    if not t.normal_mask.any():
        return float("nan")
    cos = np.clip(np.einsum("ij,ij->i", n[t.normal_mask], t.normals[t.normal_mask]), -1.0, 1.0)
    return float(np.degrees(np.median(np.arccos(cos))))


def adapt_predictor(predictor, color, raw_depth, intrinsics, *, steps: int = ADAPT_STEPS, lr: float = ADAPT_LR,
                    boundary_weight: float = 0.0, inplace: bool = False, optimizer: torch.optim.Optimizer | None = None,
                    targets: RawTargets | None = None, layers: str = "all", width: int | None = None):
    """Fine-tune ``predictor``'s network on one frame's raw-depth normals (and optionally edges).

    Args:
        predictor: a depthfill.model.Predictor with a normal head and color input.
        color: (H, W, 3) uint8 RGB, registered to ``raw_depth``.
        raw_depth: (H, W) float32 metres, 0 = missing.
        intrinsics: Intrinsics or (fx, fy, cx, cy) of the (H, W) images.
        steps: Adam steps (0 = no change). One step at 320x240 costs ~0.1-0.2 s on 2 CPU cores.
        lr: Adam learning rate.
        boundary_weight: weight of a cross-entropy term pushing the boundary head to "occlusion" on raw depth
            jumps and "none" on confidently flat observed pixels (0 = off).
        inplace: adapt ``predictor`` itself (for online adaptation along a sequence); default False works on
            a deep copy and leaves the input model untouched.
        optimizer: an Adam over the adapted model's parameters to continue (online use); None = a fresh one.
        targets: precomputed :func:`raw_depth_targets` at the adaptation's size (``width``; None = computed here).
        layers: "all" (every weight moves) or "decoder" (the compact network's decoder and heads only: the
            encoder's features are computed once and reused by every step; measured 1.4x less time per frame,
            the same completion over three held-out rooms and normals 0.2-1.4° worse, docs/model.md).
        width: the width, in pixels, of the images the adaptation's steps see (a multiple of 2**levels; the
            height keeps the aspect ratio); None = the network's native width. The adapted network still
            predicts at its native width; a narrower adaptation costs less per step (224 of 320: about half).

    Returns:
        (adapted Predictor, AdaptInfo). BatchNorm layers keep their running statistics (the model runs in
        eval mode); only weights move.
    """
    from .predictor import Predictor

    if steps < 0:
        raise InputError(f"adapt steps must be >= 0, got {steps}")
    if not lr > 0:
        raise InputError(f"adapt lr must be > 0, got {lr}")
    if layers not in ("all", "decoder"):
        raise InputError(f"layers must be 'all' or 'decoder', got {layers!r}")
    cfg = predictor.config
    if layers == "decoder" and not hasattr(predictor.model, "decode"):
        raise InputError(f"layers='decoder' needs a network with an encode/decode split (the compact one), "
                         f"not {cfg.arch!r}")
    if "normals" not in cfg.outputs or cfg.inputs not in ("color", "color+rawnormals"):
        raise InputError("scene adaptation needs a color-input network with a normal head")
    t0 = time.perf_counter()
    color = np.asarray(color)
    H, W = color.shape[:2]
    h, w = native_size(H, W, cfg, net_width=width)
    if targets is None:
        targets = raw_depth_targets(raw_depth, intrinsics, (h, w))
    if inplace:
        model = predictor.model
        adapted = predictor
    else:
        model = copy.deepcopy(predictor.model)
        adapted = Predictor(model, cfg, device=predictor.device, precision=predictor.precision,
                            meta=predictor.meta)
    n_pix = int(targets.normal_mask.sum())
    info = AdaptInfo(losses=[], seconds=0.0, pixels=n_pix)
    if steps == 0 or n_pix == 0:
        info.seconds = time.perf_counter() - t0
        return adapted, info
    dev = predictor.device
    x = torch.from_numpy(predictor._encode(color, raw_depth, intrinsics, (h, w)))[None].to(dev)
    x = x.contiguous(memory_format=torch.channels_last)
    tn = torch.from_numpy(np.moveaxis(targets.normals, 2, 0))[None].to(dev)
    tm = torch.from_numpy(targets.normal_mask)[None].to(dev)
    use_edges = boundary_weight > 0 and "boundaries" in cfg.outputs
    if use_edges:
        lab = torch.from_numpy(targets.edges.astype(np.int64))[None].to(dev)
        em = torch.from_numpy(targets.edge_mask)[None].to(dev).float()
    else:
        lab = em = None
    model.eval()  # BatchNorm statistics stay as trained
    skips = None
    if layers == "decoder":
        with torch.no_grad(), torch.autocast(dev.type, dtype=torch.bfloat16, enabled=predictor.bf16):
            skips = model.encode(x)
        params = [p for name, p in model.named_parameters() if not name.startswith("enc.")]
    else:
        params = list(model.parameters())
    if optimizer is None:
        optimizer = torch.optim.Adam(params, lr=lr)
    adapted.adapt_optimizer = optimizer
    with torch.enable_grad():
        for _ in range(steps):
            with torch.autocast(dev.type, dtype=torch.bfloat16, enabled=predictor.bf16):
                out = model(x) if skips is None else model.decode(skips)
            loss = _adapt_loss(out, tn, tm, lab, em, boundary_weight if use_edges else 0.0)
            optimizer.zero_grad(set_to_none=True)
            loss.backward()
            optimizer.step()
            info.losses.append(float(loss.detach()))
    model.eval()
    info.seconds = time.perf_counter() - t0
    return adapted, info


def adapt_to_sequence(predictor, frames, *, steps: int = 600, batch_size: int = 4, lr: float = 1e-3,
                      lr_final: float | None = 1e-4, boundary_weight: float = 0.1, seed: int = 0, progress=None,
                      width: int | None = None):
    """Fine-tune a copy of ``predictor``'s network on the raw depth of a whole sequence of one room.

    Where :func:`adapt_predictor` fits one frame, this fits all of them at once: a surface missing in one frame's
    depth is often observed in another view of the same room, so the network learns the room's colors and
    surfaces, holes included, and one adapted network then serves every frame. Steps draw ``batch_size``
    frames at random (seeded); the loss is :func:`adapt_predictor`'s (angle to the raw-depth normals plus
    ``boundary_weight`` x the cross-entropy against the raw depth's jumps, BatchNorm frozen). Nothing reads
    ground truth.

    Args:
        predictor: a depthfill.model.Predictor with a normal head and color input; not modified.
        frames: sequence of (color (H, W, 3) uint8, raw_depth (H, W) float32 metres with 0 = missing,
            intrinsics) of one camera and size.
        steps: Adam steps over the whole sequence.
        batch_size: frames per step.
        lr: Adam's learning rate at the first step.
        lr_final: ... at the last step, annealed along a cosine (None = ``lr`` throughout). The default
            1e-3 -> 1e-4 completed the two held-out rooms 38% below Smooth where a constant 3e-4 gave 40% and 31%
            (docs/model.md).
        boundary_weight: weight of the boundary term (0 = normals only).
        seed: the frame sampling's seed.
        progress: optional callable(step, loss) after every step.
        width: the width of the images the steps see (:func:`adapt_predictor`'s ``width``); None = native.

    Returns:
        (adapted Predictor, AdaptInfo).
    """
    from .predictor import Predictor

    frames = list(frames)
    if not frames:
        raise InputError("adapt_to_sequence needs at least one frame")
    if steps < 0 or batch_size < 1:
        raise InputError(f"steps must be >= 0 and batch_size >= 1, got {steps}, {batch_size}")
    cfg = predictor.config
    if "normals" not in cfg.outputs or cfg.inputs not in ("color", "color+rawnormals"):
        raise InputError("scene adaptation needs a color-input network with a normal head")
    t0 = time.perf_counter()
    H, W = np.asarray(frames[0][0]).shape[:2]
    h, w = native_size(H, W, cfg, net_width=width)
    xs, tns, tms, labs, ems = [], [], [], [], []
    for color, raw, K in frames:
        if np.asarray(color).shape[:2] != (H, W):
            raise InputError(f"every frame must be {(H, W)}, got {np.asarray(color).shape[:2]}")
        raw = np.asarray(raw, np.float32)
        t = raw_depth_targets(raw, K, (h, w))
        xs.append(predictor._encode(color, raw, K, (h, w)))
        tns.append(np.moveaxis(t.normals, 2, 0))
        tms.append(t.normal_mask)
        labs.append(t.edges)  # bool; the class index (0 none / 1 occlusion) per batch
        ems.append(t.edge_mask)
    model = copy.deepcopy(predictor.model)
    adapted = Predictor(model, cfg, device=predictor.device, precision=predictor.precision,
                        meta=dict(predictor.meta, adapted_to="a sequence (in memory)", adapt_steps=steps,
                                  adapt_frames=len(frames)))  # `complete --adapt-sequence` names its folder
    adapted.checkpoint = predictor.checkpoint
    info = AdaptInfo(losses=[], seconds=0.0, pixels=int(sum(m.sum() for m in tms)))
    dev = predictor.device
    use_edges = boundary_weight > 0 and "boundaries" in cfg.outputs
    rng = np.random.default_rng(seed)
    optimizer = torch.optim.Adam(model.parameters(), lr=lr)
    model.eval()  # BatchNorm statistics stay as trained
    with torch.enable_grad():
        for step in range(steps):
            if lr_final is not None:
                for g in optimizer.param_groups:
                    g["lr"] = lr_final + 0.5 * (lr - lr_final) * (1 + np.cos(np.pi * step / max(steps - 1, 1)))
            info.lrs.append(float(optimizer.param_groups[0]["lr"]))
            idx = rng.choice(len(frames), size=min(batch_size, len(frames)), replace=False)
            x = torch.from_numpy(np.stack([xs[i] for i in idx])).to(dev).contiguous(memory_format=torch.channels_last)
            tn = torch.from_numpy(np.stack([tns[i] for i in idx])).to(dev)
            tm = torch.from_numpy(np.stack([tms[i] for i in idx])).to(dev)
            with torch.autocast(dev.type, dtype=torch.bfloat16, enabled=predictor.bf16):
                out = model(x)
            lab = em = None
            if use_edges:
                lab = torch.from_numpy(np.stack([labs[i] for i in idx]).astype(np.int64)).to(dev)
                em = torch.from_numpy(np.stack([ems[i] for i in idx])).to(dev).float()
            loss = _adapt_loss(out, tn, tm, lab, em, boundary_weight if use_edges else 0.0)
            optimizer.zero_grad(set_to_none=True)
            loss.backward()
            optimizer.step()
            info.losses.append(float(loss.detach()))
            if progress is not None:
                progress(step, info.losses[-1])
    info.seconds = time.perf_counter() - t0
    return adapted, info
